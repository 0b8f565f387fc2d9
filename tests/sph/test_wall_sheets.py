"""The wall sheets a fluid particle sees on a faceted tank, and how a repeated coupling pass keeps them.

References: the geometry of the faceted cylinder (facet planes, their distances) and the
fresh search of ``wall_sheets.find_sheets`` itself.

- A faceted cylindrical wall is one face group: a particle near its axis sees the nearest
  facet only, never the far side as a second sheet (before: facets three apart on the 24-facet
  tank of the coupled case differ by exactly the 45 deg crease angle, and round-off decided
  whether they were a second sheet); at the floor edge it sees the wall and the floor.
- An implicit coupling step's repeated pass (``pass_record``) takes the first pass's cells and
  computes distances, normals and wall velocities on them from its own positions: the same
  values as the fresh search where that search picks the same cells, to round-off; and the
  first pass's cell where a particle sits at the tie between two facets and the fresh search
  flips to the other (what kept the coupled tank at dp = 0.05 m from converging).
"""
import math

import numpy as np

from particle_code.pass_record import ROWS
from particle_code.sph.wall_sheets import locate_sheets
from particle_code.walls import shapes
from tests.sph.wall_cases import sheet_state

H, DP = 0.075, 0.05                 # the coupled tank at dp = 0.05 m (h = 1.5 dp, Wendland C2)
CUTOFF = 2 * H
CREASE = math.radians(45.0)


def _tank(facets=24, radius=0.25, height=0.35, rows=7):
    """The coupled case's tank as its FEM wet surface meets it: a prism of 24 flat facets around
    (15 deg; vertical edges at (k + 1/2) 15 deg, a facet centred on the x axis), each split into
    triangles, on a fan base; normals into the water."""
    from particle_code.walls.mesh import WallMesh

    a = (np.arange(facets) + 0.5) * 2 * np.pi / facets
    z = np.linspace(0.0, height, rows + 1)
    ring = np.c_[np.tile(radius * np.cos(a), rows + 1), np.tile(radius * np.sin(a), rows + 1), np.repeat(z, facets)]
    v = np.vstack([ring, [0.0, 0.0, 0.0]])
    k, j = np.meshgrid(np.arange(facets), np.arange(rows), indexing="ij")
    p0 = (j * facets + k).ravel()
    p1 = (j * facets + (k + 1) % facets).ravel()
    side = np.vstack([np.c_[p0, p1 + facets, p1], np.c_[p0, p0 + facets, p1 + facets]])
    base = np.c_[np.full(facets, len(v) - 1), (np.arange(facets) + 1) % facets, np.arange(facets)]
    cells = np.vstack([side, base])
    n = np.cross(v[cells[:, 1]] - v[cells[:, 0]], v[cells[:, 2]] - v[cells[:, 0]])
    inward = np.where(np.arange(len(cells)) >= len(side), n[:, 2] > 0,
                      np.einsum("ij,ij->i", n[:, :2], -v[cells[:, 0], :2]) > 0)
    cells[~inward] = cells[~inward][:, ::-1]
    return WallMesh(v, cells)


def _sheets(x, mesh, record=None, order=None):
    """(count, cell, distance, wall velocity) of the sheets of particles ``x``; with a ``record``
    (``pass_record.PassRecord``), a pass of an implicit step, the particles reordered by ``order``
    after its start (as the neighbour sort does)."""
    st = sheet_state(np.asarray(x, dtype=np.float64), mesh, H, DP, "wendland_c2")
    if record is not None:
        st.pass_record = record
        st.fluid.follow_rows(ROWS)      # what Simulation.begin_pass does
        if order is not None:
            st.fluid.permute(order)
    wc = locate_sheets(st, CUTOFF, 0.25 * CUTOFF, CREASE, False, 0.45)
    dist = st.fluid["wall_distance"].reshape(len(x), -1).copy()
    wvel = st.fluid["wall_velocity"].reshape(len(x), -1, 3).copy()
    return wc.count.copy(), wc.cell.copy(), dist, wvel


def test_the_tank_wall_is_one_sheet_and_the_floor_edge_two():
    mesh = _tank()
    rng = np.random.default_rng(3)
    r = 0.25 * np.sqrt(rng.uniform(0.0, 0.95, 400))
    a = rng.uniform(0, 2 * np.pi, 400)
    z = rng.uniform(0.2, 0.3, 400)           # well above the floor's reach: the side wall alone
    count, cell, dist, _ = _sheets(np.c_[r * np.cos(a), r * np.sin(a), z], mesh)
    near = 0.25 * math.cos(math.pi / 24) - r < CUTOFF * 0.95
    assert near.sum() > 50
    assert np.all(count[near] == 1) and np.all(count[~near] <= 1)
    # at the floor edge: the wall and the floor, each at its own distance
    x = np.array([[0.2, 0.0, 0.03]])
    count, cell, dist, _ = _sheets(x, mesh)
    assert count[0] == 2
    assert sorted(np.round(dist[0, :2], 12)) == sorted([0.03, round(0.25 * math.cos(math.pi / 24) - 0.2, 12)])


def test_a_repeated_pass_keeps_the_first_pass_cells():
    from particle_code.pass_record import PassRecord

    mesh = _tank()
    mesh.move_to(mesh.vertices, np.tile([1e-3, -2e-3, 5e-4], (mesh.n_vertices, 1)))
    rng = np.random.default_rng(7)
    n = 300
    r = 0.25 * np.sqrt(rng.uniform(0.3, 0.9, n))
    a = rng.uniform(0, 2 * np.pi, n)
    x = np.c_[r * np.cos(a), r * np.sin(a), rng.uniform(0.01, 0.3, n)]
    # and one particle on the plane through the axis and a vertical facet edge: equidistant
    # from the two facets, its nearest facet flips with a motion of 1e-9 m across that plane
    edge = math.radians(22.5)
    across = np.array([-math.sin(edge), math.cos(edge), 0.0])
    tie = np.array([0.175 * math.cos(edge), 0.175 * math.sin(edge), 0.175])
    first = np.vstack([x, tie + 1e-9 * across])
    moved = np.vstack([x + rng.normal(0, 1e-7, x.shape), tie - 1e-9 * across])

    record = PassRecord()
    record.begin(repeat=False)
    c1, cell1, _, _ = _sheets(first, mesh, record)
    record.begin(repeat=True)
    # the repeated pass's neighbour sort came out in another order: each particle keeps its own cells
    order = rng.permutation(len(moved))
    c2, cell2, d2, v2 = (a[np.argsort(order)] for a in _sheets(moved, mesh, record, order))
    fc, fcell, fd, fv = _sheets(moved, mesh)            # the fresh search at the moved positions

    assert np.array_equal(c2, c1) and np.array_equal(cell2, cell1)
    assert fcell[-1, 0] != cell1[-1, 0] and fc[-1] == c1[-1] == 1        # the tie flipped afresh, not replayed
    assert abs(fd[-1, 0] - d2[-1, 0]) < 1e-8                            # at the same distance either way
    same = np.all(fcell == cell1, axis=1) & (fc == c1)
    assert same[:-1].all() and (c1 == 2).sum() > 20                    # floor-edge particles included
    for k in range(2):
        on = same & (c1 > k)
        np.testing.assert_allclose(d2[on, k], fd[on, k], rtol=0, atol=1e-14)
        np.testing.assert_allclose(v2[on, k], fv[on, k], rtol=0, atol=1e-14)
