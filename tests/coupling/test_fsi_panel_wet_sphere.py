"""A steel ball under water on the elastic floor panel: wet spheres with the FEM coupling on
(cases/fsi_panel_wet_sphere.toml; SPH + DEM in the particle program, the panel in the FEM program).

Slow (-m slow; 76 s here on a quiet machine), implicit coupling to 0.2 s, means over 0.1-0.2 s:
- the vertical loads of panel and side walls together = the water's weight + the ball's within 1 %
  (measured -0.02 %): the ball's contact force reaches the structure through the interface as the
  fluid's pressure does;
- the FEM support reaction = the particles' load on the panel within 1 % (measured 0.001 %);
- the ball at rest on the panel and the panel with it: the ball's height varies by less than 50 um
  (measured 12.7 um; the staggered run with the guard off: 219 um), the panel's energy by less than
  a factor 1.5 (measured 1.09; staggered 17.9); no step left unconverged, no particle outside.

Default: the same ball dropped 0.5 mm with the staggered scheme.  The contact force reaches the panel a
coupling step late, a negative damping k_c dt_c = 25 N s/m against the panel's own; the energy guard
stops the run at 0.021 s (12 s here) with a message that names the contact and the implicit scheme.
"""
from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from tests.conftest import CASES, run_case

CASE = CASES / "fsi_panel_wet_sphere.toml"
pytestmark = pytest.mark.mpi
G = 9.81


@pytest.mark.slow
def test_ball_and_water_weigh_on_panel_and_walls(tmp_path):
    from scene.case import load_case

    proc = run_case(CASE, tmp_path, timeout=1800)
    assert proc.returncode == 0, proc.stderr[-3000:]
    case = load_case(CASE)
    summary = json.loads((tmp_path / "summary.json").read_text())
    fl, ball = case["fluid"], case["granular"]["spheres"][0]
    density = case["granular"]["materials"][0]["density"]
    weight = (summary["particles"]["fluid"] * fl["rest_density"] * fl["spacing"] ** 3
              + density * 4.0 / 3.0 * np.pi * ball["radius"] ** 3) * G
    with h5py.File(tmp_path / "timeseries.h5") as f:
        t, ts = f["time"][()], f["structure/time"][()]
        late, late_s = (t >= 0.1), (ts >= 0.1)
        panel = f["interface_force"][()][late].mean(axis=0)
        box = f["box_force"][()][late].mean(axis=0)
        reaction = f["structure/reaction"][()][late_s].mean(axis=0)
        height = f["sphere_position"][()][late, 2]
        energy = sum(f[f"structure/energy/{k}"][()][late_s] for k in ("kinetic", "strain"))
        outside = f["watch/outside_walls/fluid"][()]
    coupling = summary["fem"]["coupling"]
    print(f"panel + walls {-(panel[2] + box[2]):.2f} N of {weight:.2f} N; reaction {reaction[2]:.3f} N against "
          f"{-panel[2]:.3f} N; ball height range {np.ptp(height) * 1e6:.1f} um; panel energy max / min "
          f"{energy.max() / energy.min():.3f}; "
          f"{coupling['mean_iterations']:.2f} passes a step")
    assert -(panel[2] + box[2]) == pytest.approx(weight, rel=0.01)
    assert reaction[2] == pytest.approx(-panel[2], rel=0.01)
    assert np.ptp(height) < 50e-6
    assert energy.max() < 1.5 * energy.min()
    assert coupling["unconverged_steps"] == 0
    assert outside.max() == 0


def test_ball_dropped_on_the_panel_stops_the_staggered_run_with_the_contact_named(tmp_path):
    proc = run_case(CASE, tmp_path, "--set", "coupling.scheme=sequential_staggered",
                    "--set", "granular.spheres[0].position=[0.2, 0.2, 0.0745]", "--set", "time.end=0.1",
                    timeout=600)
    summary = json.loads((tmp_path / "summary.json").read_text())
    guard = summary["fem"]["stability"]
    print(summary.get("error", "")[:400])
    assert proc.returncode == 1, proc.stderr[-3000:]
    for words in ("interface energy grows", "grains in contact with the structure", "contact stiffness x coupling.dt",
                  'coupling.scheme = "implicit"'):
        assert words in summary["error"], words
    assert guard["unstable_at_s"] < 0.05
