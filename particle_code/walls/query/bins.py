"""Cell binning of a wall mesh for queries up to a cutoff, tolerating wall motion up to a skin.

A uniform grid of cubic bins of edge >= the cutoff covers the mesh's bounding
box grown by ``cutoff + skin``.  Every cell is listed in each bin of its grown
bounding box whose centre lies within ``cutoff + skin + half the bin diagonal``
of the cell, so a point finds every cell closer than the cutoff in the ONE bin
that contains it (gather form: no neighbour-bin loop, no races).  With a skin
the bins stay valid while no vertex has moved more than the skin since they were
built (``refresh_wall_bins`` rebuilds only then); the rebuild itself is two
parallel numba passes over the cells (their bins, as a CSR list) and its
transpose (``particle_code.neighbours.csr_transpose``).  Units: m.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from ...neighbours import csr_transpose
from ..mesh import WallMesh
from .cells import closest_point_on_cell

MAX_BINS = 1 << 22  # grid size cap (~4e6 bins, 32 MB of offsets): larger bins beyond it
BIN_FRACTION = 0.5  # default bin edge / (cutoff + skin); see build_wall_bins


@dataclass(eq=False)
class WallBins:
    """Cell binning of a wall mesh (see module doc).

    ``lo`` (3,) m grid origin, ``bin_size`` m, ``n_bins`` (3,) int64 (the third is
    1 in 2D), CSR lists ``bin_start`` (n_total + 1,) and ``bin_cells`` (M,) int64;
    ``cutoff`` m the largest query distance it serves; ``skin`` m the vertex
    motion it tolerates; ``reference_vertices`` the vertices it was built with;
    per-cell bounding spheres (grown by the skin) that let a query skip the exact
    closest-point test of cells that cannot beat the best distance so far.
    """

    lo: np.ndarray
    bin_size: float
    n_bins: np.ndarray
    bin_start: np.ndarray
    bin_cells: np.ndarray
    cutoff: float
    skin: float
    reference_vertices: np.ndarray
    n_cells: int
    cell_center: np.ndarray  # (C, 3) m, centre of each cell's bounding sphere (z = 0 in 2D)
    cell_radius: np.ndarray  # (C,) m, its radius grown by the skin

    @property
    def entries_per_cell(self) -> float:
        return self.bin_cells.shape[0] / max(self.n_cells, 1)


@njit(cache=True)
def bin_of(px, py, pz, lo, h, nb):
    """Linear index of the bin holding p, or -1 outside the grid."""
    ix = int(math.floor((px - lo[0]) / h))
    iy = int(math.floor((py - lo[1]) / h))
    iz = int(math.floor((pz - lo[2]) / h))
    if ix < 0 or iy < 0 or iz < 0 or ix >= nb[0] or iy >= nb[1] or iz >= nb[2]:
        return -1
    return (ix * nb[1] + iy) * nb[2] + iz


@njit(cache=True)
def _cell_bin_box(c, vertices, cells, dim, reach, lo, h, nb):
    """Bin index ranges [i0, i1] per axis of cell c's bounding box grown by ``reach``."""
    lo_c = np.full(3, np.inf)
    hi_c = np.full(3, -np.inf)
    for k in range(cells.shape[1]):
        for d in range(dim):
            x = vertices[cells[c, k], d]
            lo_c[d] = min(lo_c[d], x)
            hi_c[d] = max(hi_c[d], x)
    if dim == 2:
        lo_c[2] = 0.0
        hi_c[2] = 0.0
    i0 = np.empty(3, dtype=np.int64)
    i1 = np.empty(3, dtype=np.int64)
    for d in range(3):
        i0[d] = max(0, int(math.floor((lo_c[d] - reach - lo[d]) / h)))
        i1[d] = min(nb[d] - 1, int(math.floor((hi_c[d] + reach - lo[d]) / h)))
    return i0, i1


@njit(cache=True, inline="always")
def _scan_cell(c, vertices, cells, dim, reach, lo, h, nb, fill, cell_bins, start):
    """The bins of cell c, those whose centre lies within reach + half the bin diagonal of it.

    Counts them, and with ``fill`` writes them to cell_bins[start:] in increasing bin
    order; one scan for both passes, so that they cannot disagree.
    """
    limit2 = (reach + 0.5 * h * math.sqrt(float(dim))) ** 2
    i0, i1 = _cell_bin_box(c, vertices, cells, dim, reach, lo, h, nb)
    n = 0
    for ix in range(i0[0], i1[0] + 1):
        for iy in range(i0[1], i1[1] + 1):
            for iz in range(i0[2], i1[2] + 1):
                bx = lo[0] + (ix + 0.5) * h
                by = lo[1] + (iy + 0.5) * h
                bz = lo[2] + (iz + 0.5) * h if dim == 3 else 0.0
                qx, qy, qz, u, v, w, code = closest_point_on_cell(bx, by, bz, c, vertices, cells, dim)
                if (bx - qx) ** 2 + (by - qy) ** 2 + (bz - qz) ** 2 <= limit2:
                    if fill:
                        cell_bins[start + n] = (ix * nb[1] + iy) * nb[2] + iz
                    n += 1
    return n


@njit(cache=True, parallel=True)
def _count_cell_bins(vertices, cells, dim, reach, lo, h, nb, offsets):
    """offsets[c + 1] = the number of bins of cell c."""
    none = np.empty(0, dtype=np.int64)
    for c in prange(cells.shape[0]):
        offsets[c + 1] = _scan_cell(c, vertices, cells, dim, reach, lo, h, nb, False, none, 0)


@njit(cache=True, parallel=True)
def _fill_cell_bins(vertices, cells, dim, reach, lo, h, nb, offsets, cell_bins):
    """cell_bins[offsets[c]:offsets[c + 1]] = the bins of cell c (the CSR list of the cells' bins)."""
    for c in prange(cells.shape[0]):
        _scan_cell(c, vertices, cells, dim, reach, lo, h, nb, True, cell_bins, offsets[c])


def build_wall_bins(mesh: WallMesh, cutoff: float, skin: float = 0.0,
                    bin_size: float | None = None) -> WallBins:
    """Bin the cells of ``mesh`` for queries up to ``cutoff`` (m), tolerating ``skin`` (m) of motion.

    ``bin_size`` defaults to (cutoff + skin)/2: smaller bins list fewer far cells
    per bin (each bin holds the cells within reach + half its diagonal of its
    centre) at the price of more entries per cell; any size is correct.  The grid
    is coarsened if it would exceed ``MAX_BINS`` bins.  Cost: O(cells x bins
    touched), parallel.
    """
    if not cutoff > 0.0 or skin < 0.0:
        raise ValueError(f"build_wall_bins: need cutoff > 0 and skin >= 0; got {cutoff}, {skin}")
    dim = mesh.dim
    reach = float(cutoff + skin)
    h = float(bin_size if bin_size is not None else BIN_FRACTION * reach)
    if not h > 0.0:
        raise ValueError(f"build_wall_bins: bin_size must be > 0; got {h}")
    if mesh.n_cells:
        vmin = mesh.vertices.min(axis=0)
        vmax = mesh.vertices.max(axis=0)
    else:
        vmin = vmax = np.zeros(dim)
    lo = np.zeros(3)
    span = np.zeros(3)
    lo[:dim] = vmin - reach
    span[:dim] = vmax - vmin + 2.0 * reach
    # A little slack so that points exactly on the grown boundary fall inside.
    lo[:dim] -= 1e-9 * max(1.0, float(span.max()))
    span[:dim] += 2e-9 * max(1.0, float(span.max()))
    n = np.ones(3, dtype=np.int64)
    n[:dim] = np.maximum(1, np.ceil(span[:dim] / h)).astype(np.int64)
    total = int(np.prod(n))
    if total > MAX_BINS:
        h *= (total / MAX_BINS) ** (1.0 / dim)
        n[:dim] = np.maximum(1, np.ceil(span[:dim] / h)).astype(np.int64)
        total = int(np.prod(n))
    offsets = np.zeros(mesh.n_cells + 1, dtype=np.int64)
    _count_cell_bins(mesh.vertices, mesh.cells, dim, reach, lo, h, n, offsets)
    np.cumsum(offsets, out=offsets)
    cell_bins = np.empty(offsets[-1], dtype=np.int64)
    _fill_cell_bins(mesh.vertices, mesh.cells, dim, reach, lo, h, n, offsets, cell_bins)
    # the bins' cells: the transpose of the cells' bins, each bin listing its cells in increasing order
    bin_cells = np.empty(offsets[-1], dtype=np.int64)
    bin_start = csr_transpose(offsets, cell_bins, total, bin_cells)
    center = np.zeros((mesh.n_cells, 3))
    corners = mesh.vertices[mesh.cells]                       # (C, k, dim)
    center[:, :dim] = corners.mean(axis=1)
    radius = np.linalg.norm(corners - center[:, None, :dim], axis=2).max(axis=1) if mesh.n_cells \
        else np.zeros(0)
    return WallBins(lo=lo, bin_size=h, n_bins=n, bin_start=bin_start, bin_cells=bin_cells,
                    cutoff=float(cutoff), skin=float(skin),
                    reference_vertices=mesh.vertices.copy(), n_cells=mesh.n_cells,
                    cell_center=center, cell_radius=radius * (1.0 + 1e-12) + skin)


def max_displacement(bins: WallBins, mesh: WallMesh) -> float:
    """Largest vertex displacement (m) since ``bins`` were built."""
    if mesh.vertices.shape != bins.reference_vertices.shape:
        return np.inf
    if mesh.n_vertices == 0:
        return 0.0
    return float(np.sqrt(((mesh.vertices - bins.reference_vertices) ** 2).sum(axis=1).max()))


def refresh_wall_bins(bins: WallBins, mesh: WallMesh) -> WallBins:
    """``bins`` if still valid for ``mesh`` (no vertex moved more than the skin), else rebuilt."""
    if mesh.n_cells == bins.n_cells and max_displacement(bins, mesh) <= bins.skin:
        return bins
    return build_wall_bins(mesh, bins.cutoff, bins.skin)


def check_bins(bins: WallBins, mesh: WallMesh, reach: float, what: str) -> None:
    if mesh.n_cells != bins.n_cells:
        raise ValueError(f"{what}: bins were built for {bins.n_cells} cells, mesh has {mesh.n_cells}")
    if reach > bins.cutoff * (1.0 + 1e-12):
        raise ValueError(f"{what}: reach {reach} m exceeds the bins' cutoff {bins.cutoff} m; "
                         f"build the bins with a larger cutoff")
    if max_displacement(bins, mesh) > bins.skin:
        raise ValueError(f"{what}: the wall moved more than the bins' skin ({bins.skin} m) since "
                         f"they were built; call refresh_wall_bins(bins, mesh)")

