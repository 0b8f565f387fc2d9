"""A water-filled sphere squeezed at two rates; the prescribed wall motion itself (issue 5).

VALIDATION.md, SPH table, "spherical boundary deforming at two rates
(volume-preserving squeeze of a water-filled sphere)": fluid volume within 1 % of
the enclosed volume; no particle outside.  ``cases/sph_squeezed_sphere.toml``:
R = 0.1 m, dp = R/8 (2176 particles), geodesic sphere of 1620 triangles,
wall-weight walls with curvature; after a damped start (0.06 s) the wall is
squeezed and released once, x' = c + diag(s, s, 1/s^2)(x - c) with
s = 1 + 0.2 (1 - cos(2 pi f (t - t0)))/2, at f = 2 Hz (largest wall speed
0.025 c0) and f = 6 Hz (0.075 c0).  Measured at the most squeezed moment
(s = 1.2) and at the end (a sphere again): the fluid volume sum m/rho against the
closed-mesh volume (divergence theorem; det diag(s, s, 1/s^2) = 1 keeps it
constant), every particle inside the mesh and inside the ellipsoid of semi-axes
(s, s, 1/s^2) R the mesh's vertices lie on.

The motion itself: ``wall_motion`` translate gives every vertex of the named wall
the analytic position and velocity (and leaves the other walls alone); the
squeeze's vertex velocities are the time derivative of its positions; bad
parameters are CaseErrors naming the key.
"""
from __future__ import annotations

import math
import time

import numpy as np
import pytest

from particle_code.walls import motion
from scene.schema import CaseError
from tests.sph import harness

CASE = harness.CASES / "sph_squeezed_sphere.toml"


def mesh_volume(mesh) -> float:
    """Volume (m^3) enclosed by a closed triangle mesh with inward normals (divergence theorem).

    V = (1/3) int x . n_out dA = -(1/6) sum_t a . (b x c) for triangles (a, b, c)
    whose (b - a) x (c - a) points inwards.
    """
    a, b, c = (mesh.vertices[mesh.cells[:, k]] for k in range(3))
    return -float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum()) / 6.0


def inside_mesh_margin(x, mesh) -> float:
    """Smallest signed distance (m) of the points x to the planes of a convex mesh's cells (> 0 inside)."""
    a = mesh.vertices[mesh.cells[:, 0]]
    n = mesh.cell_normal
    return float((x @ n.T - np.einsum("ij,ij->i", a, n)[None, :]).min())


def _measure(sim, entry, radius):
    st = sim.state
    f = st.fluid
    fluid_volume = float((f["mass"] / f["density"]).sum())
    enclosed = mesh_volume(st.walls)
    phi, _ = motion.profile(entry, st.t)
    s = 1.0 + entry["amplitude"] * phi
    semi = radius * np.array([s, s, s ** -2])
    r = (f["position"] - np.asarray(entry["center"])) / semi
    return {"t": st.t, "s": s, "error": fluid_volume / enclosed - 1.0, "enclosed": enclosed,
            "q_max": float(np.sqrt((r * r).sum(axis=1).max())),
            "margin": inside_mesh_margin(f["position"], st.walls)}


@pytest.mark.parametrize("frequency", [2.0, 6.0], ids=["2Hz", "6Hz"])
def test_squeezed_sphere_keeps_its_volume(frequency):
    # Measured (2176 particles, dp = 12.5 mm, h = 1.5 dp, c0 = 10 m/s; one thread), fluid
    # volume / enclosed - 1 at the start of the squeeze, the most squeezed moment, the end:
    #   2 Hz (1268 steps): +0.40 %, +0.50 %, +0.55 % (largest during the squeeze 0.57 %)
    #   6 Hz (514 steps):  +0.40 %, +0.19 %, +0.36 % (largest 0.46 %)
    # every particle at least 0.48 dp inside the mesh, ellipsoid radius <= 0.947.  The
    # +0.4 % is already there after the damped start (the lattice over-fills the mesh by
    # 2.2 %; the fluid is compressed into it); at R/dp = 10 (4224 particles) 2 Hz stays
    # within +0.25 %.
    base = harness.load(CASE)
    t0 = base["effects"]["wall_motion"]["walls"][0]["start"]
    t_end = t0 + 1.0 / frequency
    sim = harness.simulation(CASE, [f"effects.wall_motion.walls[0].frequency={frequency}", f"time.end={t_end}"])
    entry = sim.case["effects"]["wall_motion"]["walls"][0]
    radius = sim.case["walls"][0]["radius"]
    worst = {"q_max": 0.0, "margin": math.inf, "error": 0.0}

    def watch(s):
        if s.state.t < t0:                    # the damped start from the lattice is not the squeeze
            return
        m = _measure(s, entry, radius)
        worst["q_max"] = max(worst["q_max"], m["q_max"])
        worst["margin"] = min(worst["margin"], m["margin"])
        worst["error"] = max(worst["error"], m["error"], key=abs)

    start, cpu = time.perf_counter(), time.process_time()
    harness.run_until(sim, t0, every=0.05 / frequency, callback=watch)
    settled = _measure(sim, entry, radius)
    harness.run_until(sim, t0 + 0.5 / frequency, every=0.05 / frequency, callback=watch)
    mid = _measure(sim, entry, radius)
    harness.run_until(sim, t_end, every=0.05 / frequency, callback=watch)
    end = _measure(sim, entry, radius)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    for m in (mid, end):
        worst["q_max"] = max(worst["q_max"], m["q_max"])
        worst["margin"] = min(worst["margin"], m["margin"])
        worst["error"] = max(worst["error"], m["error"], key=abs)
    dp = sim.state.sph.fl.dp
    print(f"squeezed sphere f = {frequency:g} Hz: N = {sim.state.fluid.count}, {sim.state.walls.n_cells} "
          f"triangles, {sim.state.steps} steps, wall time {wall:.1f} s (cpu {cpu:.1f} s)")
    for name, m in (("start of the squeeze", settled), ("most squeezed", mid), ("end", end)):
        print(f"  {name}: t = {m['t']:.4f} s, s = {m['s']:.4f}, fluid volume / enclosed - 1 = "
              f"{m['error']:+.4%}, enclosed {m['enclosed']:.6e} m^3, max ellipsoid radius {m['q_max']:.4f}, "
              f"smallest distance inside the mesh {m['margin'] / dp:.3f} dp")
    print(f"  during the squeeze (every 1/(20 f)): largest |volume error| {abs(worst['error']):.4%}, "
          f"max ellipsoid radius {worst['q_max']:.4f}, smallest distance inside {worst['margin'] / dp:.3f} dp")
    print("  effect wall times (s):", {k: round(v, 1) for k, v in sim.step.wall_time.items()})
    assert abs(mid["s"] - 1.0 - entry["amplitude"]) < 1e-12
    assert abs(end["s"] - 1.0) < 1e-12
    for m in (mid, end):
        assert abs(m["error"]) < 0.01
        assert m["q_max"] < 1.0 and m["margin"] > 0.0
    assert worst["q_max"] < 1.0 and worst["margin"] > 0.0


# ----------------------------------------------------------------- the motion itself
_MOTION_CASE = """
[case]
dimension = 3
[time]
end = 1.0
dt = 0.01
[[walls]]
name = "tank"
shape = "box"
lo = [0.0, 0.0, 0.0]
hi = [1.0, 1.0, 1.0]
spacing = 0.25
[[walls]]
name = "ball"
shape = "sphere"
center = [0.5, 0.5, 0.5]
radius = 0.2
spacing = 0.1
domain = "outside"
[effects.wall_motion]
[[effects.wall_motion.walls]]
{entry}
"""

_TRANSLATE = 'wall = "ball"\nmotion = "translate"\namplitude = [0.01, -0.02, 0.03]\nfrequency = 2.5\nstart = 0.05'
_SQUEEZE = ('wall = "ball"\nmotion = "squeeze"\ncenter = [0.5, 0.5, 0.5]\namplitude = 0.3\nfrequency = 1.5\n'
            'profile = "{profile}"')


def _motion_sim(tmp_path, entry):
    from particle_code.program import Simulation
    from scene.case import load_case

    path = tmp_path / "moving.toml"
    path.write_text(_MOTION_CASE.format(entry=entry))
    return Simulation(load_case(path))


def test_translation_gives_the_exact_position_and_velocity(tmp_path):
    sim = _motion_sim(tmp_path, _TRANSLATE)
    mesh = sim.state.walls
    ball, tank = mesh.region_vertices("ball"), mesh.region_vertices("tank")
    x0 = mesh.vertices.copy()
    normals0 = mesh.cell_normal.copy()
    A, omega, t0 = np.array([0.01, -0.02, 0.03]), 2.0 * math.pi * 2.5, 0.05
    seen = []
    for _ in range(12):
        sim.advance(0.0173)                        # the walls are at the state's time after each step
        t = sim.state.t
        mesh = sim.state.walls
        on = t >= t0
        x_ref = x0[ball] + (A * math.sin(omega * (t - t0)) if on else 0.0)
        v_ref = np.broadcast_to(A * omega * math.cos(omega * (t - t0)) if on else np.zeros(3), x_ref.shape)
        np.testing.assert_allclose(mesh.vertices[ball], x_ref, rtol=0, atol=1e-15)
        np.testing.assert_allclose(mesh.vertex_velocity[ball], v_ref, rtol=0, atol=1e-15)
        assert np.array_equal(mesh.vertices[tank], x0[tank]) and not mesh.vertex_velocity[tank].any()
        np.testing.assert_allclose(mesh.cell_normal, normals0, atol=1e-12)   # refreshed, a rigid shift
        seen.append(on)
    assert not seen[0] and seen[-1]


@pytest.mark.parametrize("profile", ["sine", "pulse"])
def test_squeeze_velocity_is_the_derivative_and_volume_is_kept(tmp_path, profile):
    sim = _motion_sim(tmp_path, _SQUEEZE.format(profile=profile))
    eff = next(e for e in sim.step.effects if e.name == "wall_motion")
    entry, idx, x0 = eff.moves[0]
    mesh = sim.state.walls
    ball = mesh.region_cells("ball")

    def ball_volume(x):
        a, b, c = (x[mesh.cells[ball, k]] - [0.5, 0.5, 0.5] for k in range(3))
        return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum()) / 6.0   # outward normals here

    v_ref = ball_volume(mesh.vertices)
    for t in (0.11, 0.3, 0.52):
        x, v = eff.positions(mesh, t)
        dt = 1e-6
        fd = (eff.positions(mesh, t + dt)[0] - eff.positions(mesh, t - dt)[0]) / (2 * dt)
        np.testing.assert_allclose(v[idx], fd[idx], rtol=0, atol=1e-8 * np.abs(v[idx]).max())
        phi, _ = motion.profile(entry, t)
        s = 1.0 + 0.3 * phi
        np.testing.assert_allclose(x[idx] - 0.5, (x0 - 0.5) * [s, s, s ** -2], atol=1e-15)
        assert abs(ball_volume(x) / v_ref - 1.0) < 1e-12
    # a step moves the mesh through WallMesh.move_to: its derived geometry is that of the new vertices
    from particle_code.walls.mesh import WallMesh

    sim.advance(0.2)
    mesh = sim.state.walls
    x, v = eff.positions(mesh, 0.2)
    np.testing.assert_array_equal(mesh.vertices, x)
    np.testing.assert_array_equal(mesh.vertex_velocity, v)
    fresh = WallMesh(x, mesh.cells, v, mesh.cell_region, mesh.region_names)
    for name in ("cell_normal", "vertex_normal", "vertex_curvature", "corner_curvature"):
        np.testing.assert_allclose(getattr(mesh, name), getattr(fresh, name), rtol=0, atol=1e-12)


@pytest.mark.parametrize("entry, key, text", [
    ('wall = "lid"\nmotion = "translate"\namplitude = [0.0, 0.0, 0.01]\nfrequency = 1.0',
     "effects.wall_motion.walls[0].wall", "unknown wall"),
    (_SQUEEZE.format(profile="sine").replace("0.3", "1.0"), "effects.wall_motion.walls[0].amplitude", "degenerate"),
    (_SQUEEZE.format(profile="pulse").replace("0.3", "-1.2"), "effects.wall_motion.walls[0].amplitude",
     "degenerate"),
    ('wall = "ball"\nmotion = "translate"\namplitude = [0.0, 0.01]\nfrequency = 1.0',
     "effects.wall_motion.walls[0].amplitude", "dimension"),
    ('wall = "ball"\nmotion = "spin"\nfrequency = 1.0', "effects.wall_motion.walls[0].motion", "expected one of"),
    ('wall = "ball"\nmotion = "translate"\namplitude = [0.0, 0.0, 0.01]\nfrequency = 0.0',
     "effects.wall_motion.walls[0].frequency", "> 0"),
])
def test_bad_motion_parameters_name_the_key(tmp_path, entry, key, text):
    with pytest.raises(CaseError) as err:
        _motion_sim(tmp_path, entry)
    assert err.value.key == key and text in err.value.message, err.value
