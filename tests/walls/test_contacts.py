"""sphere_contacts: one contact per touched feature, no shadow contacts on fine floors."""
import numpy as np
import pytest

from particle_code.walls import shapes
from particle_code.walls.mesh import WallMesh
from particle_code.walls.query import build_wall_bins, sphere_contacts

R = 0.05


def _floor(spacing):
    return shapes.plane_patch([-0.5, -0.5, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], spacing)


def _big_triangle():
    return WallMesh(np.array([[-5.0, -5.0, 0.0], [5.0, -5.0, 0.0], [0.0, 5.0, 0.0]]),
                    np.array([[0, 1, 2]]))


def _contacts(mesh, centers, radius=R):
    centers = np.atleast_2d(np.asarray(centers, dtype=float))
    return sphere_contacts(centers, np.full(len(centers), radius), mesh, build_wall_bins(mesh, 2 * radius))


def test_one_contact_on_shared_edge_and_shared_vertex_of_fine_floor():
    fine = _floor(0.01)                    # triangles much smaller than the sphere
    big = _big_triangle()
    h = R - 1e-3                           # overlap 1 mm
    v = fine.vertices[np.argmin(np.linalg.norm(fine.vertices[:, :2], axis=1))]  # a vertex shared by 6-8 cells
    e = fine.edges[np.argmin(np.linalg.norm(fine.vertices[fine.edges].mean(1)[:, :2], axis=1))]
    edge_mid = fine.vertices[e].mean(0)
    for where, kind in ((v, 2), (edge_mid, 1), (v + [0.0023, 0.0011, 0.0], None)):
        center = where + [0.0, 0.0, h]
        c = _contacts(fine, center)
        ref = _contacts(big, center)
        assert len(c.sphere) == 1, f"{len(c.sphere)} contacts at {where}"
        if kind is not None:
            assert c.kind[0] == kind
        assert np.allclose(c.normal[0], ref.normal[0]) and np.allclose(c.normal[0], [0, 0, 1])
        assert np.isclose(c.overlap[0], ref.overlap[0]) and np.isclose(c.overlap[0], 1e-3)
        assert np.allclose(c.point[0], [where[0], where[1], 0.0])


def test_rolling_across_a_fine_floor_feels_one_smooth_contact():
    fine, big = _floor(0.013), _big_triangle()
    t = np.linspace(-0.2, 0.2, 1201)
    centers = np.stack([t, 0.37 * t + 0.003, np.full_like(t, R - 2e-4)], axis=1)
    c = _contacts(fine, centers)
    ref = _contacts(big, centers)
    assert np.array_equal(np.bincount(c.sphere, minlength=len(t)), np.ones(len(t), dtype=int))
    force = c.overlap[:, None] * c.normal          # linear spring: force ~ overlap x normal
    assert np.allclose(force, ref.overlap[:, None] * ref.normal, rtol=0, atol=1e-15)
    assert set(np.unique(c.kind)) <= {0, 1, 2} and (c.kind == 0).sum() > 0.5 * len(t)


def test_feature_ids_are_global_and_decodable():
    fine = _floor(0.02)
    v = fine.vertices[np.argmin(np.linalg.norm(fine.vertices[:, :2] - 0.1, axis=1))]
    c = _contacts(fine, v + [0, 0, R - 1e-3])
    kind, index = fine.decode_feature(c.feature)
    assert kind[0] == 2 and np.allclose(fine.vertices[index[0]], v)
    assert np.any(fine.cells[c.cell[0]] == index[0])


def test_convex_edge_and_corner_of_a_block():
    block = shapes.box([0, 0, 0], [0.2, 0.2, 0.2], 0.02, inward=False)
    # on the top face near the edge x = 0.2: one face contact, the edge is in its plane
    c = _contacts(block, [0.195, 0.107, 0.2 + R - 1e-3])
    assert len(c.sphere) == 1 and c.kind[0] == 0 and np.allclose(c.normal[0], [0, 0, 1])
    # beyond the edge, diagonally: one edge contact with the normal from the edge to the centre
    d = (R - 1e-3) / np.sqrt(2)
    c = _contacts(block, [0.2 + d, 0.107, 0.2 + d])
    assert len(c.sphere) == 1 and c.kind[0] == 1
    assert np.allclose(c.normal[0], [1 / np.sqrt(2), 0, 1 / np.sqrt(2)]) and np.isclose(c.overlap[0], 1e-3)
    # beyond the corner: one vertex contact
    d = (R - 1e-3) / np.sqrt(3)
    c = _contacts(block, [0.2 + d, 0.2 + d, 0.2 + d])
    assert len(c.sphere) == 1 and c.kind[0] == 2 and np.isclose(c.overlap[0], 1e-3)


def test_concave_corner_gives_one_contact_per_wall():
    tank = shapes.box([0, 0, 0], [0.3, 0.3, 0.3], 0.02)
    h = R - 1e-3
    c = _contacts(tank, [[h, 0.157, h], [h, h, h], [0.157, 0.143, h]])
    assert np.array_equal(np.bincount(c.sphere), [2, 3, 1])
    # (feet on diagonals of the checkerboard are edge contacts, with the same normal and overlap)
    assert np.allclose(c.overlap, 1e-3) and np.allclose(np.sort(np.abs(c.normal), 1), [0, 0, 1])
    # a sphere pushed past the floor plane still gets pushed back along the normal
    c = _contacts(tank, [0.15, 0.15, -0.01])
    assert len(c.sphere) == 1 and np.allclose(c.normal[0], [0, 0, 1]) and np.isclose(c.overlap[0], R + 0.01)


def test_step_edge_is_a_genuine_second_contact():
    # sphere on the lower floor touching the convex top edge of a step: two contacts
    floor = shapes.plane_patch([-0.5, -0.5, 0], [0.5, 0, 0], [0, 1, 0], 0.02)
    riser = shapes.plane_patch([0, -0.5, 0], [0, 0, 0.02], [0, 1, 0], 0.02)    # normal -x
    center = np.array([-0.03, 0.0071, R - 1e-3])
    c = _contacts(shapes.merge([floor, riser]), center)
    assert len(c.sphere) == 2 and c.kind[1] == 1
    assert np.allclose(c.normal[0], [0, 0, 1]) and np.isclose(c.overlap[0], 1e-3)
    edge_point = np.array([0.0, 0.0071, 0.02])
    assert np.allclose(c.point[1], edge_point)
    assert np.isclose(c.overlap[1], R - np.linalg.norm(center - edge_point))


def test_moving_wall_velocity_and_bins_reach():
    m = _floor(0.05)
    m.move_to(m.vertices, np.tile([0.5, 0.0, -1.0], (m.n_vertices, 1)))
    c = _contacts(m, [0.01, 0.02, R - 1e-3])
    assert np.allclose(c.wall_velocity, [[0.5, 0.0, -1.0]])
    with pytest.raises(ValueError, match="exceeds the bins' cutoff"):
        sphere_contacts(np.zeros((1, 3)), np.array([1.0]), m, build_wall_bins(m, 0.1))


def test_2d_disc_on_a_polyline_floor():
    floor = shapes.polyline([[-1, 0], [1, 0]], 0.01)
    x = np.linspace(-0.1, 0.1, 501)
    centers = np.stack([x, np.full_like(x, R - 1e-4)], 1)
    c = sphere_contacts(centers, np.full(len(x), R), floor, build_wall_bins(floor, R))
    assert np.array_equal(np.bincount(c.sphere, minlength=len(x)), np.ones(len(x), dtype=int))
    assert np.allclose(c.normal, [0, 1]) and np.allclose(c.overlap, 1e-4)
