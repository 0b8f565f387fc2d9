"""Generators, files and merging: closed, consistently oriented, normals into the domain."""
import numpy as np
import pytest

from particle_code.walls import shapes
from particle_code.walls.mesh import WallMesh


def _closed_and_oriented(m):
    assert np.all(m.edge_cell_count == 2), "every edge shared by exactly two triangles"
    assert len(m.misoriented_edges()) == 0
    assert m.n_vertices - m.n_edges + m.n_cells == 2          # Euler characteristic of a sphere


def test_box_normals_point_inward_and_mesh_is_closed():
    lo, hi = np.array([0.0, -0.2, 0.1]), np.array([1.0, 0.3, 0.5])
    m = shapes.box(lo, hi, 0.1)
    _closed_and_oriented(m)
    cen = m.vertices[m.cells].mean(axis=1)
    assert np.all(np.einsum("ij,ij->i", m.cell_normal, 0.5 * (lo + hi) - cen) > 0)
    assert np.isclose(m.cell_area.sum(), 2 * (0.5 * 0.4 + 1.0 * 0.4 + 1.0 * 0.5))
    e = np.linalg.norm(m.vertices[m.edges[:, 0]] - m.vertices[m.edges[:, 1]], axis=1)
    assert e.max() <= 0.1 * np.sqrt(2) + 1e-12                 # spacing respected (diagonals)
    out = shapes.box(lo, hi, 0.1, inward=False)
    assert np.allclose(out.cell_normal.sum(0), 0) and np.all(
        np.einsum("ij,ij->i", out.cell_normal, out.vertices[out.cells].mean(1) - 0.5 * (lo + hi)) > 0)


def test_open_box_has_no_top_and_a_boundary_rim():
    m = shapes.box([0, 0, 0], [1, 1, 1], 0.25, open_top=True)
    assert not np.any(np.all(np.isclose(m.vertices[m.cells][:, :, 2], 1.0), axis=1))
    assert np.sum(m.edge_cell_count == 1) == 16                # 4 rim sides x 4 segments


def test_cylinder_and_sphere_closed_inward():
    c = shapes.cylinder(0.5, 0.8, 0.05, base=True, roof=True, center=(1.0, 2.0), z0=0.1)
    _closed_and_oriented(c)
    cen = c.vertices[c.cells].mean(1)
    assert np.all(np.einsum("ij,ij->i", c.cell_normal, np.array([1.0, 2.0, 0.5]) - cen) > 0)
    assert np.isclose(c.vertices[:, 2].min(), 0.1) and np.isclose(c.vertices[:, 2].max(), 0.9)
    s = shapes.sphere([0.1, 0.2, 0.3], 0.7, 0.07)
    _closed_and_oriented(s)
    assert np.allclose(np.linalg.norm(s.vertices - [0.1, 0.2, 0.3], axis=1), 0.7)
    assert np.all(np.einsum("ij,ij->i", s.cell_normal, s.vertices[s.cells].mean(1) - [0.1, 0.2, 0.3]) < 0)
    e = np.linalg.norm(s.vertices[s.edges[:, 0]] - s.vertices[s.edges[:, 1]], axis=1)
    assert e.max() <= 0.07 * 1.2


def test_open_cylinder_without_base():
    c = shapes.cylinder(0.3, 0.3, 0.05, base=False)
    assert np.sum(c.edge_cell_count == 1) == 2 * 38            # two open rims of ceil(2 pi 0.3 / 0.05)
    assert len(c.misoriented_edges()) == 0


def test_2d_shapes_left_normals_inward():
    r = shapes.rectangle([0, 0], [2, 1], 0.1)
    assert r.dim == 2 and r.edges.shape == (0, 2) and r.cell_edges.shape == (r.n_cells, 0)
    mid = r.vertices[r.cells].mean(1)
    assert np.all(np.einsum("ij,ij->i", r.cell_normal, np.array([1.0, 0.5]) - mid) > 0)
    assert np.isclose(r.cell_area.sum(), 6.0)
    o = shapes.rectangle([0, 0], [2, 1], 0.1, open_top=True)
    assert np.isclose(o.cell_area.sum(), 4.0) and o.n_vertices == o.n_cells + 1
    c = shapes.circle([1, 1], 0.5, 0.05)
    assert np.all(np.einsum("ij,ij->i", c.cell_normal, np.array([1.0, 1.0]) - c.vertices[c.cells].mean(1)) > 0)
    p = shapes.polyline([[0, 0], [1, 0]], 0.25)
    assert p.n_cells == 4 and np.allclose(p.cell_normal, [0, 1])


def test_plane_patch_normal_is_u_cross_v():
    m = shapes.plane_patch([0, 0, 0], [1, 0, 0], [0, 2, 0], 0.5)
    assert np.allclose(m.cell_normal, [0, 0, 1]) and np.isclose(m.cell_area.sum(), 2.0)


def test_from_file_round_trips_meshio_stl(tmp_path):
    import meshio
    box = shapes.box([0, 0, 0], [1, 0.5, 0.25], 0.125)
    path = tmp_path / "box.stl"
    meshio.write(path, meshio.Mesh(box.vertices, [("triangle", box.cells)]), binary=True)
    back = shapes.from_file(path, region="obstacle")
    assert back.n_cells == box.n_cells and back.n_vertices == box.n_vertices
    _closed_and_oriented(back)
    assert np.allclose(np.sort(back.cell_area), np.sort(box.cell_area), atol=1e-6)
    # normals kept (inward) and flipped on request
    cen = back.vertices[back.cells].mean(1)
    assert np.all(np.einsum("ij,ij->i", back.cell_normal, np.array([0.5, 0.25, 0.125]) - cen) > 0)
    flipped = shapes.from_file(path, flip_normals=True)
    assert np.all(np.einsum("ij,ij->i", flipped.cell_normal, np.array([0.5, 0.25, 0.125]) - cen) < 0)
    assert back.region_names == ["obstacle"]


def test_from_file_refuses_quads_and_bad_orientation(tmp_path):
    import meshio
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
    path = tmp_path / "quad.vtu"
    meshio.write(path, meshio.Mesh(pts, [("quad", np.array([[0, 1, 2, 3]]))]))
    with pytest.raises(ValueError, match="only triangle cells.*1 quad"):
        shapes.from_file(path)
    bad = tmp_path / "bad.vtu"
    meshio.write(bad, meshio.Mesh(pts, [("triangle", np.array([[0, 1, 2], [0, 2, 3][::-1]]))]))
    with pytest.raises(ValueError, match="not consistently oriented"):
        shapes.from_file(bad)
    with pytest.raises(ValueError, match="cannot read"):
        (tmp_path / "junk.stl").write_text("not a mesh")
        shapes.from_file(tmp_path / "junk.stl")


def test_merge_keeps_regions_and_does_not_weld():
    a = shapes.box([0, 0, 0], [1, 1, 1], 0.5, region="tank")
    b = shapes.box([0.25, 0.25, 0], [0.5, 0.5, 0.25], 0.25, inward=False, region="block")
    m = shapes.merge([a, b])
    assert m.region_names == ["tank", "block"]
    assert m.n_vertices == a.n_vertices + b.n_vertices
    assert np.array_equal(m.region_cells("block"), np.arange(a.n_cells, a.n_cells + b.n_cells))
    m2 = shapes.merge([a, b], names=["x", "x"])
    assert m2.region_names == ["x"] and np.all(m2.cell_region == 0)


def test_wallmesh_input_errors():
    with pytest.raises(ValueError, match="cells must be triangles"):
        WallMesh(np.zeros((4, 3)), np.array([[0, 1]]))
    with pytest.raises(ValueError, match="out of range"):
        WallMesh(np.zeros((3, 3)), np.array([[0, 1, 3]]))
    m = shapes.box([0, 0, 0], [1, 1, 1], 1.0)
    with pytest.raises(ValueError, match="keep shape"):
        m.move_to(np.zeros((2, 3)))
    with pytest.raises(KeyError, match="no wall region 'roof'"):
        m.region_cells("roof")


def test_corner_normals_follow_the_smoothing_group_at_a_crease():
    # Along a tank's floor edge the side wall's corners take the radial normal (its
    # own smooth side), not the facet normal, and the floor's corners the floor normal.
    from particle_code.walls.geometry import smoothing_group_normals

    R = 0.1
    m = shapes.cylinder(R, 0.15, 0.01, base=True)
    cn = smoothing_group_normals(m.vertices, m.cells, m.cell_normal, m.crease_angle)
    at_edge = np.abs(m.vertices[m.cells][:, :, 2]) < 1e-12
    at_edge &= np.hypot(m.vertices[m.cells][:, :, 0], m.vertices[m.cells][:, :, 1]) > R * (1 - 1e-9)
    side = np.abs(m.cell_normal[:, 2]) < 0.5
    v = m.vertices[m.cells][:, :, :2]
    radial = -v / np.maximum(np.linalg.norm(v, axis=2, keepdims=True), 1e-300)
    s = at_edge & side[:, None]
    f = at_edge & ~side[:, None]
    assert s.sum() > 100 and f.sum() > 50
    # horizontally radial; the staggered rows' triangles lean by about sagitta / row height,
    # so the group normal keeps a vertical part of that order (0.0047 here)
    horizontal = cn[s][:, :2] / np.linalg.norm(cn[s][:, :2], axis=1, keepdims=True)
    np.testing.assert_allclose(horizontal, radial[s], atol=1e-4)
    assert np.abs(cn[s][:, 2]).max() < 0.01
    np.testing.assert_allclose(cn[f], np.tile([0.0, 0.0, 1.0], (f.sum(), 1)), atol=1e-12)
    # a facet normal there differs from the radial one by up to half the facet angle
    assert np.abs(m.cell_normal[np.nonzero(s)[0], :2] - radial[s]).max() > 0.02


@pytest.mark.parametrize("make, groups", [
    (lambda: shapes.cylinder(0.25, 0.35, 0.05), 2),                       # side wall, base
    (lambda: shapes.box([0, 0, 0], [1, 1, 1], 0.25, open_top=True), 5),   # floor, four walls
    (lambda: shapes.sphere([0, 0, 0], 0.2, 0.05), 1),
    (lambda: shapes.circle([0, 0], 0.25, 0.05), 1),                       # 32 segments, 11 deg apart
    (lambda: shapes.rectangle([0, 0], [1, 1], 0.1, open_top=True), 3),
], ids=["cylinder", "open-box", "sphere", "circle", "open-rectangle"])
def test_face_groups_are_the_smooth_stretches_of_wall(make, groups):
    """A faceted curved wall is one group however far it turns; creases separate groups."""
    from particle_code.walls.geometry import face_groups

    m = make()
    label = face_groups(m.cell_edges if m.dim == 3 else m.cells, m.cell_normal, np.radians(45.0))
    assert len(np.unique(label)) == groups
    if m.dim == 3 and groups == 2:   # the cylinder: the base's cells are those facing up
        up = m.cell_normal[:, 2] > 0.99
        assert len(np.unique(label[up])) == 1 and len(np.unique(label[~up])) == 1


def test_face_groups_follow_the_crease_angle():
    """A hexagon bends 60 deg at each corner: six groups below that crease angle, one above."""
    from particle_code.walls.geometry import face_groups

    m = shapes.polyline([[np.cos(a), np.sin(a)] for a in np.linspace(0, 2 * np.pi, 7)[:-1]], closed=True)
    assert m.n_cells == 6
    assert len(np.unique(face_groups(m.cells, m.cell_normal, np.radians(45.0)))) == 6
    assert len(np.unique(face_groups(m.cells, m.cell_normal, np.radians(75.0)))) == 1
