"""Hard SPH cases (issue 21): violent free-surface flows stay stable, read from the runs' own output.

Every run goes through scripts/run's entry point (``stability.run``), with an ``energy_budget``
probe (one particle rank) and a pressure probe on the wall the water hits.  Each test asserts: no
NaN/Inf; no fluid particle outside the walls (the run's watch); rho/rho0 within the weakly
compressible +-10 % (the upper end is the density of the water-hammer pressure below); the
pressure probe below the water-hammer pressure rho0 c0 U of the front's largest speed U (the
acoustic limit of an impact in a compressible liquid); the fluid's energy (kinetic + potential +
internal) never above its start plus the work put in by more than 1e-3 of its scale; and, where
the run is made twice, the same time series bit for bit.  Measured values (one core, December
2026) next to each bound; the printed ``bounds`` line of each test has them all.

``cases/dam_break_3d.toml`` (PySPH's dam break onto the box obstacle, particle walls), to 0.75 s:
through the front's arrival at the obstacle and its first impact, pressure probe ``p_obstacle``
on the obstacle's front face 0.03 m above the floor (as SPHERIC's P1), U = 2 sqrt(g H) (Ritter's
dry-bed front, H = 0.55 m): rho0 c0 U = 153 kPa.
- default, dp = 0.0614 m = 1.228 m / 20 (2 560 particles, 1 420 steps): the front (at most 2.27 m/s
  at this resolution) reaches the obstacle's probe at 0.64 s, p_obstacle peak 4.9 kPa at 0.67 s, the
  fluid's force on the obstacle 81 N; rho/rho0 [0.9960, 1.0067]; energy growth 3.3e-5 (the first
  samples); 0 outside.  (At dp = 0.055 m, 3 960 particles: front at 0.59 s, p_obstacle 11.2 kPa,
  rho/rho0 [0.9929, 1.0135], growth 1.7e-5, 1.6 x the cost.)
- slow, the case's dp = 0.022 m (61 875 particles, 3 963 steps), twice (1 124 s for the two, on a
  shared machine): front up to 4.23 m/s (U = 4.65 m/s), p_obstacle peak 44.8 kPa (the first impact
  rings at the water-hammer scale, README's SPHERIC section), force on the obstacle 410 N,
  rho/rho0 [0.9752, 1.0497], energy growth 6.5e-6, 0 outside, identical twice.

``cases/dam_break_2d.toml`` (Martin & Moyce column, H = 0.6 m, particle walls) with its walls raised
from 0.8 to 2.0 m (the run-up reaches 1.25 m at 1.0 s and would go over the case's 0.8 m wall:
not a leak of the method), to 1.6 s: impact on the right wall at 0.48 s, run-up, the plunging jet
falling back onto the water 1.2-1.5 s; pressure probe ``p_wall_foot`` at the right wall's foot,
U = 2 sqrt(g H): rho0 c0 U = 170 kPa.
- slow (55 s), the case's dp = 0.01 m (1 800 particles, 16 349 steps): p_wall_foot peak 33.1 kPa,
  rho/rho0 [0.9153, 1.0933], largest speed 7.3 m/s, energy growth 4.6e-6, 0 outside: bounded and
  inside; the same run twice, identical.  With the case's tension cut-off and density floor (since
  2026-12-21; one run): 16 341 steps, p_wall_foot 33.1 kPa, rho/rho0 [0.9916, 1.0778], largest speed
  7.6 m/s, energy growth 4.6e-6, 0 outside.  Before the wall particles' pressure was held at the
  background (``particle_walls.extrapolated_state``), 1 particle was outside from 0.487 s to about
  1 s: a film of a few particles drains down the left wall after the column has left it, its
  pressure is negative (tension, -10 to -800 Pa at the free surface), the wall particles'
  pressure extrapolated from it (Adami et al. 2012) was negative too, and the wall pulled one
  particle past its first row (x = -0.0059 m, the row at -0.005 m).
- at 2 x the resolution (dp = 0.005 m, 7 200 particles, to 1.2 s, outside the tests): 24 487 steps,
  227 s on the loaded machine, 0 outside (2 from 0.167 s before the clamp), p_wall_foot 72.0 kPa,
  rho/rho0 [0.9420, 1.0754], energy growth 0.
- slow, 4 x the resolution (dp = 0.0025 m, 28 800 particles), twice: EXPECTED FAILURE (xfail
  strict).  Measured (one run, 65 min on the loaded machine, 13 steps/s): every bound held to
  1.19 s (rho/rho0 [0.99, 1.07], 0 outside, largest speed 9.1 m/s); then the lowest density fell
  from 0.98 to 0.15 rho0 in 40 ms and went negative at 1.232 s, step 51 160 (the program stopped
  with "density that is not positive ... reduce time.cfl or check the case").  It was a spray
  droplet of four particles thrown 2.96 m high by the plunging jet, in tension (-24 kPa),
  collapsed to 0.1-0.3 dp and orbiting each other at ~2 m/s: Tait's tension pulls them ever
  tighter and faster, and the continuity equation integrated through those orbits drifts their
  density down (delta-SPH and the artificial viscosity play no part: without either it fails the
  same).  ``cases/hard/spray_droplet_2d.toml`` reproduces it in seconds (below).  Taking the
  tension away, ``effects.tait_eos.minimum_pressure`` (opt-in; 0 = no tension, as many WCSPH codes
  clip it), keeps that droplet's density positive (a cavitation-like floor of -50 kPa does not,
  -10 kPa nearly: one seed of twelve fails, -1 kPa does), but is no cure for the dam break: the
  same 4 x run with the floor at 0 (once, outside the tests, 82 min) fails later, negative density
  at 1.512 s (step 64 000), with free-surface particles expanding to 0.24 rho0 untethered, 6
  particles outside the walls and rho/rho0 up to 1.11.  Since 2026-12-21 the case cuts tension at
  -10 kPa and holds the density at that pressure's below it (``density_floor``: the liquid
  separates instead of stretching): the 4 x run goes to 1.6 s (72 min, 67 055 steps, no NaN, rho/rho0
  [0.9916, 1.1165], energy growth 0), but the density passes 1.1 twice (1.1165 at 1.221 s) and 3
  particles are outside from 1.541 s: still a strict xfail, on its bounds now, not a crash.

``cases/hard/spray_droplet_2d.toml``, four particles squeezed to 0.15 dp at 980 kg/m^3 (-23 kPa)
with random velocities of +-1.5 m/s, six seeds, to 0.1 s (default run, seconds): with Tait's full
tension (xfail strict) four seeds reach a negative density by 0.022-0.067 s and one is flung 40 m
apart; with ``minimum_pressure = 0`` the droplet flies apart, lowest density 179-231 kg/m^3.

``cases/sph_squeezed_sphere.toml`` at 5 x its squeeze rate (``effects.wall_motion.walls[0].frequency``
2 -> 10 Hz; largest wall speed, at the poles, 2 R a pi f / 1.1^3 = 0.94 m/s = 0.094 c0), one squeeze and release (0.06 + 0.1 s), twice:
pressure probe ``p_pole`` on the vessel at the pole (the wall moves inwards fastest there), bound
p_b + 2 rho0 R a_pole = 17.8 kPa (a_pole = 2 R a (2 pi f)^2 / 2 = 79 m/s^2, the pole's largest
acceleration; p_b = 2 kPa the background); rho/rho0 within [(1 - p_b/B)^(1/7), (1 + (17.8 kPa -
p_b)/B)^(1/7)] = [0.978, 1.112] (no cavitation: p > 0); fluid volume sum m/rho within 1 % of its
value at the start of the squeeze (the squeeze keeps the enclosed volume); energy against the
work of the moving wall (the wall terms' work and the wall's density rate: ``inputs``).  Measured:
366 steps, p_pole 9.8 kPa, rho/rho0 [0.9903, 1.0579], volume within 0.51 %, largest speed 1.05 m/s,
energy growth 0 (the energy stays below its start plus the wall's work throughout), 0 outside,
identical twice.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from tests.conftest import CASES
from tests.hard_cases import stability

G = 9.81
ENERGY_REL = 1e-3
DENSITY = (0.9, 1.1)                     # rho/rho0: weakly compressible, +-10 %

DAM_3D = CASES / "dam_break_3d.toml"
DAM_2D = CASES / "dam_break_2d.toml"
SPHERE = CASES / "sph_squeezed_sphere.toml"


def water_hammer(rho0: float, c0: float, height: float) -> float:
    """rho0 c0 U (Pa), U = 2 sqrt(g H): the acoustic pressure of a dry-bed front (Ritter) stopped by a wall."""
    return rho0 * c0 * 2.0 * math.sqrt(G * height)


# -- the 3D dam break onto the obstacle ------------------------------------------------------
DAM_3D_SETS = (
    "time.end=0.75", "output.probe_interval=1e-3",
    'probes=[{name="energy", kind="energy_budget"}, {name="p_obstacle", kind="pressure", point=[2.415, 0.0, 0.03]},'
    ' {name="obstacle_force", kind="wall_force", box_min=[2.40, -0.21, -0.1], box_max=[2.6, 0.21, 0.17]},'
    ' {name="max_speed", kind="max_speed"}]')
P_3D = water_hammer(1000.0, 32.85, 0.55)   # 153 kPa


def check_dam_break(run: stability.HardRun, probe: str, force: str, bound: float, hit: float,
                    inside: bool = True) -> None:
    """The dam break's bounds: the pressure ``probe`` below the water-hammer ``bound`` and above
    ``hit`` (the front got there); ``inside`` off where the walls' leak is a test of its own."""
    growth = stability.energy_growth(run)
    print(stability.bounds(run, **{f"{probe}_peak_Pa": stability.peak(run, probe),
                                   f"{force}_peak": stability.peak(run, force)},
                           max_speed_m_s=stability.peak(run, "max_speed"), energy_growth=growth,
                           water_hammer_Pa=bound))
    stability.finite(run)
    if inside:
        stability.inside(run)
    stability.density_bounded(run, *DENSITY)
    stability.bounded(run, probe, bound)
    stability.energy_not_growing(run, ENERGY_REL)
    assert stability.peak(run, probe) > hit, f"the front never reached {probe}"


def check_dam_3d(run: stability.HardRun) -> None:
    check_dam_break(run, "p_obstacle", "obstacle_force", P_3D, 1e3)


def test_dam_break_3d_obstacle_coarse(tmp_path):
    check_dam_3d(stability.run(DAM_3D, tmp_path / "a", "fluid.spacing=0.0614", *DAM_3D_SETS))   # 1.228 m / 20


@pytest.mark.slow
def test_dam_break_3d_obstacle_full(tmp_path):
    one, two = (stability.run(DAM_3D, tmp_path / k, *DAM_3D_SETS, timeout=3600) for k in ("a", "b"))
    check_dam_3d(one)
    stability.repeatable(one, two)


# -- the 2D dam break against the wall -------------------------------------------------------
DAM_2D_SETS = (
    "time.end=1.6", "effects.particle_walls.regions[0].max=[1.61, 2.0]", "output.snapshot_interval=0.2",
    # the run goes on past particles outside so that every bound is measured; ``inside`` counts them
    "watch.leak_allowed=1000",
    'probes=[{name="energy", kind="energy_budget"}, {name="p_wall_foot", kind="pressure", point=[1.605, 0.03]},'
    ' {name="right_wall_force", kind="wall_force", box_min=[1.61, 0.0], box_max=[1.8, 2.5]},'
    ' {name="max_speed", kind="max_speed"}]')
P_2D = water_hammer(1000.0, 35.0, 0.6)     # 170 kPa
def check_dam_2d_bounded(run: stability.HardRun) -> None:
    check_dam_break(run, "p_wall_foot", "right_wall_force", P_2D, 1e4, inside=False)


@pytest.fixture(scope="module")
def dam_2d(tmp_path_factory):
    return stability.run(DAM_2D, tmp_path_factory.mktemp("dam_2d") / "a", *DAM_2D_SETS)


@pytest.mark.slow   # 62 s; the default run keeps the coarse 3D dam break
def test_dam_break_2d_bounded(dam_2d):
    check_dam_2d_bounded(dam_2d)


@pytest.mark.slow
def test_dam_break_2d_inside(dam_2d):
    stability.inside(dam_2d)


@pytest.mark.slow
def test_dam_break_2d_repeatable(dam_2d, tmp_path):
    stability.repeatable(dam_2d, stability.run(DAM_2D, tmp_path / "b", *DAM_2D_SETS))


DAM_2D_FINE = ("fluid.spacing=0.0025",)   # 4 x the case's resolution


@pytest.mark.slow
@pytest.mark.xfail(strict=True, raises=AssertionError, reason=(
    "measured (dp = 0.0025 m, 28 800 particles, one core, 72 min): with the case's tension cut-off at "
    "-10 kPa and its density floor it runs to 1.6 s (67 055 steps, no NaN, lowest density 0.9916 rho0, "
    "energy growth 0) but the density peaks at 1.1165 rho0 at t = 1.221 s (2 of 1 583 samples above "
    "1.1) and 3 particles are outside the walls from 1.541 s.  Before the floor: negative density at "
    "1.232 s, a four-particle spray droplet in tension (-24 kPa) collapsed to 0.1-0.3 dp "
    "(test_spray_droplet_in_tension_*).  Diagnosed 2026-12-22 (the run repeated to 1.5 s: the same 1.11646 at "
    "1.2214 s; restarts from its 1.25 s checkpoint to 1.6 s, every step checked): the spike is the water hammer "
    "of spray falling back at 6.6 m/s, (1 + 7 U/c0)^(1/7) = 1.128 at c0 = 35 m/s, which is 10 x the front's "
    "speed but the run reaches 8.2 m/s (Mach 0.23); the leaks are spray particles at the tension cut-off "
    "(-10 kPa, orbiting in clusters at up to 7.6 m/s) hitting the left wall and stopping half a row too deep "
    "(3, at 1.541-1.595 s), and a film particle in tension creeping into the right wall (1, 1.549 s): 4 past "
    "the first row when every step is checked, 3 at the watch's samples; with "
    "the fluid side of the wall pairs held at the background (the film's pull gone) 1 leak (spray, 1.481 s), "
    "but the 1 x run's wall-foot peak rose from 33 to 98 kPa and its energy growth from 5e-6 to 3e-4: not kept"))
def test_dam_break_2d_fine_stays_stable(tmp_path):
    one, two = (stability.run(DAM_2D, tmp_path / k, *DAM_2D_SETS, *DAM_2D_FINE, timeout=7200) for k in ("a", "b"))
    check_dam_2d_bounded(one)
    stability.inside(one)
    stability.repeatable(one, two)


# -- the squeezed sphere at 5 x its squeeze rate ---------------------------------------------
SQUEEZE_RATE = 10.0                        # Hz: 5 x the case's 2 Hz
SPHERE_SETS = (
    f"effects.wall_motion.walls[0].frequency={SQUEEZE_RATE}", f"time.end={0.06 + 1.0 / SQUEEZE_RATE}",
    "output.probe_interval=1e-3",
    'probes=[{name="energy", kind="energy_budget"}, {name="volume", kind="volume"},'
    ' {name="p_pole", kind="wall_pressure", wall="vessel", point=[0.0, 0.0, 0.1], radius=0.04},'
    ' {name="max_speed", kind="max_speed"}]')
# the moving wall's work on the fluid: its pressure, repulsion and viscous terms, its density rate
WALL_WORK = ("work_wall_pressure", "work_wall_repulsion", "work_wall_viscosity", "internal_wall_weight")


def test_squeezed_sphere_5x_rate(tmp_path):
    one, two = (stability.run(SPHERE, tmp_path / k, *SPHERE_SETS) for k in ("a", "b"))
    R, a, f, t0 = 0.1, 0.2, SQUEEZE_RATE, 0.06
    rho0, c0, p_b = 1000.0, 10.0, 2000.0
    B = rho0 * c0 ** 2 / 7.0
    a_pole = 2.0 * R * a * (2.0 * math.pi * f) ** 2 / 2.0
    p_max = p_b + 2.0 * rho0 * R * a_pole
    lo, hi = (1.0 - p_b / B) ** (1 / 7), (1.0 + (p_max - p_b) / B) ** (1 / 7)
    t, volume = one.series["time"], one.series["volume"]
    v0 = volume[np.searchsorted(t, t0)]
    squeeze = t >= t0
    volume_error = float(np.abs(volume[squeeze] / v0 - 1.0).max())
    growth = stability.energy_growth(one, inputs=WALL_WORK)
    print(stability.bounds(one, p_pole_peak_Pa=stability.peak(one, "p_pole"), p_bound_Pa=p_max,
                           density_bound=f"[{lo:.4f}, {hi:.4f}]", volume_error=volume_error,
                           max_speed_m_s=stability.peak(one, "max_speed"), energy_growth=growth))
    stability.finite(one)
    stability.inside(one)
    stability.density_bounded(one, lo, hi)
    stability.bounded(one, "p_pole", p_max)
    stability.energy_not_growing(one, ENERGY_REL, inputs=WALL_WORK)
    assert volume_error < 0.01, f"fluid volume off its value at the start of the squeeze by {volume_error:.3%}"
    assert stability.peak(one, "p_pole") > p_b, "the squeeze put no pressure on the pole"
    stability.repeatable(one, two)


# -- a spray droplet in tension --------------------------------------------------------------
DROPLET = CASES / "hard" / "spray_droplet_2d.toml"
DROPLET_SEEDS = range(6)


def droplet(seed: int, sets: tuple[str, ...] = ()):
    """The four-particle droplet squeezed to 0.15 dp at 980 kg/m^3 with random velocities (+-1.5
    m/s, no net momentum), ready to run (a ``Simulation``)."""
    from particle_code.program import Simulation
    from tests.sph.harness import load

    sim = Simulation(load(DROPLET, list(sets)))
    f = sim.state.fluid
    v = np.random.default_rng(seed).uniform(-1.5, 1.5, (len(f["velocity"]), 2))
    f["velocity"][:, :2] = v - v.mean(0)
    f["density"][:] = 980.0
    centre = f["position"].mean(0)
    f["position"][:] = centre + 0.15 * (f["position"] - centre)
    return sim


def droplet_lowest_density(seed: int, sets: tuple[str, ...] = ()) -> float:
    """The droplet (``droplet``) run to 0.1 s: its lowest density (kg/m^3), or the program's error."""
    from particle_code.neighbours import GridTooLarge
    from particle_code.program import SimulationFailed
    from tests.sph.harness import run_until

    sim = droplet(seed, sets)
    lowest = [np.inf]
    try:
        run_until(sim, 0.1, every=0.0, callback=lambda s: lowest.append(s.state.fluid["density"].min()))
    except (SimulationFailed, GridTooLarge) as err:     # negative density; flung apart
        return str(err)[:90]
    return float(min(lowest))


@pytest.mark.xfail(strict=True, raises=AssertionError, reason=(
    "measured: the droplet in tension collapses to a tight cluster whose particles orbit each other "
    "ever faster (the tension's pull p/rho^2 grows as the density falls); the continuity equation, "
    "integrated through those orbits, drifts the density down until it is negative (seeds 0, 2, 3, 5, "
    "at 0.022-0.067 s; seed 1 is flung 40 m apart, seed 4 ends at 526 kg/m^3): the 4 x 2D dam break "
    "failed so at 1.232 s.  tait_eos.minimum_pressure = 0 (no tension) saves the droplet (next test) "
    "but not the 4 x dam break (negative density at 1.512 s)"))
def test_spray_droplet_in_tension_keeps_a_positive_density():
    lowest = [droplet_lowest_density(seed) for seed in DROPLET_SEEDS]
    print("lowest density per seed:", lowest)
    assert all(isinstance(d, float) and d > 0 for d in lowest), lowest


def test_spray_droplet_without_tension_keeps_a_positive_density():
    """``tait_eos.minimum_pressure = 0`` (no tension): the droplet flies apart and its density stays
    positive: measured 179-231 kg/m^3 at the lowest (what it loses of its kernel overlap, at most
    3 m W(0) = 743 kg/m^3 from 980, and the drift of its first steps while still bound), bound 100."""
    lowest = [droplet_lowest_density(seed, ("effects.tait_eos.minimum_pressure=0.0",)) for seed in DROPLET_SEEDS]
    print("lowest density per seed, no tension:", lowest)
    assert all(isinstance(d, float) and d > 100.0 for d in lowest), lowest


def test_spray_droplet_with_the_density_floor_stays_at_or_above_it():
    """``minimum_pressure`` with ``density_floor``: the liquid separates instead of stretching.  At
    p_min = -10 kPa (rho_min = rho0 ((p_min/B) + 1)^(1/7) = 991.63 kg/m^3) the droplet stays
    bound, a tight cluster in tension, and no particle's density falls below rho_min after the
    start (1e-12 relative); at p_min = 0 it flies apart (every pair more than a kernel support
    apart at 0.1 s) at rho0.  Without the floor: negative density (the xfail above) or, at
    p_min = 0, 179-231 kg/m^3 (the test above)."""
    from tests.sph.harness import run_until

    B = 1000.0 * 35.0 ** 2 / 7.0
    for p_min, apart in ((-1e4, False), (0.0, True)):
        rho_min = 1000.0 * (p_min / B + 1.0) ** (1.0 / 7.0)
        sets = (f"effects.tait_eos.minimum_pressure={p_min}", "effects.tait_eos.density_floor=true")
        for seed in DROPLET_SEEDS:
            sim = droplet(seed, sets)
            lowest = [np.inf]
            run_until(sim, 0.1, every=0.0,
                      callback=lambda s: s.state.t > 0 and lowest.append(s.state.fluid["density"].min()))
            f = sim.state.fluid
            x = f["position"][:f.count]
            gaps = np.linalg.norm(x[:, None] - x[None], axis=2)[np.triu_indices(f.count, 1)]
            print(f"p_min {p_min:g} Pa, seed {seed}: lowest density {min(lowest):.10g} kg/m^3 "
                  f"(floor {rho_min:.10g}), pairs {gaps.min():.4f}-{gaps.max():.4f} m apart")
            assert min(lowest) >= rho_min * (1 - 1e-12), (p_min, seed, min(lowest))
            assert (gaps.min() > 2 * 1.5 * 0.0025) == apart, (p_min, seed, gaps)
