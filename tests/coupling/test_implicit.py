"""Implicit (strongly coupled) steps: acceleration, save and restore, and the coupled runs.

- The accelerations (coupling/acceleration.py) on linear fixed-point problems
  x = A x + b whose plain iteration diverges (the added-mass situation): each
  reaches the exact solution (I - A)^-1 b to 1e-10; Aitken is exact in two
  updates for a scalar map; IQN-ILS in at most n + 1 for an n-dimensional one
  (its secant model is then the exact inverse Jacobian).
- Save and restore in memory: re-running coupling steps from a restored state
  with the same interface input gives the same particle and structure state
  bit for bit (fluid with triangle-patch walls and wall weights, fluid with
  particle walls, DEM spheres with wall contacts, polyhedral blocks, a coupled
  run's moving interface patches; the Newmark solver).
- Two programs: a prescribed load does not depend on the motion, so an implicit
  step converges at its second pass and the history equals the staggered
  run's; a step that cannot converge ends the run (or warns) as the case says;
  an implicit run restarted from its checkpoint ends where the uninterrupted
  one does.
"""
from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from coupling.acceleration import ACCELERATIONS
from tests.conftest import CASES, run_case


# ----------------------------------------------------------------------------- accelerations
def _iterate(acceleration, A, b, x0, tol=1e-12, limit=200):
    """Fixed-point iterations of x~ = A x + b (displacement block = all of x); (x, iterations)."""
    n = len(b)
    acceleration.begin_step()
    x = x0.copy()
    for k in range(limit):
        x_tilde = A @ x + b
        if np.linalg.norm(x_tilde - x) <= tol * np.linalg.norm(x_tilde):
            acceleration.end_step()
            return x_tilde, k + 1
        x = acceleration.next_iterate(x, x_tilde, slice(0, n))
    raise AssertionError(f"{acceleration.name}: no convergence in {limit} iterations")


@pytest.fixture
def diverging():
    """A 6 x 6 map with eigenvalues -3 .. -0.5 (plain iteration diverges) and its solution."""
    rng = np.random.default_rng(7)
    Q, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    A = Q @ np.diag([-3.0, -2.0, -1.5, -1.0, -0.7, -0.5]) @ Q.T
    b = rng.normal(size=6)
    return A, b, np.linalg.solve(np.eye(6) - A, b)


@pytest.mark.parametrize("name", ["aitken", "iqn-ils"])
def test_acceleration_converges_where_plain_iteration_diverges(diverging, name):
    A, b, exact = diverging
    # a loose QR filter drops a column here and costs one more iteration (9); 1e-8 keeps them all
    x, iterations = _iterate(ACCELERATIONS[name](relaxation=0.1, filter=1e-8), A, b, np.zeros(6))
    print(f"{name}: {iterations} iterations")
    assert np.abs(x - exact).max() <= 1e-10 * np.abs(exact).max()
    if name == "iqn-ils":
        assert iterations <= 6 + 2  # n + 1 updates, plus the first residual and the final check


def test_constant_relaxation_converges_with_a_small_factor(diverging):
    A, b, exact = diverging
    # x + w (A x + b - x): the eigenvalues 1 + w (lambda - 1) lie in (-1, 1) for w < 2 / 4
    x, _ = _iterate(ACCELERATIONS["constant"](relaxation=0.4), A, b, np.zeros(6), limit=500)
    assert np.abs(x - exact).max() <= 1e-10 * np.abs(exact).max()


def test_aitken_is_exact_for_a_scalar_map():
    aitken = ACCELERATIONS["aitken"](relaxation=0.5)
    A, b = np.array([[-4.0]]), np.array([1.0])
    aitken.begin_step()
    x = np.zeros(1)
    for _ in range(2):
        x = aitken.next_iterate(x, A @ x + b, slice(0, 1))
    assert x[0] == pytest.approx(1.0 / 5.0, rel=1e-14)


def test_secondary_data_follows_the_same_combination():
    """The velocity block is combined with the displacement block's coefficients: a velocity that
    is an affine function v = c + s d of its displacement stays that function of the iterate."""
    rng = np.random.default_rng(3)
    A = -2.0 * np.eye(3) + 0.3 * rng.normal(size=(3, 3))
    b = rng.normal(size=3)
    c, s = rng.normal(size=3), 40.0
    for name in ("aitken", "iqn-ils", "constant"):
        acc = ACCELERATIONS[name](relaxation=0.3)
        acc.begin_step()
        d = np.zeros(3)
        x = np.concatenate([d, c + s * d])
        for _ in range(5):
            d_tilde = A @ x[:3] + b
            x = acc.next_iterate(x, np.concatenate([d_tilde, c + s * d_tilde]), slice(0, 3))
            assert np.abs(x[3:] - (c + s * x[:3])).max() <= 1e-12 * s * np.abs(x[:3]).max()


def test_iqn_ils_reuses_past_steps():
    """With the columns of past steps kept, a step of a slowly changing linear problem needs
    fewer iterations than without them."""
    rng = np.random.default_rng(11)
    Q, _ = np.linalg.qr(rng.normal(size=(8, 8)))
    A = Q @ np.diag(np.linspace(-3.0, -0.2, 8)) @ Q.T
    counts = {}
    for reuse in (0, 4):
        acc = ACCELERATIONS["iqn-ils"](relaxation=0.1, reuse=reuse)
        x = np.zeros(8)
        total = 0
        for n in range(6):
            x, k = _iterate(acc, A, np.sin(np.arange(8) + 0.1 * n), x, tol=1e-10)
            total += k
        counts[reuse] = total
    print("iterations over 6 steps, reuse 0 / 4:", counts)
    assert counts[4] < counts[0]


def test_iqn_ils_state_round_trips():
    acc = ACCELERATIONS["iqn-ils"](relaxation=0.1, reuse=3)
    rng = np.random.default_rng(5)
    A = -1.5 * np.eye(4) + 0.2 * rng.normal(size=(4, 4))
    _iterate(acc, A, rng.normal(size=4), np.zeros(4))
    copy = ACCELERATIONS["iqn-ils"](relaxation=0.1, reuse=3)
    copy.load_state(acc.state())
    b = rng.normal(size=4)
    x1, k1 = _iterate(acc, A, b, np.zeros(4))
    x2, k2 = _iterate(copy, A, b, np.zeros(4))
    assert k1 == k2 and np.array_equal(x1, x2)


# ----------------------------------------------------------------------------- save and restore
def _arrays(sim) -> dict:
    out = {f"{p.kind}/{n}": a.copy() for p in sim.state.particle_sets() for n, a in p.arrays.items()}
    if sim.state.walls is not None:
        out["walls/vertices"] = sim.state.walls.vertices.copy()
        out["walls/vertex_velocity"] = sim.state.walls.vertex_velocity.copy()
    if sim.state.interface is not None:
        out["interface/triangle_load"] = sim.state.interface.triangle_load.copy()
    return out


def _rerun_is_identical(sim, steps: int, before=None) -> None:
    """Advance ``steps`` from a saved state, restore, advance again: the same arrays bit for bit;
    ``before()`` (the interface input) runs before each pass."""
    initial = _arrays(sim)
    for _ in range(3):
        sim.advance()
    saved = sim.save_state()
    t, n = sim.state.t, sim.state.steps
    passes = []
    for _ in range(2):
        if passes:
            sim.restore_state(saved)
            assert (sim.state.t, sim.state.steps) == (t, n)
        if before is not None:
            before()
        for _ in range(steps):
            sim.advance()
        passes.append(_arrays(sim))
    first, second = passes
    assert first.keys() == second.keys()
    moved = [k for k in first if k.endswith("position") and not np.array_equal(first[k], initial[k])]
    assert moved, "the steps must move the particles, or the test shows nothing"
    differ = [k for k in first if not np.array_equal(first[k], second[k], equal_nan=True)]
    assert not differ, f"re-run differs in {differ}"


@pytest.mark.parametrize("case, overrides", [
    ("sph_ww_hydrostatic_box.toml", ["time.end=1"]),          # wall weights on triangle patches
    ("dam_break_2d.toml", ["fluid.spacing=0.04"]),            # particle walls
    ("dem_sand_cushion_sphere.toml", []),                     # spheres, wall contacts, a falling sphere
    ("dem_block_incline.toml", []),                           # polyhedral blocks
], ids=["wall-weights", "particle-walls", "dem-spheres", "dem-blocks"])
def test_particle_rerun_from_restore_is_bitwise_identical(case, overrides):
    from tests.sph.harness import simulation

    sim = simulation(CASES / case, overrides)
    _rerun_is_identical(sim, 25)


def test_coupled_patches_rerun_from_restore_is_bitwise_identical():
    """The interface patches move to the same iterate before each pass (what the implicit
    coupling does): fluid, walls and triangle loads come out the same."""
    from particle_code.interface import rigid_structure
    from particle_code.program import Simulation
    from scene.case import load_case

    case = load_case(CASES / "fsi_water_box_panel.toml", ["structure.response=rigid"])
    patches = rigid_structure(case)
    sim = Simulation(case, interface=patches)
    nv = len(patches.reference)
    bulge = np.zeros((nv, 3))
    x = patches.reference
    bulge[:, 2] = -2e-4 * np.sin(np.pi * x[:, 0] / 0.4) * np.sin(np.pi * x[:, 1] / 0.4)
    _rerun_is_identical(sim, 10, before=lambda: patches.move(bulge, bulge / 1e-3))


def test_structure_rerun_from_restore_is_bitwise_identical():
    from fem_code.model import StructuralModel, StructuralSolver
    from scene.case import load_case

    case = load_case(CASES / "fsi_water_box_panel.toml")
    model = StructuralModel(case)
    solver = StructuralSolver(model, 1e-3)
    solver.init(0.0)
    F = np.zeros((model.interface.nvertices, 3))
    F[:, 2] = -3.0
    solver.step(F)
    saved = solver.save()
    runs = []
    for _ in range(2):
        solver.restore(saved)
        for _ in range(3):
            solver.step(F)
        runs.append((solver.u.copy(), solver.v.copy(), solver.a.copy(), solver.energy()))
    assert np.abs(runs[0][0]).max() > 1e-9
    for a, b in zip(runs[0][:3], runs[1][:3]):
        assert np.array_equal(a, b)
    assert runs[0][3] == runs[1][3]


# ----------------------------------------------------------------------------- two programs
PRESCRIBED = CASES / "coupled_tank_prescribed_load.toml"


def _summary(out):
    return json.loads((out / "summary.json").read_text())


@pytest.mark.mpi
def test_implicit_dead_load_converges_at_second_pass_and_equals_staggered(tmp_path):
    staggered, implicit = tmp_path / "staggered", tmp_path / "implicit"
    proc = run_case(PRESCRIBED, staggered, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    # relaxation 1 and no reuse: the second iterate is the structure's own first answer
    proc = run_case(PRESCRIBED, implicit, "--set", "coupling.scheme=implicit", "--set", "coupling.tolerance=1e-10",
                    "--set", "coupling.relaxation=1", "--set", "coupling.reuse=0", timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    report = _summary(implicit)["fem"]["coupling"]
    print(report)
    with h5py.File(implicit / "timeseries.h5") as f:
        iterations = f["structure/coupling/iterations"][()]
    assert np.all(iterations == 2)  # pass 1 moves the structure, pass 2 sees the same forces
    assert report["mean_iterations"] == 2 and report["unconverged_steps"] == 0
    # the structure ends where the staggered run ends (its forces do not depend on the motion)
    a = np.load(staggered / "structure_displacement.npy")
    b = np.load(implicit / "structure_displacement.npy")
    assert np.abs(a).max() > 1e-7
    assert np.abs(a - b).max() <= 1e-12 * np.abs(a).max()


@pytest.mark.mpi
def test_implicit_tank_with_wall_weights_converges_every_step(tmp_path):
    """Water in the elastic tank at dp = 0.05 m, wall weights on the FEM wet surface: every step
    converges in a few passes (measured: 3 at most).  Before the repeated passes took the first
    pass's wall sheets (``particle_code.pass_record``), particles equidistant from two facets
    of the 24-facet wall flipped between them from pass to pass, the interface force jumped by
    1e-3 of itself, and coupling step 7 never converged (50 iterations, displacement change
    stuck at 2e-3 against the tolerance 1e-3)."""
    out = tmp_path / "tank"
    proc = run_case(CASES / "fsi_hydrostatic_tank.toml", out, "--set", "fluid.spacing=0.05",
                    "--set", "coupling.scheme=implicit", "--set", "coupling.acceleration=iqn-ils",
                    "--set", "time.end=0.02", "--set", "output.plots=false", "--set", "structure.snapshots=false",
                    timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    report = _summary(out)["fem"]["coupling"]
    print(report)
    assert report["unconverged_steps"] == 0 and report["max_iterations_taken"] <= 5


@pytest.mark.mpi
@pytest.mark.parametrize("policy", ["stop", "warn"])
def test_unconverged_step_stops_or_warns(tmp_path, policy):
    """max_iterations = 1 cannot converge a step that moves the structure."""
    out = tmp_path / policy
    proc = run_case(PRESCRIBED, out, "--set", "coupling.scheme=implicit", "--set", "coupling.max_iterations=1",
                    "--set", f"coupling.not_converged={policy}", "--set", "time.end=0.005", timeout=300)
    summary = _summary(out)
    if policy == "stop":
        assert proc.returncode == 1
        assert "did not converge in 1 iterations" in summary["error"]
        assert "coupling step 0" in summary["error"]
    else:
        assert proc.returncode == 0, proc.stderr[-3000:]
        assert "did not converge" in proc.stderr
        assert summary["fem"]["coupling"]["unconverged_steps"] == 5


@pytest.mark.mpi
@pytest.mark.slow   # 30 s: coupled restarts stay in the default suite (test_coupled_prescribed_load.py)
def test_implicit_restart_continues_the_run(tmp_path):
    """IQN-ILS carries columns from step to step: the checkpoint holds them, so the restarted
    run ends where the uninterrupted one ends (FEM side to round-off of the same sums)."""
    implicit = ["--set", "coupling.scheme=implicit", "--set", "coupling.checkpoint_interval=10",
                "--set", "coupling.tolerance=1e-10"]
    full, rest = tmp_path / "full", tmp_path / "rest"
    proc = run_case(PRESCRIBED, full, *implicit, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    half = tmp_path / "half"
    proc = run_case(PRESCRIBED, half, *implicit, "--set", "time.end=0.01", timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    with np.load(half / "checkpoint" / "fem.npz") as ck:
        assert int(ck["step"]) == 10
    proc = run_case(PRESCRIBED, rest, *implicit, "--restart", str(half), timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    a = np.load(full / "structure_displacement.npy")
    b = np.load(rest / "structure_displacement.npy")
    assert np.abs(a - b).max() <= 1e-12 * np.abs(a).max()
