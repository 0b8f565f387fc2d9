"""Wall candidates: the cells within a reach of each point, listed once and queried for many steps.

Verlet's idea (Verlet 1967, Phys. Rev. 159:98) applied to the wall: a point
(a DEM sphere, an SPH particle) lists the cells closer than its query radius
plus a skin s (``wall_candidates``); while its displacement plus the largest
wall-vertex displacement since the listing stays below s, no other cell can
have come within its query radius (the distance to a triangle changes by at
most the largest displacement of its vertices).  The queries (``contacts``,
``nearest``) then scan only those cells, in the same increasing order as the
bin lists, so they give the results of the full bin search to the bit.
``WallCandidateList`` keeps the lists between steps and knows when they are
stale.  Units: m.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange

from ...neighbours import max_displacement
from ..mesh import WallMesh
from .bins import WallBins, bin_of, check_bins
from .cells import closest_point_on_cell


class WallCandidates(NamedTuple):
    """Result of ``wall_candidates``: the cells near each point, a CSR list over the points that have any."""

    sphere: np.ndarray         # (S,) int64 points with at least one candidate cell, increasing
    start: np.ndarray          # (S + 1,) int64 their rows in ``cell``
    cell: np.ndarray           # (M,) int64 candidate cells of each point, increasing
    n_cells: int               # cells of the mesh they were made for
    n_points: int              # points they were made for
    origin: np.ndarray | None = None  # (n,) each current point's index when they were made (followed rows)

    @property
    def per_sphere(self) -> float:
        return len(self.cell) / max(len(self.sphere), 1)

    def rows(self, n: int) -> np.ndarray:
        """(n,) int64: each of the n current points' row in ``start``, -1 for one without candidates."""
        rows = np.full(self.n_points, -1, dtype=np.int64)
        rows[self.sphere] = np.arange(len(self.sphere), dtype=np.int64)
        rows = rows if self.origin is None else rows[self.origin]
        if rows.shape[0] != n:
            raise ValueError(f"wall candidates for {rows.shape[0]} points, queried with {n}")
        return rows


@njit(cache=True)
def _outside_bounding_sphere(px, py, pz, r, c, cell_center, cell_radius):
    reach = r + cell_radius[c]
    return ((px - cell_center[c, 0]) ** 2 + (py - cell_center[c, 1]) ** 2
            + (pz - cell_center[c, 2]) ** 2) >= reach * reach


@njit(cache=True)
def _cells_within(px, py, pz, r, first, last, list_cells, vertices, cells, dim, cell_center, cell_radius,
                  fill, out, s0):
    """How many of the cells list_cells[first:last] lie closer than r to p; with ``fill`` they are
    written to out[s0:] in list order (an upper bound of a sphere's contacts, or its candidates)."""
    n = 0
    r2 = r * r
    for k in range(first, last):
        c = list_cells[k]
        if _outside_bounding_sphere(px, py, pz, r, c, cell_center, cell_radius):
            continue
        qx, qy, qz, u, v, w, code = closest_point_on_cell(px, py, pz, c, vertices, cells, dim)
        dx, dy, dz = px - qx, py - qy, pz - qz
        if dx * dx + dy * dy + dz * dz < r2:
            if fill:
                out[s0 + n] = c
            n += 1
    return n


@njit(cache=True, parallel=True)
def _cells_near(centers, radii, lo, h, nb, bin_start, bin_cells, vertices, cells, cell_center, cell_radius,
                fill, rows, offsets, out):
    """Per point i: its bin rows[i] (-1 outside the grid) and the cells of that bin closer than
    radii[i], counted into offsets[i + 1] or (``fill``) written to out[offsets[i]:offsets[i + 1]]."""
    dim = centers.shape[1]
    for i in prange(centers.shape[0]):
        pz = centers[i, 2] if dim == 3 else 0.0
        b = bin_of(centers[i, 0], centers[i, 1], pz, lo, h, nb)
        rows[i] = b
        n = 0
        if b >= 0:
            n = _cells_within(centers[i, 0], centers[i, 1], pz, radii[i], bin_start[b], bin_start[b + 1],
                              bin_cells, vertices, cells, dim, cell_center, cell_radius, fill, out, offsets[i])
        if not fill:
            offsets[i + 1] = n


def cells_near_all(c, r, mesh, bins, fill):
    """(rows (N,), offsets (N + 1,), cells) of ``_cells_near`` over all points; cells only with ``fill``."""
    n = c.shape[0]
    rows = np.empty(n, dtype=np.int64)
    offsets = np.zeros(n + 1, dtype=np.int64)
    out = np.empty(0, dtype=np.int64)
    args = (c, r, bins.lo, bins.bin_size, bins.n_bins, bins.bin_start, bins.bin_cells, mesh.vertices,
            mesh.cells, bins.cell_center, bins.cell_radius)
    _cells_near(*args, False, rows, offsets, out)
    np.cumsum(offsets, out=offsets)
    if fill:
        out = np.empty(offsets[-1], dtype=np.int64)
        _cells_near(*args, True, rows, offsets, out)
    return rows, offsets, out


def checked_points(centers, radii, mesh, what):
    """``centers`` (N, dim) and ``radii`` (N,) as contiguous float arrays, or a ValueError naming ``what``."""
    c = np.ascontiguousarray(centers, dtype=np.float64)
    r = np.ascontiguousarray(radii, dtype=np.float64)
    if c.ndim != 2 or c.shape[1] != mesh.dim or r.shape != (c.shape[0],):
        raise ValueError(f"{what}: centers must be (N, {mesh.dim}) and radii (N,); got {c.shape}, {r.shape}")
    return c, r


def wall_candidates(centers: np.ndarray, reach: np.ndarray, mesh: WallMesh, bins: WallBins) -> WallCandidates:
    """The cells closer than reach_i (m; a query radius plus a skin) to each point (N, dim) m.

    Each point's cells in increasing order, the order the bin lists hold them;
    the bins must have been built with a cutoff >= the largest reach.
    Cost: one bin scan per point (like one full query).
    """
    c, r = checked_points(centers, reach, mesh, "wall_candidates")
    check_bins(bins, mesh, float(r.max(initial=0.0)), "wall_candidates")
    _, offsets, cells = cells_near_all(c, r, mesh, bins, True)
    counts = np.diff(offsets)
    sphere = np.flatnonzero(counts).astype(np.int64)
    start = np.zeros(len(sphere) + 1, dtype=np.int64)
    np.cumsum(counts[sphere], out=start[1:])
    return WallCandidates(sphere, start, cells, mesh.n_cells, c.shape[0])


class WallCandidateList:
    """Each point's wall candidates (the cells within its query radius + ``skin``), kept between steps.

    They are made anew when a point's displacement plus the largest wall-vertex
    displacement since they were made could exceed the skin.  The owner's
    neighbour list may reorder its points; two ways to stay right:

    - ``list_builds`` (its build count): made anew whenever it was rebuilt; when
      made at a build whose own rebuild test bounds the points' motion by the skin
      (``synced``), that test alone suffices while the wall stands still (DEM);
    - ``pset`` (the ``fields.ParticleSet`` of the points): its rows are followed
      (``follow_rows``) through every reordering and removal, so the lists outlive
      the neighbour sort (SPH).
    """

    FOLLOW = "wall_candidates"

    def __init__(self, skin: float):
        self.skin = float(skin)      # m
        self.lists = None            # WallCandidates, as made
        self.ref = None              # (N, dim) m, the points when they were made
        self.ref_vertices = None     # (V, dim) m, the wall vertices then
        self.wall_moved = 0.0        # m, the largest wall-vertex displacement since
        self.synced = False
        self.builds_seen = -1        # the neighbour list's build count then
        self.builds = 0
        self._seen = None            # the vertex array wall_moved was computed for

    def current(self, pset=None) -> WallCandidates:
        """The lists for the points as they are now (rows followed through ``pset``'s reorderings)."""
        if pset is None:
            return self.lists
        return self.lists._replace(origin=pset.origins[self.FOLLOW])

    def stale(self, pos, mesh, list_builds=None, pset=None) -> bool:
        """True if the lists may miss a cell some point reaches now, or cannot name the points."""
        if self.lists is None or self.lists.n_cells != mesh.n_cells:
            return True
        ref = self.ref
        if pset is not None:
            origin = pset.origins.get(self.FOLLOW)      # None: a new set (repartition, restart)
            if origin is None or origin.shape[0] != pos.shape[0]:
                return True
            ref = ref[origin]
        elif len(ref) != len(pos):
            return True
        if list_builds is not None and list_builds != self.builds_seen:
            return True
        if mesh.vertices is not self._seen:
            # move_to installs a new vertex array: only then can the wall have moved (an O(V) check)
            self._seen = mesh.vertices
            self.wall_moved = float(np.sqrt(((mesh.vertices - self.ref_vertices) ** 2).sum(1).max(initial=0.0)))
        if self.synced and self.wall_moved == 0.0:
            return False
        return max_displacement(pos, ref, np.zeros(pos.shape[1])) + self.wall_moved > self.skin

    def build(self, pos, radius, mesh, bins, list_builds=None, synced=False, pset=None):
        """List the cells within ``radius`` (N,) m + the skin of each point ``pos`` (N, dim) m."""
        self.lists = wall_candidates(pos, radius + self.skin, mesh, bins)
        self.ref = pos.copy()
        self.ref_vertices = mesh.vertices.copy()
        self._seen = mesh.vertices
        self.wall_moved = 0.0
        self.builds_seen = -1 if list_builds is None else list_builds
        self.synced = bool(synced)
        if pset is not None:
            pset.follow_rows(self.FOLLOW)
        self.builds += 1
