"""Meyer et al. 2003 mean curvature on generated meshes, and its interpolation on cells."""
import numpy as np
import pytest

from particle_code.walls import shapes
from particle_code.walls.curvature import curvature_at, mean_curvature_normal
from particle_code.walls.query import build_wall_bins, nearest_wall


# measured max errors 1.6e-4, 5.6e-5, 7.1e-6 (vertices lie on the sphere); the bounds leave room
@pytest.mark.parametrize("spacing,tol", [(0.2, 1e-3), (0.1, 3e-4), (0.05, 5e-5)])
def test_sphere_mean_curvature_is_one_over_r(spacing, tol):
    R = 0.5
    m = shapes.sphere([0.0, 0.0, 0.0], R, spacing)
    err = np.abs(m.vertex_curvature * R - 1.0)
    assert err.max() < tol, f"max relative error {err.max():.2e}"
    assert not m.crease.any()
    # obstacle: the fluid outside sees the opposite sign
    out = shapes.sphere([0.0, 0.0, 0.0], R, spacing, inward=False)
    assert np.allclose(out.vertex_curvature, -m.vertex_curvature)


def test_sphere_with_jittered_vertices_still_close():
    rng = np.random.default_rng(8)
    R = 0.5
    m = shapes.sphere([0.0, 0.0, 0.0], R, 0.05)
    v = m.vertices + rng.normal(scale=0.05 * 0.05, size=m.vertices.shape)   # 5 % of the spacing
    v *= R / np.linalg.norm(v, axis=1, keepdims=True)                          # back onto the sphere
    m.move_to(v)
    H = m.vertex_curvature * R
    assert abs(H.mean() - 1.0) < 0.02 and np.percentile(np.abs(H - 1), 95) < 0.1


def test_cylinder_mean_curvature_is_one_over_2r():
    R = 0.4
    m = shapes.cylinder(R, 0.6, 0.04, base=True, roof=True)
    z = m.vertices[:, 2]
    side = (z > 1e-9) & (z < 0.6 - 1e-9)
    err = np.abs(m.vertex_curvature[side & ~m.crease] * 2 * R - 1.0)
    assert err.max() < 1e-3, f"max relative error {err.max():.2e}"      # measured 2.2e-4
    flat = ~side & ~m.crease
    assert np.abs(m.vertex_curvature[flat]).max() < 1e-9       # base and roof are flat
    assert m.crease[~side].sum() == 2 * np.sum(np.isclose(z, 0.0) & (np.hypot(*m.vertices[:, :2].T) > R - 1e-9))


def test_curvature_at_on_cells_near_rims_and_creases():
    R = 0.4
    m = shapes.cylinder(R, 0.6, 0.04, base=True, roof=False)
    bins = build_wall_bins(m, 0.05)
    # points just inside the side wall, at all heights including next to the base rim and the open top
    z = np.linspace(0.001, 0.599, 60)
    p = np.stack([np.full_like(z, R - 0.01), np.zeros_like(z), z], 1)
    hits = nearest_wall(p, m, bins)
    side = np.abs(hits.normal[:, 2]) < 0.5
    H = curvature_at(m, hits.cell, hits.wall_point)
    assert np.allclose(H[side] * 2 * R, 1.0, atol=0.02)
    # a box has no curvature anywhere, creases included
    b = shapes.box([0, 0, 0], [1, 1, 1], 0.1)
    assert np.abs(b.vertex_curvature[~b.crease]).max() < 1e-9 and np.all(b.corner_curvature == 0)
    assert np.all(curvature_at(b, np.array([-1]), np.zeros((1, 3))) == 0.0)


def test_circle_and_rectangle_2d():
    for R, sp in ((0.5, 0.05), (1.0, 0.02)):
        c = shapes.circle([0.3, -0.2], R, sp)
        assert np.allclose(c.vertex_curvature * R, 1.0, atol=0.01)
        o = shapes.circle([0.3, -0.2], R, sp, inward=False)
        assert np.allclose(o.vertex_curvature * R, -1.0, atol=0.01)
        hits = nearest_wall(np.array([[0.3, -0.2 + R - 0.01]]), c, build_wall_bins(c, 0.05))
        assert np.isclose(curvature_at(c, hits.cell, hits.wall_point)[0] * R, 1.0, atol=0.01)
    r = shapes.rectangle([0, 0], [1, 1], 0.1)
    assert r.crease.sum() == 4 and np.all(r.corner_curvature == 0)


def test_meyer_formula_on_a_single_umbrella():
    # a regular hexagonal umbrella lifted at the centre: K is along the axis, area = Voronoi
    ang = np.arange(6) * np.pi / 3
    v = np.concatenate([[[0, 0, 0.1]], np.stack([np.cos(ang), np.sin(ang), np.zeros(6)], 1)])
    cells = np.array([[0, 1 + k, 1 + (k + 1) % 6] for k in range(6)])
    K, A = mean_curvature_normal(v, cells)
    assert np.allclose(K[0, :2], 0, atol=1e-12) and K[0, 2] > 0
    # check against the textbook sum with cot = adjacent / opposite of each base angle
    e = np.linalg.norm(v[1] - v[0])
    side = 1.0
    cos_b = (side / 2) / e                                   # base angle of the isoceles triangles
    cot_b = cos_b / np.sqrt(1 - cos_b ** 2)
    expected = 6 * 2 * cot_b * 0.1 / (2 * A[0])              # z-component of sum (cot + cot)(x_0 - x_j)
    assert np.isclose(K[0, 2], expected)
