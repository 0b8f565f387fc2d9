"""nearest_wall: signed distance by pseudonormals, against brute force and winding numbers."""
import numpy as np
import pytest

from tests.walls.conftest import brute_closest_triangles, closest_on_segments, winding_number
from particle_code.walls import shapes
from particle_code.walls.query import build_wall_bins, nearest_wall, refresh_wall_bins


def _near_features(m, rng, scale):
    """Points just off every vertex and edge midpoint, plus random ones in the bounding box."""
    mids = 0.5 * (m.vertices[m.edges[:, 0]] + m.vertices[m.edges[:, 1]])
    base = np.concatenate([m.vertices, mids])
    pts = [base + rng.normal(scale=s, size=base.shape) for s in (1e-3 * scale, 0.3 * scale)]
    lo, hi = m.vertices.min(0), m.vertices.max(0)
    pts.append(rng.uniform(lo - 2 * scale, hi + 2 * scale, size=(2000, 3)))
    return np.concatenate(pts)


@pytest.mark.parametrize("make", [
    lambda: shapes.box([0, 0, 0], [1.0, 0.6, 0.4], 0.1),
    lambda: shapes.box([0.3, 0.2, 0.0], [0.6, 0.4, 0.3], 0.1, inward=False),
    lambda: shapes.cylinder(0.5, 0.6, 0.1, base=True, roof=True),
    lambda: shapes.sphere([0, 0, 0], 0.5, 0.1),
])
def test_sign_inside_outside_closed_meshes(make):
    m = make()
    rng = np.random.default_rng(4)
    p = _near_features(m, rng, 0.1)
    cutoff = 0.25
    hits = nearest_wall(p, m, build_wall_bins(m, cutoff))
    near = hits.cell >= 0
    wind = winding_number(p[near], m.vertices, m.cells)
    # inward normals make the winding number -1 inside; with outward normals (an obstacle)
    # the domain is where it is 0
    inward = wind.min() < -0.5
    in_domain = (wind < -0.5) if inward else (np.abs(wind) < 0.5)
    assert near.sum() > 1000
    d = hits.distance[near]
    assert np.all((d > 0) == in_domain), f"{np.sum((d > 0) != in_domain)} signs wrong"
    # the normal points from the wall point to the particle on the domain side
    back = hits.wall_point[near] + d[:, None] * hits.normal[near]
    assert np.allclose(back, p[near], atol=1e-12)


def test_nearest_wall_equals_brute_force():
    rng = np.random.default_rng(5)
    m = shapes.sphere([0.1, 0, 0], 0.4, 0.08)
    m = shapes.merge([m, shapes.box([-0.6, -0.6, -0.6], [0.6, 0.6, 0.6], 0.2)])
    p = rng.uniform(-0.7, 0.7, size=(600, 3))
    cutoff = 0.15
    hits = nearest_wall(p, m, build_wall_bins(m, cutoff))
    dist, q = brute_closest_triangles(p, m.vertices, m.cells)
    within = dist <= cutoff
    assert np.array_equal(hits.cell >= 0, within)
    assert np.allclose(np.abs(hits.distance[within]), dist[within], atol=1e-12)
    assert np.allclose(hits.wall_point[within], q[within], atol=1e-9)
    assert np.all(hits.distance[~within] == cutoff) and np.all(hits.feature[~within] == -1)


def test_bins_with_other_bin_sizes_give_the_same_answer():
    rng = np.random.default_rng(6)
    m = shapes.cylinder(0.3, 0.5, 0.05)
    p = rng.uniform(-0.4, 0.6, size=(3000, 3))
    a = nearest_wall(p, m, build_wall_bins(m, 0.08))
    b = nearest_wall(p, m, build_wall_bins(m, 0.08, bin_size=0.31), cutoff=0.08)
    assert np.array_equal(a.cell >= 0, b.cell >= 0)
    assert np.allclose(a.distance, b.distance, atol=1e-14)


def test_pseudonormal_sign_at_concave_and_convex_edges():
    # An L-shaped step: floor z = 0 for x < 0, a riser at x = 0, upper floor z = 0.2 for x > 0.
    # Its top edge is convex and its foot edge concave, as seen from the fluid above.
    pts = [[-1, 0.0], [0, 0.0], [0, 0.2], [1, 0.2]]
    wall2d = shapes.polyline(pts, 0.05)        # walking left to right: the left normals face the fluid
    assert np.allclose(wall2d.cell_normal[0], [0, 1])
    cut = 0.3
    bins = build_wall_bins(wall2d, cut)
    tests = {  # point: expected sign
        (0.02, 0.21): 1, (-0.01, 0.21): 1,                       # above the convex corner
        (0.01, 0.19): -1, (0.05, 0.15): -1,                      # inside the step, near the convex corner
        (-0.01, 0.01): 1, (-0.05, 0.02): 1,                      # fluid in the concave corner
        (0.01, -0.01): -1, (-0.01, -0.005): -1,                  # below the concave corner
    }
    hits = nearest_wall(np.array(list(tests)), wall2d, bins)
    assert np.array_equal(np.sign(hits.distance), list(tests.values()))
    # 3D: the same step extruded, triangulated; probes near the two edges
    floor = shapes.plane_patch([-1, -0.5, 0], [1, 0, 0], [0, 1, 0], 0.1)
    riser = shapes.plane_patch([0, -0.5, 0], [0, 0, 0.2], [0, 1, 0], 0.1)   # normal z x y = -x
    top = shapes.plane_patch([0, -0.5, 0.2], [1, 0, 0], [0, 1, 0], 0.1)
    from particle_code.walls.mesh import WallMesh
    from particle_code.walls.shapes import weld
    v, c = weld(np.concatenate([floor.vertices, riser.vertices, top.vertices]),
                np.concatenate([floor.cells, riser.cells + floor.n_vertices,
                                top.cells + floor.n_vertices + riser.n_vertices]))
    step = WallMesh(v, c)
    assert len(step.misoriented_edges()) == 0
    p3 = np.array([[x, y, z] for (x, z) in tests for y in (-0.3, 0.0, 0.2)])
    hits = nearest_wall(p3, step, build_wall_bins(step, cut))
    assert np.array_equal(np.sign(hits.distance), np.repeat(list(tests.values()), 3))


def test_2d_nearest_wall_equals_brute_force_and_signs():
    rng = np.random.default_rng(7)
    m = shapes.merge([shapes.rectangle([0, 0], [2, 1], 0.05), shapes.circle([1.0, 0.5], 0.2, 0.03, inward=False)])
    p = rng.uniform(-0.2, 2.2, size=(5000, 2)) * [1, 0.6]
    hits = nearest_wall(p, m, build_wall_bins(m, 0.1))
    a, b = m.vertices[m.cells[:, 0]], m.vertices[m.cells[:, 1]]
    q = closest_on_segments(p, a, b)
    dist = np.linalg.norm(q - p[:, None], axis=-1).min(1)
    within = dist <= 0.1
    assert np.array_equal(hits.cell >= 0, within)
    assert np.allclose(np.abs(hits.distance[within]), dist[within], atol=1e-12)
    inside_box = (p[:, 0] > 0) & (p[:, 0] < 2) & (p[:, 1] > 0) & (p[:, 1] < 1)
    in_disc = np.linalg.norm(p - [1.0, 0.5], axis=1) < 0.2
    # polygon vs circle differ by the chord sagitta; skip points in that sliver
    n_circle = int(np.ceil(2 * np.pi * 0.2 / 0.03))
    clear = np.abs(np.linalg.norm(p - [1.0, 0.5], axis=1) - 0.2) > 0.2 * (1 - np.cos(np.pi / n_circle)) + 1e-9
    domain = inside_box & ~in_disc
    ok = within & clear
    assert np.all((hits.distance[ok] > 0) == domain[ok])


def test_wall_velocity_is_interpolated_and_bins_refresh():
    m = shapes.plane_patch([0, 0, 0], [1, 0, 0], [0, 1, 0], 0.25)
    bins = build_wall_bins(m, 0.2, skin=0.05)
    vel = np.zeros_like(m.vertices)
    vel[:, 2] = m.vertices[:, 0]            # v_z = x: linear, so barycentric interpolation is exact
    m.move_to(m.vertices + [0, 0, 0.01], vel)
    assert refresh_wall_bins(bins, m) is bins   # moved less than the skin
    p = np.array([[0.37, 0.61, 0.1], [0.9, 0.1, 0.05]])
    hits = nearest_wall(p, m, bins)
    assert np.allclose(hits.wall_velocity[:, 2], p[:, 0]) and np.allclose(hits.distance, p[:, 2] - 0.01)
    m.move_to(m.vertices + [0, 0, 0.1])
    with pytest.raises(ValueError, match="refresh_wall_bins"):
        nearest_wall(p, m, bins)
    bins2 = refresh_wall_bins(bins, m)
    assert bins2 is not bins
    assert np.allclose(nearest_wall(p, m, bins2).distance, p[:, 2] - 0.11, atol=1e-12)
    with pytest.raises(ValueError, match="exceeds the bins' cutoff"):
        nearest_wall(p, m, bins2, cutoff=1.0)
