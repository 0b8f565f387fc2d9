"""Hard coupled cases (issue 21): SPH + FEM under mpiexec, read from the runs' own output.

A light thin wall under a water column, around the stability limit of the explicit coupling
----------------------------------------------------------------------------------------------
``cases/fsi_water_box_panel.toml`` (water 0.16 m deep, dp = 0.02 m, 3 200 particles, c0 = 18 m/s,
on a clamped steel-stiff panel t = 4 mm) with the panel at half steel's density, rho_s = 3925
kg/m^3 (the stiffness, hence the static deflection, kept).  The sequential-staggered scheme moves
the panel under forces the fluid computed one coupling step dt_c earlier; it is stable while

    lam = rho_f c0^2 dt_c^2 / (d rho_s t)    (the panel's mass on the water column's acoustic
                                              spring, integrated explicitly; README and
                                              scripts/study_coupling_stability.py)

stays below the limit measured between 0.016 (stable) and 0.032 (growing): "keep lam below ~0.015".
Only dt_c changes here: 0.35 ms (lam = 0.0158, just inside), 0.5 ms (0.032) and 0.7 ms (0.063,
just outside).  u_s: the panel centre's deflection of the FEM program alone under rho0 g (z_s - z),
4.07e-5 m (``tests/coupling/test_fsi_panel.static_centre_deflection``).  Outside the limit the code
does not refuse the case; the structure side's energy guard (``coupling/stability.py``) ends a run
whose interface energy grows over ``window`` = 20 coupling steps by ``growth`` = 1.5 beyond
``ceiling`` = 5 times what the fluid's mean load can supply, with exit code 1 and the message.

- just inside, staggered (slow, twice, 0.3 s): no NaN/Inf, no particle outside, rho/rho0 within
  +-10 %, the panel transducer ``p_panel`` below 2 rho0 g d = 3.14 kPa and |u| <= 2 u_s (a suddenly
  applied load at most doubles: the start from the hydrostatic field loads the panel at once), the
  mean over the last 0.05 s within 3 % of u_s (settled on the static estimate), the energy of fluid
  (``energy_budget``) + panel (kinetic + strain) never above its start by more than 1e-3 of its
  scale (21.1 J: the water's potential energy over the panel's plane), the guard's energy / supply
  below 1, identical twice.  Measured (858 coupling steps): max |u| 1.81 u_s, mean 0.9997 u_s,
  p_panel 1.88 kPa, rho/rho0 [1.0003, 1.0050], energy growth 5.4e-4 at the end, still rising (the
  wall-weight terms' work on the fluid, +0.019 J by 0.3 s: the boundary is not energy-conjugate,
  README's known limits), energy / supply 0.91; 75 s for the two runs on the loaded machine.
- just outside, staggered, lam = 0.063 (default): exit code 1, status "failed", the message names
  the interface energy growth, the sequential-staggered coupling's instability, the added-mass
  effect and coupling.dt.  Measured: stopped at 0.106 s (coupling step 150), max |u| 3.9e-4 m =
  9.6 u_s, energy / supply 5.73; 12.5 s.
- 2 x the limit, staggered, lam = 0.032 (slow): the same clear error.  The panel's oscillation grows
  steadily but slowly here (in a run without the guard: 1.0e-4 m at 0.05 s, 3.4e-4 at 0.2 s, 1.4e-3 m
  = 34 u_s at 0.4 s, the structure's energy x250 over 0.4 s), by only x1.15 per 20-step window,
  below the guard's growth factor 1.5: the guard used to let it run to the end with status "ok".
  Its trend test (a steady rise over 5 windows, x1.5 over them all) stops it.  Measured: stopped at
  0.219 s, max |u| 3.92e-4 m = 9.6 u_s, energy / supply 5.11; 48 s.
- just outside, implicit (IQN-ILS, ``coupling.scheme = "implicit"``), lam = 0.063 (slow, twice): the
  bounds of the inside run, every step converged.  Measured (429 coupling steps, 2.04 passes a step,
  at most 5): max |u| 1.62 u_s, mean 0.9998 u_s, p_panel 1.71 kPa, rho/rho0 [1.0003, 1.0046], energy
  growth 5.6e-4, energy / supply 0.56; 113 s for the two runs.

The roof-impact tank (``cases/roof_impact_tank.toml``) through 5 roof impacts (slow, twice)
---------------------------------------------------------------------------------------------
At the case's size (dp = 0.05 m, 5 024 particles, 20 190 DOF, dt_c = 0.8 ms, lam = 0.0082), to
3.5 s: the impacts above 500 Pa (``[output.impacts]``) start at 1.72, 2.19, 2.58, 3.03 and 3.25 s
(one run to 4.0 s, outside the tests: 10 impacts by 4.0 s).  Asserted: at least 5 impacts, no
NaN/Inf, no particle outside, rho/rho0 within +-10 %, the roof vertex pressure (``roof_pressure``)
below rho0 c0 U = 40 kPa with U = 2 m/s the slam speed the case's c0 = 10 U is chosen for, the
largest von Mises stress below steel's yield 250 MPa, the fluid's energy never above its start plus
the base excitation's work by more than 2.5 % of its scale (the start's 2 481 J), identical twice.
Measured (the slow test, both runs, 2026-12-21; 4 391 coupling steps each, 441 s a run beside other
jobs): 6 impacts by 3.5 s, the fifth at 3.254 s; 0 outside, rho/rho0 [0.9430, 1.0464], roof vertex
pressure 4.63 kPa (the Shepard point probes read up to 18.7 kPa: splashes), von Mises 2.10 MPa,
largest fluid speed 3.81 m/s, energy growth 0.019, at t = 0.01 s: the start from the hydrostatic
field is not the wall-weight boundary's discrete equilibrium, its terms put 46 J into the fluid in
the first 10 ms; from the excitation's start on the energy stays below that (down to -0.075 of the
scale by 4 s); the second run identical to the first.  The default run has no
coarse version: the coarse tank (``cases/default.toml``) reaches its first impact only at 2.24 s,
202 s here, beyond this file's share of the default budget.
"""
from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from tests.conftest import CASES, run_case
from tests.hard_cases import stability

pytestmark = pytest.mark.mpi
PANEL = CASES / "fsi_water_box_panel.toml"
TANK = CASES / "roof_impact_tank.toml"
RHO_F, C0, DEPTH, THICKNESS, RHO_S = 1000.0, 18.0, 0.16, 0.004, 3925.0
G = 9.81
ENERGY_REL = 1e-3
INSIDE, GROWING, OUTSIDE = 3.5e-4, 5e-4, 7e-4     # s: coupling steps dt_c
IMPLICIT = ("coupling.scheme=implicit", "coupling.acceleration=iqn-ils")
P_PANEL = 2.0 * RHO_F * G * DEPTH                # Pa


def lam(dt_c: float) -> float:
    """rho_f c0^2 dt_c^2 / (d rho_s t) of the light panel (README, weak-coupling stability limit)."""
    return RHO_F * C0 ** 2 * dt_c ** 2 / (DEPTH * RHO_S * THICKNESS)


def panel_sets(dt_c: float, end: float) -> tuple[str, ...]:
    return (f"coupling.dt={dt_c}", f"output.probe_interval={dt_c}", f"time.end={end}",
            f"structure.material.density={RHO_S}", "structure.snapshots=false",
            'probes=[{name="energy", kind="energy_budget"}, {name="max_speed", kind="max_speed"},'
            ' {name="p_panel", kind="wall_pressure", wall="panel", point=[0.2, 0.2, 0.004], radius=0.06}]')


def coupled_energy(run: stability.HardRun) -> tuple[np.ndarray, float]:
    """Fluid (energy_budget total) + structure (kinetic + strain) energy (J) at the fluid's samples,
    and its largest excess over the start, over its scale (the start's magnitude or its range)."""
    t = run.series["time"]
    ts = run.series["structure/time"]
    structure = run.series["structure/energy/kinetic"] + run.series["structure/energy/strain"]
    energy = run.series["energy/total"] + np.interp(t, ts, structure)
    scale = max(abs(energy[0]), np.ptp(energy))
    return energy, float((energy - energy[0]).max() / scale)


def finite(run: stability.HardRun) -> None:
    """``stability.finite``; an implicit run's force residual is NaN by design at the steps that
    converged at their first pass (no earlier iterate's forces to compare with), finite at the others."""
    name = "structure/coupling/force_residual"
    if name in run.series:
        taken = run.series["structure/coupling/iterations"] > 1
        assert np.isfinite(run.series[name][taken]).all(), "non-finite force residual of an iterated step"
        run = replace(run, series={k: v for k, v in run.series.items() if k != name})
    stability.finite(run)


def check_panel(run: stability.HardRun, dt_c: float) -> None:
    from tests.coupling.test_fsi_panel import static_centre_deflection

    u_s = abs(static_centre_deflection()[2])
    ts = run.series["structure/time"]
    u = run.series["structure/panel_centre_displacement"][:, 2]
    late = ts >= ts[-1] - 0.05
    settled = float(u[late].mean() / -u_s)
    _, growth = coupled_energy(run)
    guard = run.summary["fem"]["stability"]
    print(stability.bounds(run, lam=lam(dt_c), u_max_over_u_s=float(np.abs(u).max() / u_s),
                           u_late_mean_over_u_s=settled, p_panel_peak_Pa=stability.peak(run, "p_panel"),
                           p_bound_Pa=P_PANEL, energy_growth_fluid_plus_panel=growth,
                           energy_over_supply_max=guard["max_energy_over_supply"],
                           coupling=run.summary["fem"].get("coupling")))
    finite(run)
    stability.inside(run)
    stability.density_bounded(run, 0.9, 1.1)
    stability.bounded(run, "p_panel", P_PANEL)
    assert np.abs(u).max() <= 2.0 * u_s, f"panel centre swung to {np.abs(u).max() / u_s:.2f} u_s (bound 2)"
    assert settled == pytest.approx(1.0, abs=0.03), f"mean deflection over the last 0.05 s {settled:.4f} u_s"
    assert growth <= ENERGY_REL, f"fluid + panel energy grew by {growth:.3g} of its scale"
    assert guard["unstable_at_s"] is None and guard["max_energy_over_supply"] < 1.0


def panel_runs(tmp_path, dt_c: float, *extra: str) -> list[stability.HardRun]:
    return [stability.run(PANEL, tmp_path / k, *panel_sets(dt_c, 0.3), *extra) for k in ("a", "b")]


@pytest.mark.slow
def test_panel_just_inside_the_limit_is_stable(tmp_path):
    one, two = panel_runs(tmp_path, INSIDE)
    check_panel(one, INSIDE)
    stability.repeatable(one, two)


def staggered_run(out, dt_c: float, timeout: float):
    """(process, summary, the energy guard's report) of the panel run to 0.3 s at ``dt_c`` (s),
    which may end failed (the summary is read, not asserted ok)."""
    args = [a for s in panel_sets(dt_c, 0.3) + ("output.plots=false",) for a in ("--set", s)]
    proc = run_case(PANEL, out, *args, timeout=timeout)
    summary = json.loads((out / "summary.json").read_text())
    return proc, summary, summary["fem"]["stability"]


def test_panel_just_outside_the_limit_stops_with_a_clear_error(tmp_path):
    proc, summary, guard = staggered_run(tmp_path / "outside", OUTSIDE, 600)
    print(f"lam = {lam(OUTSIDE):.4f}: exit {proc.returncode}, stopped at {guard['unstable_at_s']} s, max |u| "
          f"{guard['max_interface_displacement_m']:.3g} m, energy / supply {guard['max_energy_over_supply']:.3g}: "
          f"{summary.get('error', '')[:160]}")
    assert proc.returncode == 1, proc.stderr[-3000:]
    assert summary["status"] == "failed"
    for words in ("fem side", "interface energy grows", "sequential-staggered coupling is unstable",
                  "added-mass", "coupling.dt"):
        assert words in summary["error"], words
    assert guard["unstable_at_s"] < 0.2


@pytest.mark.slow
def test_panel_twice_the_limit_stops_with_a_clear_error(tmp_path):
    proc, summary, guard = staggered_run(tmp_path / "growing", GROWING, 900)
    print(f"lam = {lam(GROWING):.4f}: exit {proc.returncode}, status {summary['status']}, max |u| "
          f"{guard['max_interface_displacement_m']:.3g} m, energy / supply {guard['max_energy_over_supply']:.3g}, "
          f"stopped at {guard['unstable_at_s']} s")
    assert proc.returncode == 1 and "interface energy grows" in summary.get("error", "")
    # stopped by the slow test of the guard at about the fast test's amplitude (just outside: 9.6 u_s)
    from tests.coupling.test_fsi_panel import static_centre_deflection

    u_s = abs(static_centre_deflection()[2])
    assert guard["max_interface_displacement_m"] < 12 * u_s


@pytest.mark.slow
def test_panel_just_outside_the_limit_implicit_is_stable(tmp_path):
    one, two = panel_runs(tmp_path, OUTSIDE, *IMPLICIT)
    check_panel(one, OUTSIDE)
    assert one.summary["fem"]["coupling"]["unconverged_steps"] == 0
    stability.repeatable(one, two)


# -- the roof-impact tank through 5 roof impacts ---------------------------------------------
ROOF_SETS = ("time.end=3.5", "output.snapshot_interval=0.5", "structure.snapshots=false")
P_ROOF = RHO_F * 20.0 * 2.0          # rho0 c0 U, U = 2 m/s: 40 kPa
YIELD = 250e6                        # Pa, structural steel
ROOF_ENERGY_REL = 0.025


@pytest.mark.slow
def test_roof_impact_tank_five_impacts(tmp_path):
    one, two = (stability.run(TANK, tmp_path / k, *ROOF_SETS, timeout=5400) for k in ("a", "b"))
    impacts = one.summary["impacts"]["impacts"]
    growth = stability.energy_growth(one, inputs=("work_base_excitation",))
    von_mises = float(one.series["structure/max_von_mises"].max())
    fifth = impacts[4]["start_s"] if len(impacts) > 4 else None
    print(stability.bounds(one, impacts=len(impacts), fifth_impact_s=fifth,
                           roof_pressure_peak_Pa=stability.peak(one, "roof_pressure"), p_bound_Pa=P_ROOF,
                           von_mises_max_Pa=von_mises, max_speed_m_s=stability.peak(one, "max_speed"),
                           energy_growth=growth))
    assert len(impacts) >= 5, f"{len(impacts)} roof impacts by {one.summary['t_end']} s"
    stability.finite(one)
    stability.inside(one)
    stability.density_bounded(one, 0.9, 1.1)
    stability.bounded(one, "roof_pressure", P_ROOF)
    assert von_mises < YIELD
    stability.energy_not_growing(one, ROOF_ENERGY_REL, inputs=("work_base_excitation",))
    stability.repeatable(one, two)
