"""DEM spheres wetted by the fluid through their exact surface (fluid_solid/wet_spheres.py), and the
DEM sub-stepped inside the fluid's step (fluid_solid/substeps.py).

- A sphere's sheet is its exact surface: distance |x - c| - R, radial normal, the surface velocity
  V + omega x R n, curvature -1/R; one sheet per clump (its nearest member); a particle with no free
  slot is counted, not overwritten.
- Momentum: a sphere moving and spinning through liquid in a fully periodic box without gravity
  (cases/wet_sphere_periodic.toml): the linear momentum of liquid plus sphere stays at its start to
  round-off (1e-12 of it) while the sphere hands a fifth of it to the liquid; the sphere's spin
  decays at every step, never grows.
- The fluid is not filled inside a sphere or within half a spacing of it.
- A sphere too small for the kernel exits 2 naming its key, nothing written.
- Sub-steps (cases/wet_sphere_on_floor.toml, contact 1e6 N/m): every fluid step holds
  ceil(dt / (cfl x the DEM limit)) DEM sub-steps; while the sphere falls free, its velocity gains
  exactly the held impulse (fluid force + weight) dt / m in each fluid step (1e-12); to the landing
  its path matches the run that takes the DEM's step for everything within 2 % of the fall.
- Slow (-m slow): the sphere sinking at Re = 0.04 on the axis of a cylindrical tank
  (cases/sphere_sinking_stokes.toml) reaches Stokes' speed with Haberman & Sayre's wall factor
  within 10 % (VALIDATION.md).  Measured at R = 3 dp with the extrapolated mirror velocity of the
  case: -2.7 % (26 984 particles, 7 404 steps, 1 420 s on one thread); at R = 4 dp -6.1 %, still
  falling at 0.8 s; with the mirror moving with the surface +15.6 % at R = 3 dp, +4.2 % at R = 4 dp
  (the case file has the trend).
"""
import math

import h5py
import numpy as np
import pytest

from particle_code.fluid_solid import wet_spheres as ws
from tests.conftest import CASES, run_case
from tests.sph import wall_cases as wcs

PERIODIC = CASES / "wet_sphere_periodic.toml"
FLOOR = CASES / "wet_sphere_on_floor.toml"
STOKES = CASES / "sphere_sinking_stokes.toml"


def _sheets(x, centre, radius, velocity, omega, body, S=3, taken=0):
    n = len(x)
    count = np.full(n, taken, np.int64)
    dist, kappa = np.zeros((n, S)), np.zeros((n, S))
    normal, wvel = np.zeros((n, S, 3)), np.zeros((n, S, 3))
    cell, dropped = np.full((n, S), -1, np.int64), np.zeros(n, np.int64)
    cand = np.tile(np.arange(len(centre)), n)
    start = np.arange(n + 1, dtype=np.int64) * len(centre)
    ws.sphere_sheets(np.asarray(x, float), np.zeros(3), np.asarray(centre, float), np.asarray(radius, float),
                     np.asarray(velocity, float), np.asarray(omega, float), np.asarray(body, np.int64), start, cand,
                     0.05, 100.0, count, dist, normal, wvel, kappa, cell, dropped)
    return count, dist, normal, wvel, kappa, cell, dropped


def test_a_sphere_sheet_is_its_exact_surface():
    c, R, V, w = np.array([0.1, 0.2, 0.3]), 0.04, np.array([0.5, -0.2, 0.1]), np.array([3.0, -1.0, 2.0])
    n_true = np.array([2.0, -1.0, 2.0]) / 3.0
    x = c + (R + 0.01) * n_true
    count, dist, normal, wvel, kappa, cell, dropped = _sheets([x], [c], [R], [V], [w], [-1])
    assert count[0] == 1 and cell[0, 0] == -2 and dropped[0] == 0
    assert dist[0, 0] == pytest.approx(0.01, abs=1e-15)
    np.testing.assert_allclose(normal[0, 0], n_true, atol=1e-15)
    np.testing.assert_allclose(wvel[0, 0], V + np.cross(w, R * n_true), atol=1e-15)
    assert kappa[0, 0] == pytest.approx(-1.0 / R)
    # beyond the cut-off (0.05 m from the surface): no sheet
    assert _sheets([c + (R + 0.06) * n_true], [c], [R], [V], [w], [-1])[0][0] == 0


def test_one_sheet_per_clump_and_no_overwrite_when_full():
    x = [[0.0, 0.0, 0.0]]
    centres = [[0.05, 0.0, 0.0], [0.0, 0.045, 0.0], [0.0, 0.0, -0.06]]
    zero = np.zeros((3, 3))
    # members 0 and 1 of clump 7 and a free sphere: two sheets, the clump's its nearer member (1)
    count, dist, _, _, _, cell, _ = _sheets(x, centres, [0.02] * 3, zero, zero, [7, 7, -1])
    assert count[0] == 2
    assert sorted(cell[0, :2]) == [-4, -3]
    assert dist[0, list(cell[0]).index(-3)] == pytest.approx(0.025)
    # two slots already taken by walls: the one left goes to the first sphere, the next is dropped
    count, _, _, _, _, cell, dropped = _sheets(x, centres, [0.02] * 3, zero, zero, [-1, -1, -1], taken=2)
    assert count[0] == 3 and cell[0, 2] == -2 and dropped[0] == 1


def _momentum(state):
    f, g = state.fluid, state.grains
    return (f["mass"][:, None] * f["velocity"]).sum(0) + (g["mass"][:, None] * g["velocity"]).sum(0)


def test_liquid_and_sphere_exchange_momentum_to_round_off():
    sim = wcs.simulation(PERIODIC)
    state = sim.state
    g = state.grains
    p0 = _momentum(state)
    spin = [g["angular_velocity"][0, 2]]
    while state.t < 0.05:
        sim.advance(sim.time_step())
        drift = np.abs(_momentum(state) - p0).max()
        assert drift < 1e-12 * np.linalg.norm(p0), (state.steps, drift)
        spin.append(g["angular_velocity"][0, 2])
    v = g["velocity"][0, 0]
    print(f"{state.steps} steps: sphere speed 0.1 -> {v:.4f} m/s, spin 20 -> {spin[-1]:.3f} rad/s, "
          f"momentum drift {drift:.1e} kg m/s of {np.linalg.norm(p0):.3e}")
    assert v < 0.085                                   # measured 0.078: the liquid took momentum
    assert np.all(np.diff(spin) < 0)                   # the spin decays at every step
    assert spin[-1] < 0.99 * spin[0]                   # measured 19.54


def test_fluid_is_not_filled_inside_a_sphere():
    from particle_code.sph.setup import region_points
    from scene.case import load_case

    case = load_case(PERIODIC)
    sim = wcs.simulation(PERIODIC)
    lattice = region_points(case["fluid"]["regions"][0], 3, 0.01)
    near = np.linalg.norm(lattice - 0.09, axis=1) < 0.03 + 0.005 - 1e-9
    assert near.sum() > 4 / 3 * math.pi * 3 ** 3             # more than the sphere's own lattice volume
    assert sim.state.fluid.count == len(lattice) - near.sum()
    assert np.linalg.norm(sim.state.fluid["position"] - 0.09, axis=1).min() >= 0.035 - 1e-9


def test_a_sphere_smaller_than_the_kernel_exits_2(tmp_path):
    out = tmp_path / "out"
    proc = run_case(PERIODIC, out, "--set", "granular.spheres[0].radius=0.02", timeout=300)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert "granular.spheres[0].radius" in proc.stderr and "kernel supports" in proc.stderr
    assert not out.exists()


def _fall(substeps: bool, t_end: float):
    """The floor case to ``t_end`` s, with or without ``dem_substeps``: (sim, [(t, z, vz)] per fluid step,
    [(dt, DEM steps, velocity change, held impulse / m)] per fluid step)."""
    from particle_code.program import Simulation
    from scene.case import load_case

    case = load_case(FLOOR)
    if not substeps:
        del case["effects"]["dem_substeps"]
    sim = Simulation(case)
    state = sim.state
    g = state.grains
    m = g["mass"][0]
    weight = m * state.gravity
    path, steps = [], []
    while state.t < t_end - 1e-12:
        v0, calls = g["velocity"][0].copy(), sim.step.calls["dem_integrator"]
        dt = sim.advance(sim.time_step())
        steps.append((dt, sim.step.calls["dem_integrator"] - calls, g["velocity"][0] - v0,
                      (state.solid_sheets.force[0] + weight) * dt / m))
        path.append((state.t, g["position"][0, 2], g["velocity"][0, 2]))
    return sim, np.array(path), steps


def test_dem_substeps_hold_the_fluid_impulse_and_follow_the_resolved_run():
    sim, path, steps = _fall(True, 0.012)
    limit = min(e.max_time_step(sim.state) for e in sim.step.effects if e.name == "linear_spring_dashpot")
    cfl = sim.case["time"]["cfl"]
    falling = np.cumprod(path[:, 1] > 0.03).astype(bool)     # before the first touch of the floor
    assert falling.sum() > 10
    for (dt, n, dv, impulse), free in zip(steps, falling):
        assert n == math.ceil(dt / (cfl * limit) * (1 - 1e-9)) and n >= 2
        if free:
            np.testing.assert_allclose(dv, impulse, rtol=0, atol=1e-12 * np.abs(impulse).max())
    resolved, rpath, _ = _fall(False, 0.012)
    assert resolved.state.steps > 1.9 * sim.state.steps
    z = np.interp(rpath[:, 0], path[:, 0], path[:, 1])
    fall = 0.0305 - rpath[:, 1].min()
    print(f"{sim.state.steps} fluid steps with {steps[0][1]} DEM sub-steps against {resolved.state.steps}; "
          f"largest path difference {np.abs(z - rpath[:, 1]).max() * 1e6:.2f} um of a {fall * 1e6:.0f} um fall")
    assert np.abs(z - rpath[:, 1]).max() < 0.02 * fall


@pytest.mark.slow
def test_sphere_sinks_at_the_stokes_speed_with_the_wall_factor(tmp_path):
    """Mean sinking speed over 0.5-0.8 s against U = U_St / K (Haberman & Sayre 1958; the case file);
    measured -2.7 %."""
    proc = run_case(STOKES, tmp_path, "--set", "output.plots=false", timeout=5400)
    assert proc.returncode == 0, proc.stderr[-3000:]
    with h5py.File(tmp_path / "timeseries.h5") as f:
        t, w = f["time"][()], f["sphere_velocity"][()][:, 2]
    lam = 0.25
    K = (1 - 0.75857 * lam ** 5) / (1 - 2.1050 * lam + 2.0865 * lam ** 3 - 1.7068 * lam ** 5 + 0.72603 * lam ** 6)
    U = 2 / 9 * (3000.0 - 1000.0) * 9.81 * 0.01 ** 2 / 10.0 / K
    late = (t >= 0.5) & (t <= 0.8)
    print(f"sinking speed {-w[late].mean():.5f} m/s against {U:.5f} m/s ({-w[late].mean() / U - 1:+.1%})")
    assert -w[late].mean() == pytest.approx(U, rel=0.10)
