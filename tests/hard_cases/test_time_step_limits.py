"""Time-step limits (issue 21): a fixed ``time.dt`` just below each limit runs stably, one above is
refused before the run starts.

For each limit the particle program enforces, the limit is read from the set-up state as the
program computes it (``Simulation.stability_limit()``; ``Step.limiting()`` names the effect that
sets it) and checked against its formula; then the case runs through scripts/run's entry point
with ``time.dt`` = 0.9 x the limit (finite, inside the walls, energy not growing, a physical bound)
and with 1.5 x the limit, which must be refused: exit code 2, stderr naming ``time.dt``, the value,
the limit and the effect, and no results (the fresh folder removed; a folder that was there left
without timeseries.h5, particles.h5 or summary.json).  Measured values (December 2026) next to each.

- acoustic (WCSPH), ``sph_hydrostatic_box.toml`` (800 particles, c0 = 20 m/s, h = 0.02 m), 0.2 s
  (20 sound crossings of the 0.2 m column): the smallest limit is artificial viscosity's
  h / (c0 (1 + 0.6 alpha)) = 9.434e-4 s, tait_eos's h / (c0 + |v|max) = 1e-3 s next to it.  At
  0.9 x: energy (energy_budget total) growth <= 1e-4 of its scale (measured 1.0e-5, the
  delta-SPH term's internal energy); rho/rho0 in [0.995, 1.01] (measured [1.0001, 1.0048]);
  max speed <= 0.02 sqrt(g H) (measured 0.0111 m/s = 0.008 sqrt(g H), the same 0.0111 at the
  default cfl 0.25); the bottom pressure within 3 % of rho0 g (H - z) = 1766 Pa (measured 1781).
- viscous (SPH, explicit Morris viscosity), ``sph_couette.toml`` with the liquid of
  ``sph_couette_viscous.toml`` (nu = 1e-3 m^2/s; that case's implicit_viscosity has no limit),
  6e-4 s (t nu / L^2 = 0.6): the limit is laminar_viscosity's 0.5 h^2 / nu = 3.125e-7 s.  At
  0.9 x (2134 steps): energy growth beyond the plate's work (booked in work_laminar_viscosity)
  <= 1e-6 of its scale (measured 3e-16); max speed <= the plate's V0 = 1.25e-5 m/s (the
  maximum principle of diffusion; measured 1.2341e-5); kinetic energy at the end within 1 % of
  Morris's series solution (eq. 22) 7.7871e-15 J (measured -0.02 %); no fluid particle past a
  plate at the snapshots (the watch cannot check a periodic channel of particle-wall blocks).
- contact (DEM, linear spring), ``dem_sphere_wall_impact.toml`` (a 10 mm glass sphere onto a
  floor at 0.5 m/s): the limit is linear_spring_dashpot's sqrt(m* / max(k_n, 3.5 k_t)) =
  sqrt(m / k) = 3.236e-4 s.  At 0.9 x (omega dt = 0.9, 69 steps to 0.02 s): energy growth
  <= 5e-3 of its scale (measured 3.1e-3 = m g v0 dt / 2 at the first step: leapfrog takes the
  initial velocity as the half-step one; no growth in the contact); restitution within 20 % of
  the set 0.5 (measured 0.513); overlap with the floor <= v_in sqrt(m / k) (the undamped
  spring's, 0.165 mm; measured 0.109 mm).  The 1.5 x refusal here into a folder that exists.
- ``time.cfl``: above 1, 0 and negative refused by the schema (``CaseError`` naming time.cfl, which
  scripts/run turns into exit 2 before anything starts); 1.0 is accepted (the bound is inclusive).
- FEM: Newmark with 2 beta < gamma (stable only for omega_max dt <= 1 / sqrt(gamma/2 - beta)) is
  refused by the FEM schema, naming structure.newmark.beta (exit 2, nothing written): it used to
  run fem_cantilever at beta = 0.05 to exit 0, status ok, a tip displacement of 1e242 m and NaN
  energies.  The coupling has no step limit of its own (the particle side sub-steps within
  ``coupling.dt``; the staggered scheme's added-mass instability is stopped at run time by
  ``coupling/stability.py``); a coupled refusal is in tests/scene/test_bad_geometry.py.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from particle_code.program import Simulation
from scene.case import load_case
from scene.schema import CaseError
from tests.conftest import CASES, run_case
from tests.hard_cases import stability

HYDROSTATIC = CASES / "sph_hydrostatic_box.toml"
COUETTE = CASES / "sph_couette.toml"
SPHERE = CASES / "dem_sphere_wall_impact.toml"
G = 9.81


def limit_of(case, sets) -> tuple[float, str]:
    """The raw stability limit (s) of the set-up state and the effect that sets it."""
    sim = Simulation.from_file(case, list(sets))
    limit = sim.stability_limit()
    worst = min(sim.step.limiting(), key=lambda e: e.max_time_step(sim.state))
    assert worst.max_time_step(sim.state) == limit
    return limit, worst.name


def assert_refused(case, out, sets, limit: float, effect: str) -> None:
    """time.dt = 1.5 x limit: exit 2 before the run, the message names key, value, limit and effect,
    and nothing is written."""
    dt = 1.5 * limit
    existed = out.exists()
    args = [a for s in (*sets, "output.plots=false", f"time.dt={dt!r}") for a in ("--set", s)]
    proc = run_case(case, out, *args)
    err = proc.stderr
    assert proc.returncode == 2, f"exit {proc.returncode}\n{err[-3000:]}"
    for part in ("time.dt", f"{dt:g} s", f"stability limit {limit:g} s", f"effect {effect}"):
        assert part in err, f"{part!r} not in the message:\n{err[-3000:]}"
    if existed:
        left = sorted(p.name for p in out.iterdir())
        assert not {"timeseries.h5", "particles.h5", "summary.json"} & set(left), left
    else:
        assert not out.exists(), sorted(p.name for p in out.iterdir())
    print(f"refused: {err.strip().splitlines()[-1]}")


# -- the acoustic limit of WCSPH -------------------------------------------------------------------
def test_acoustic_limit(tmp_path):
    sets = ("time.end=0.2", 'probes=[{name="energy", kind="energy_budget"}, {name="max_speed", kind="max_speed"}, '
                            '{name="p_bottom", kind="pressure", point=[0.2, 0.02]}]')
    limit, effect = limit_of(HYDROSTATIC, sets)
    case = load_case(HYDROSTATIC)
    fluid = case["fluid"]
    h, c0 = fluid["smoothing_ratio"] * fluid["spacing"], fluid["sound_speed"]
    alpha = case["effects"]["artificial_viscosity"]["alpha"]
    assert effect == "artificial_viscosity" and limit == pytest.approx(h / (c0 * (1 + 0.6 * alpha)), rel=1e-12)
    run = stability.run(HYDROSTATIC, tmp_path / "stable", *sets, f"time.dt={0.9 * limit!r}")
    stability.finite(run)
    stability.inside(run)
    stability.energy_not_growing(run, 1e-4)
    stability.density_bounded(run, 0.995, 1.01)
    depth = fluid["regions"][0]["max"][1]
    stability.bounded(run, "max_speed", 0.02 * math.sqrt(G * depth))
    p_ref = fluid["rest_density"] * G * (depth - 0.02)
    p_end = float(run.series["p_bottom"][-1])
    print(stability.bounds(run, limit_s=limit, effect=effect, dt_s=0.9 * limit,
                           energy_growth=stability.energy_growth(run), max_speed=stability.peak(run, "max_speed"),
                           p_bottom_Pa=p_end, p_ref_Pa=p_ref))
    assert abs(p_end / p_ref - 1) <= 0.03, f"bottom pressure {p_end:.1f} Pa against rho g (H - z) = {p_ref:.1f} Pa"
    assert_refused(HYDROSTATIC, tmp_path / "refused", sets, limit, effect)


# -- the viscous limit of SPH ----------------------------------------------------------------------
def couette_kinetic_energy(case: dict, t: float) -> float:
    """1/2 rho W int_0^L u^2 dy (J per m of depth) of Morris (1997) eq. 22, the start-up Couette flow."""
    fluid = case["fluid"]
    plate = case["effects"]["particle_walls"]["regions"][1]
    v0, gap = plate["velocity"][0], fluid["regions"][0]["max"][1]
    width, nu = fluid["periodic_length"][0], fluid["viscosity"]
    y = np.linspace(0.0, gap, 20001)
    n = np.arange(1, 400)[:, None]
    u = v0 * y / gap + (2 * v0 / (n * np.pi) * (-1.0) ** n * np.sin(n * np.pi * y / gap)
                        * np.exp(-nu * (n * np.pi / gap) ** 2 * t)).sum(0)
    return 0.5 * fluid["rest_density"] * width * float(np.trapezoid(u * u, y))


def test_viscous_limit(tmp_path):
    sets = ("fluid.viscosity=1e-3", "time.end=6e-4", "output.snapshot_interval=1e-4",
            'probes=[{name="energy", kind="energy_budget"}, {name="max_speed", kind="max_speed"}]')
    limit, effect = limit_of(COUETTE, sets)
    case = load_case(COUETTE, list(sets))
    h, nu = case["fluid"]["smoothing_ratio"] * case["fluid"]["spacing"], case["fluid"]["viscosity"]
    assert effect == "laminar_viscosity" and limit == pytest.approx(0.5 * h * h / nu, rel=1e-12)
    run = stability.run(COUETTE, tmp_path / "stable", *sets, f"time.dt={0.9 * limit!r}")
    stability.finite(run)
    gap = case["fluid"]["regions"][0]["max"][1]
    stability.inside_box(run, [-math.inf, 0.0], [math.inf, gap])
    stability.energy_not_growing(run, 1e-6, inputs=("work_laminar_viscosity",))
    v0 = case["effects"]["particle_walls"]["regions"][1]["velocity"][0]
    stability.bounded(run, "max_speed", v0 * (1 + 1e-9))
    ke, ke_ref = float(run.series["energy/kinetic"][-1]), couette_kinetic_energy(case, run.summary["t_end"])
    print(stability.bounds(run, limit_s=limit, effect=effect, dt_s=0.9 * limit,
                           energy_growth=stability.energy_growth(run, inputs=("work_laminar_viscosity",)),
                           max_speed=stability.peak(run, "max_speed"), kinetic_J=ke, kinetic_ref_J=ke_ref))
    assert abs(ke / ke_ref - 1) <= 0.01, f"kinetic energy {ke:.5g} J against the series' {ke_ref:.5g} J"
    assert_refused(COUETTE, tmp_path / "refused", sets, limit, effect)


# -- the contact limit of DEM ----------------------------------------------------------------------
def test_contact_limit(tmp_path):
    sets = ('probes=[{name="energy", kind="granular_energy"}, {name="v", kind="sphere", sphere=0}, '
            '{name="x", kind="sphere", sphere=0, quantity="position"}]',)
    limit, effect = limit_of(SPHERE, sets)
    case = load_case(SPHERE)
    sphere, mat = case["granular"]["spheres"][0], case["granular"]["materials"][0]
    mass = mat["density"] * 4.0 / 3.0 * math.pi * sphere["radius"] ** 3
    k = mat["normal_stiffness"]
    k_eff = max(k, 3.5 * mat["tangential_stiffness_ratio"] * k)
    assert effect == "linear_spring_dashpot" and limit == pytest.approx(math.sqrt(mass / k_eff), rel=1e-12)
    run = stability.run(SPHERE, tmp_path / "stable", *sets, f"time.dt={0.9 * limit!r}")
    stability.finite(run)
    stability.inside(run)
    stability.energy_not_growing(run, 5e-3)
    vz, z = run.series["v"][:, 2], run.series["x"][:, 2]
    v_in, v_out = -float(vz.min()), float(vz.max())
    overlap = sphere["radius"] - float(z.min())
    print(stability.bounds(run, limit_s=limit, effect=effect, dt_s=0.9 * limit,
                           energy_growth=stability.energy_growth(run), restitution=v_out / v_in,
                           overlap_mm=1e3 * overlap, overlap_bound_mm=1e3 * v_in * math.sqrt(mass / k)))
    assert abs(v_out / v_in / mat["restitution"] - 1) <= 0.2, f"restitution {v_out / v_in:.3f}"
    assert overlap <= v_in * math.sqrt(mass / k), f"overlap {overlap * 1e3:.3f} mm"
    (tmp_path / "refused").mkdir()           # a results folder that is there already
    assert_refused(SPHERE, tmp_path / "refused", sets, limit, effect)


# -- time.cfl ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("cfl", ["1.5", "0", "-0.1"])
def test_cfl_out_of_range_refused(cfl):
    with pytest.raises(CaseError, match=r"time\.cfl: got .*expected a number > 0 and <= 1"):
        load_case(SPHERE, [f"time.cfl={cfl}"])


def test_cfl_of_one_is_allowed():
    assert load_case(SPHERE, ["time.cfl=1.0"])["time"]["cfl"] == 1.0    # the bound itself


# -- the FEM program -----------------------------------------------------------------------------------
def test_fem_conditionally_stable_newmark_refused(tmp_path):
    """Newmark with 2 beta < gamma is stable only for omega_max dt <= 1 / sqrt(gamma/2 - beta), and the
    FEM program does not estimate the mesh's highest frequency: such a scheme is refused before the
    run (it used to run fem_cantilever at beta = 0.05 to exit 0, status ok, a tip displacement of
    1e242 m and NaN energies)."""
    out = tmp_path / "out"
    proc = run_case(CASES / "fem_cantilever.toml", out, "--set", "structure.newmark.beta=0.05",
                    "--set", "output.plots=false")
    print(proc.stderr.strip()[-400:])
    assert proc.returncode == 2, f"exit {proc.returncode}: not refused\n{proc.stderr[-2000:]}"
    assert "structure.newmark.beta" in proc.stderr and "conditionally stable" in proc.stderr
    assert not out.exists() or not any(out.iterdir())
