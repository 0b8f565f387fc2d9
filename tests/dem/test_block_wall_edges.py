"""Polyhedral blocks against convex wall edges and corners (``particle_code.dem.block_wall_edges``).

- which wall edges count: the 12 edges of a box obstacle (not its face diagonals), only the rims
  of a flat patch and of a room (concave edges are left to the block's corners);
- geometry, exact: a 40 x 30 x 20 mm block lying delta = 0.1 mm deep on a ridge is held by two
  point contacts where the ridge leaves its bottom face (y = +-15 mm), each delta deep, normal +z;
  a pyramid's apex delta inside the bottom face is one contact (its four edges share it);
- statics (rigid-body equilibrium, independent of the springs): the block resting on the top of a
  box pedestal with its centre of mass e = 5 mm inside the top edge is carried by the edge
  (M g a_c / (a_c + e)) and its two corners over the top face (M g e / (a_c + e)), a_c = 19.6 mm
  the lever of the corners' support (half the length 20 mm less the corner radius 0.4 mm: the
  corner spheres touch the face below their centres); within 0.1 % once the contact oscillations
  have died out (measured: 0.46897 and 0.11963 N, both to 1e-5), the pedestal's reactions summing
  to the weight.  Without the edge contacts the block tips over the edge (it did: the hard case
  ``tests/hard_cases/test_dem_impacts.py::test_block_dropped_on_wall``).
"""
import numpy as np

from particle_code.dem.block_wall_edges import block_edge_hits, convex_edges
from particle_code.dem.setup import box_mesh
from particle_code.probes import WallForce
from particle_code.walls.mesh import WallMesh
from particle_code.walls.shapes import box, plane_patch
from tests.dem.harness import make_case, material, simulation

SIZE = np.array([0.04, 0.03, 0.02])
G = 9.81


def upward(vertices, cells) -> WallMesh:
    """A mesh of the given triangles, each turned so that its normal points up (the domain above)."""
    v, c = np.asarray(vertices, float), np.asarray(cells, np.int64)
    n = np.cross(v[c[:, 1]] - v[c[:, 0]], v[c[:, 2]] - v[c[:, 0]])
    c[n[:, 2] < 0] = c[n[:, 2] < 0][:, [0, 2, 1]]
    return WallMesh(v, c)


def hits_on(mesh, centre):
    verts, faces = box_mesh(SIZE)
    edges, cells = convex_edges(mesh)
    return block_edge_hits(mesh, edges, cells, WallMesh(verts + centre, faces), np.asarray(centre),
                           float(np.linalg.norm(0.5 * SIZE)))


def test_convex_edges_are_ridges_and_rims():
    obstacle = box([-0.1, -0.1, 0.0], [0.1, 0.1, 0.1], 0.2, inward=False)
    assert len(convex_edges(obstacle)[0]) == 12
    patch = plane_patch([0.0, 0.0, 0.0], [0.2, 0.0, 0.0], [0.0, 0.2, 0.0], 0.05)
    rims = np.flatnonzero(patch.edge_cell_count == 1)
    assert np.array_equal(convex_edges(patch)[0], rims) and len(rims) == 16
    room = box([0.0, 0.0, 0.0], [1.0, 1.0, 1.0], 1.0, open_top=True)
    assert np.array_equal(convex_edges(room)[0], np.flatnonzero(room.edge_cell_count == 1))


def test_ridge_under_a_face_is_held_at_both_ends():
    zr, delta = 0.0, 1e-4
    v = [[0.0, -0.05, zr], [0.0, 0.05, zr], [-0.05, -0.05, zr - 0.02], [-0.05, 0.05, zr - 0.02],
         [0.05, -0.05, zr - 0.02], [0.05, 0.05, zr - 0.02]]
    ridge = upward(v, [[0, 2, 1], [1, 2, 3], [0, 1, 4], [1, 5, 4]])
    hits = hits_on(ridge, [0.002, 0.001, zr + 0.01 - delta])
    assert len(hits.key) == 2
    assert np.allclose(np.sort(hits.point[:, 1]), [-0.015 + 0.001, 0.015 + 0.001], atol=1e-12)
    assert np.allclose(hits.overlap, delta, rtol=1e-9)
    assert np.allclose(hits.normal, [0.0, 0.0, 1.0])
    assert len(hits_on(ridge, [0.002, 0.001, zr + 0.01 + delta]).key) == 0      # just clear: no contact


def test_corner_inside_a_face_is_one_contact():
    zr, delta = 0.0, 1e-4
    apex = [0.005, 0.003, zr]
    base = [[-0.05, -0.05, zr - 0.02], [0.05, -0.05, zr - 0.02], [0.05, 0.05, zr - 0.02], [-0.05, 0.05, zr - 0.02]]
    pyramid = upward([apex] + base, [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]])
    hits = hits_on(pyramid, [0.0, 0.0, zr + 0.01 - delta])
    assert hits.key.tolist() == [0]
    assert np.allclose(hits.point[0], apex) and np.isclose(hits.overlap[0], delta, rtol=1e-9)
    assert np.allclose(hits.normal[0], [0.0, 0.0, 1.0])


def test_block_resting_across_a_pedestal_edge_statics():
    k, e = 1e6, 0.005
    a = 0.5 * SIZE[0] - 0.02 * SIZE.min()        # the corners' lever: the default corner radius inside
    top = 0.1
    g = {"materials": [material(normal_stiffness=k, restitution=0.3, friction=0.5)],
         "blocks": [{"position": [-0.1 + e, 0.0, top + 0.5 * SIZE[2]], "material": "m", "size": SIZE.tolist()}]}
    case = make_case(g, {"linear_spring_dashpot": {}, "grain_neighbours": {}, "sphere_wall_contact": {},
                         "block_contact": {}, "dem_integrator": {}, "gravity": {}}, end=0.1, walls=True)
    pedestal = box([-0.1, -0.1, 0.0], [0.1, 0.1, top], 0.1, inward=False, open_faces=("z0",))
    sim = simulation(case, pedestal)
    sim.run()
    b = sim.state.grains.bodies
    weight = float(b.mass[0]) * G

    def probe(lo, hi):
        spec = {"wall": None, "box_min": lo, "box_max": hi}
        return WallForce(spec, case).sample(sim.state, sim.state.t)

    edge = probe([-0.1001, -1.0, top - 1e-3], [-0.0999, 1.0, top + 1e-3])
    face = probe([-0.0999, -1.0, top - 1e-3], [1.0, 1.0, top + 1e-3])
    total = sim.state.wall_loads.total()
    print(f"M g = {weight:.5f} N; edge {edge[2]:.5f} N (statics {weight * a / (a + e):.5f}), top face "
          f"{face[2]:.5f} N ({weight * e / (a + e):.5f}); reactions {total}; block at {b.position[0]}, "
          f"speed {np.linalg.norm(b.velocity[0]):.2e} m/s")
    assert abs(edge[2] / (weight * a / (a + e)) + 1.0) < 1e-3        # the block pushes the wall down
    assert abs(face[2] / (weight * e / (a + e)) + 1.0) < 1e-3
    assert np.allclose(total, [0.0, 0.0, -weight], atol=0.01 * weight)
    assert abs(b.position[0, 0] - (-0.1 + e)) < 1e-4                   # it has not slid or tipped off
