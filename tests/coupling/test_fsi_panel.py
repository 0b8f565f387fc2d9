"""Water at rest in a box on an elastic clamped floor panel, two programs, one rank each.

References (VALIDATION.md, coupled table; cases/fsi_water_box_panel.toml):
- panel centre displacement within 5 % of the FEM program alone under the
  analytic hydrostatic pressure rho0 g (z_s - z), at the same mesh (time mean
  over the last half of the run);
- the water weight is carried by the floor panel and the rigid side walls
  together: -(fluid force on the panel + fluid force on the box)_z = weight
  within 1 %.  The panel alone carries ~95 %: the fluid next to the side walls
  sees one wall at a time (nearest-wall wall weights), so part of the corner
  load lands on the side walls as a vertical force (~13 N of 251 N);
- panel equilibrium: the FEM support reaction = the fluid force on the panel
  within 1 %;
- side wall x = 0: horizontal force rho0 g d^2 W / 2 within 12 % (measured ~9 %
  low: kernel truncation at the free surface and in the corners);
- fluid at rest: residual speed < 5 % of sqrt(2 g d); no particle outside.

And the weak-coupling stability guard (coupling/stability.py): a run with the
same panel at a coupling step four times longer (1 ms) and a quarter of the
density (mu_c = rho_f c0 dt_c / (rho_s t) = 2.3; at 1 ms the scheme already grows
at mu_c = 0.29, scripts/study_coupling_stability.py and README) ends with exit
code 1 and "interface energy grows" in summary.json (about 28 s here).
"""
from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from tests.conftest import CASES, run_case

CASE = CASES / "fsi_water_box_panel.toml"
pytestmark = pytest.mark.mpi
G = 9.81
SETTLED = 0.5  # the last half of the run is averaged


@pytest.fixture(scope="module")
def panel_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("fsi_panel")
    proc = run_case(CASE, out, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out


def _case():
    from scene.case import load_case

    return load_case(CASE)


def _late(series, time):
    return series[time >= time[-1] * (1 - SETTLED)]


def _geometry(case):
    region = case["fluid"]["regions"][0]
    lo, hi = np.asarray(region["min"]), np.asarray(region["max"])
    return lo, hi, hi[2] - lo[2]


def static_centre_deflection() -> np.ndarray:
    """The panel centre's displacement (3,) m from the FEM program alone under rho0 g (z_s - z)."""
    from fem_code.model import StructuralModel
    from scene.case import load_case

    case = load_case(CASE, ["structure.analysis=static"])
    _, hi, _ = _geometry(case)
    case["structure"]["loads"] = [{"kind": "hydrostatic", "region": "wetted", "ramp": 0.0,
                                   "specific_weight": case["fluid"]["rest_density"] * G, "surface_level": hi[2]}]
    model = StructuralModel(case)
    return model.static().reshape(-1, 3)[model.monitors["panel_centre"]]


def test_panel_displacement_matches_fem_alone(panel_run):
    u_static = static_centre_deflection()
    with h5py.File(panel_run / "timeseries.h5") as f:
        t = f["structure/time"][()]
        u = _late(f["structure/panel_centre_displacement"][()], t)
    assert u_static[2] < -1e-5  # downwards, well above round-off
    assert u.mean(axis=0)[2] == pytest.approx(u_static[2], rel=0.05)
    assert u[:, 2].std() < 0.05 * abs(u_static[2])  # at rest, not a limit cycle about the right mean


def test_water_weight_carried_by_panel_and_walls(panel_run):
    case = _case()
    summary = json.loads((panel_run / "summary.json").read_text())
    dp, rho0 = case["fluid"]["spacing"], case["fluid"]["rest_density"]
    weight = summary["particles"]["fluid"] * rho0 * dp ** 3 * G
    with h5py.File(panel_run / "timeseries.h5") as f:
        t, ts = f["time"][()], f["structure/time"][()]
        panel = _late(f["interface_force"][()], t).mean(axis=0)
        box = _late(f["box_force"][()], t).mean(axis=0)
        side = _late(f["side_x0_force"][()], t).mean(axis=0)
        reaction = _late(f["structure/reaction"][()], ts).mean(axis=0)
    assert -(panel[2] + box[2]) == pytest.approx(weight, rel=0.01)
    assert 0.9 * weight < -panel[2] < weight
    assert reaction[2] == pytest.approx(-panel[2], rel=0.01)
    assert np.hypot(*(panel + box)[:2]) < 0.01 * weight
    lo, hi, d = _geometry(case)
    side_force = rho0 * G * d ** 2 * (hi[1] - lo[1]) / 2
    assert -side[0] == pytest.approx(side_force, rel=0.12)


def test_fluid_at_rest_and_contained(panel_run):
    case = _case()
    lo, hi, d = _geometry(case)
    with h5py.File(panel_run / "timeseries.h5") as f:
        t = f["time"][()]
        vmax = _late(f["max_speed"][()], t)
    # residual speed bound: 5 % of the free-fall speed over the depth sqrt(2 g d)
    assert vmax.max() < 0.05 * np.sqrt(2 * G * d)
    with h5py.File(panel_run / "particles.h5") as f:
        last = sorted(k for k in f["fluid"] if k != "connectivity")[-1]
        x = f[f"fluid/{last}/position"][()]
    assert np.all(x[:, :2] > lo[:2]) and np.all(x[:, :2] < hi[:2]) and np.all(x[:, 2] > lo[2])


def test_guard_watched_the_stable_run(panel_run):
    stability = json.loads((panel_run / "summary.json").read_text())["fem"]["stability"]
    assert stability["guard"] == "energy" and stability["unstable_at_s"] is None
    assert stability["max_energy_over_supply"] < stability["ceiling"]


def test_unstable_panel_run_stops_with_clear_error(tmp_path):
    """mu_c = 2.3: the staggered scheme is unstable; the energy guard ends the job early."""
    out = tmp_path / "unstable"
    proc = run_case(CASE, out, "--set", "coupling.dt=1e-3", "--set", "output.probe_interval=1e-3",
                    "--set", "structure.material.density=1962.5", "--set", "time.end=0.2",
                    "--set", "structure.snapshots=false", timeout=300)
    assert proc.returncode == 1, proc.stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed"
    assert "interface energy grows" in summary["error"] and "fem side" in summary["error"]
    assert summary["fem"]["stability"]["unstable_at_s"] < 0.2
