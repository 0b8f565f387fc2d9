"""Queries of particles against the wall mesh: cell binning, nearest wall, sphere contacts.

Binning (``build_wall_bins``): a uniform grid of cubic bins of edge >= the
cutoff covers the mesh's bounding box grown by ``cutoff + skin``.  Every cell
is listed in each bin of its grown bounding box whose centre lies within
``cutoff + skin + half the bin diagonal`` of the cell, so a point finds every
cell closer than the cutoff in the ONE bin that contains it (gather form: no
neighbour-bin loop, no races).  With a skin the bins stay valid while no vertex
has moved more than the skin since they were built (``refresh_wall_bins``
rebuilds only then); the rebuild itself is two parallel numba passes and a
counting sort.

``nearest_wall`` (SPH): for each particle the closest point on the wall within
the cutoff and its SIGNED distance, positive on the domain side, by the
pseudonormal of the feature that holds the closest point (Baerentzen & Aanaes
2005: sign((p - q).n_feature) is exact for a closed, consistently oriented mesh
whatever the feature -- face, edge or vertex).

``sphere_contacts`` (DEM): the thesis steps per triangle (plane distance,
inside-triangle test, then edge, then vertex), reported once per mesh FEATURE
(see ``mesh`` for the feature ids) and without the shadow contacts that a sphere
on a floor of many small triangles would otherwise feel at the neighbouring
triangles' edges and vertices.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from .geometry import closest_point_on_segment_xy, closest_point_on_triangle_xyz
from .mesh import WallMesh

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


class WallHits(NamedTuple):
    """Result of ``nearest_wall`` (N particles)."""

    distance: np.ndarray       # (N,) m, signed: > 0 on the domain side; = cutoff where cell = -1
    normal: np.ndarray         # (N, dim) unit, from the wall point towards the domain side; 0 if none
    wall_point: np.ndarray     # (N, dim) m, closest point on the wall; the particle itself if none
    cell: np.ndarray           # (N,) int64, cell holding the wall point; -1 if no wall within cutoff
    feature: np.ndarray        # (N,) int8, feature code in that cell (geometry module); -1 if none
    wall_velocity: np.ndarray  # (N, dim) m/s, barycentric interpolation of vertex velocities


class SphereContacts(NamedTuple):
    """Result of ``sphere_contacts`` (K contacts)."""

    sphere: np.ndarray         # (K,) int64 sphere index
    cell: np.ndarray           # (K,) int64 a cell holding the contact feature (the lowest index)
    feature: np.ndarray        # (K,) int64 global feature id (WallMesh doc): face c, C + edge, C + E + vertex
    kind: np.ndarray           # (K,) int8 0 face, 1 edge, 2 vertex
    point: np.ndarray          # (K, dim) m, contact point on the wall
    normal: np.ndarray         # (K, dim) unit, from the wall towards the sphere centre
    overlap: np.ndarray        # (K,) m, radius minus the (signed) centre-wall distance, > 0
    wall_velocity: np.ndarray  # (K, dim) m/s, wall velocity at the contact point


# ---------------------------------------------------------------------------
# numba helpers shared by the kernels (3D and 2D through one code path: 2D
# points carry z = 0 and 2D grids have one bin layer).


@njit(cache=True)
def _closest(px, py, pz, c, vertices, cells, dim):
    """Closest point of cell c to p: (qx, qy, qz, u, v, w, code); barycentrics u, v, w."""
    if dim == 3:
        i, j, k = cells[c, 0], cells[c, 1], cells[c, 2]
        return closest_point_on_triangle_xyz(
            px, py, pz, vertices[i, 0], vertices[i, 1], vertices[i, 2],
            vertices[j, 0], vertices[j, 1], vertices[j, 2],
            vertices[k, 0], vertices[k, 1], vertices[k, 2])
    i, j = cells[c, 0], cells[c, 1]
    qx, qy, t, code = closest_point_on_segment_xy(px, py, vertices[i, 0], vertices[i, 1],
                                                  vertices[j, 0], vertices[j, 1])
    return qx, qy, 0.0, 1.0 - t, t, 0.0, code


@njit(cache=True)
def _feature_index(c, code, dim, cells, cell_edges):
    """(kind, index) of the feature with ``code`` in cell c: kind 0 face, 1 edge, 2 vertex."""
    if code == 0:
        return 0, c
    if dim == 3:
        if code <= 3:
            return 1, cell_edges[c, code - 1]
        return 2, cells[c, code - 4]
    return 2, cells[c, code - 1]


@njit(cache=True)
def _pseudonormal(kind, index, cell_normal, edge_normal, vertex_normal):
    if kind == 0:
        n = cell_normal[index]
    elif kind == 1:
        n = edge_normal[index]
    else:
        n = vertex_normal[index]
    if n.shape[0] == 3:
        return n[0], n[1], n[2]
    return n[0], n[1], 0.0


@njit(cache=True)
def _bin_of(px, py, pz, lo, h, nb):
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


@njit(cache=True, parallel=True)
def _count_bins_per_cell(vertices, cells, dim, reach, lo, h, nb, counts):
    half_diag = 0.5 * h * math.sqrt(float(dim))
    limit2 = (reach + half_diag) ** 2
    for c in prange(cells.shape[0]):
        i0, i1 = _cell_bin_box(c, vertices, cells, dim, reach, lo, h, nb)
        n = 0
        for ix in range(i0[0], i1[0] + 1):
            for iy in range(i0[1], i1[1] + 1):
                for iz in range(i0[2], i1[2] + 1):
                    bx = lo[0] + (ix + 0.5) * h
                    by = lo[1] + (iy + 0.5) * h
                    bz = lo[2] + (iz + 0.5) * h if dim == 3 else 0.0
                    qx, qy, qz, u, v, w, code = _closest(bx, by, bz, c, vertices, cells, dim)
                    if (bx - qx) ** 2 + (by - qy) ** 2 + (bz - qz) ** 2 <= limit2:
                        n += 1
        counts[c] = n


@njit(cache=True, parallel=True)
def _fill_bins_per_cell(vertices, cells, dim, reach, lo, h, nb, offsets, pair_bin, pair_cell):
    half_diag = 0.5 * h * math.sqrt(float(dim))
    limit2 = (reach + half_diag) ** 2
    for c in prange(cells.shape[0]):
        i0, i1 = _cell_bin_box(c, vertices, cells, dim, reach, lo, h, nb)
        n = offsets[c]
        for ix in range(i0[0], i1[0] + 1):
            for iy in range(i0[1], i1[1] + 1):
                for iz in range(i0[2], i1[2] + 1):
                    bx = lo[0] + (ix + 0.5) * h
                    by = lo[1] + (iy + 0.5) * h
                    bz = lo[2] + (iz + 0.5) * h if dim == 3 else 0.0
                    qx, qy, qz, u, v, w, code = _closest(bx, by, bz, c, vertices, cells, dim)
                    if (bx - qx) ** 2 + (by - qy) ** 2 + (bz - qz) ** 2 <= limit2:
                        pair_bin[n] = (ix * nb[1] + iy) * nb[2] + iz
                        pair_cell[n] = c
                        n += 1


@njit(cache=True)
def _counting_sort(pair_bin, pair_cell, n_total, bin_start, bin_cells):
    """CSR by bin; stable, so each bin lists its cells in increasing index order."""
    for k in range(pair_bin.shape[0]):
        bin_start[pair_bin[k] + 1] += 1
    for b in range(n_total):
        bin_start[b + 1] += bin_start[b]
    fill = bin_start[:-1].copy()
    for k in range(pair_bin.shape[0]):
        b = pair_bin[k]
        bin_cells[fill[b]] = pair_cell[k]
        fill[b] += 1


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
    counts = np.zeros(mesh.n_cells, dtype=np.int64)
    _count_bins_per_cell(mesh.vertices, mesh.cells, dim, reach, lo, h, n, counts)
    offsets = np.zeros(mesh.n_cells + 1, dtype=np.int64)
    np.cumsum(counts, out=offsets[1:])
    pair_bin = np.empty(offsets[-1], dtype=np.int64)
    pair_cell = np.empty(offsets[-1], dtype=np.int64)
    _fill_bins_per_cell(mesh.vertices, mesh.cells, dim, reach, lo, h, n, offsets, pair_bin, pair_cell)
    bin_start = np.zeros(total + 1, dtype=np.int64)
    bin_cells = np.empty(offsets[-1], dtype=np.int64)
    _counting_sort(pair_bin, pair_cell, total, bin_start, bin_cells)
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


def _check_bins(bins: WallBins, mesh: WallMesh, reach: float, what: str) -> None:
    if mesh.n_cells != bins.n_cells:
        raise ValueError(f"{what}: bins were built for {bins.n_cells} cells, mesh has {mesh.n_cells}")
    if reach > bins.cutoff * (1.0 + 1e-12):
        raise ValueError(f"{what}: reach {reach} m exceeds the bins' cutoff {bins.cutoff} m; "
                         f"build the bins with a larger cutoff")
    if max_displacement(bins, mesh) > bins.skin:
        raise ValueError(f"{what}: the wall moved more than the bins' skin ({bins.skin} m) since "
                         f"they were built; call refresh_wall_bins(bins, mesh)")


# ---------------------------------------------------------------------------
# nearest wall (SPH)


@njit(cache=True, parallel=True)
def nearest_wall_kernel(pos, vertices, cells, cell_edges, cell_normal, edge_normal, vertex_normal,
                        vertex_velocity, lo, h, nb, bin_start, bin_cells, cell_center, cell_radius,
                        cutoff, distance, normal, wall_point, cell, feature, wall_velocity):
    """Per particle: closest wall point within ``cutoff`` and its signed distance.

    Gather form (each particle scans the cells of its own bin).  Sign by the
    pseudonormal n_f of the closest feature (Baerentzen & Aanaes 2005):
    distance = sign((p - q).n_f) |p - q|; normal = sign (p - q)/|p - q|, or n_f
    when p lies on the wall.  wall_velocity = sum_k beta_k v_k over the cell's
    vertices with the barycentric coordinates beta of q.
    Writes distance, normal, wall_point, cell, feature, wall_velocity.
    """
    dim = pos.shape[1]
    cut2 = cutoff * cutoff
    for i in prange(pos.shape[0]):
        px = pos[i, 0]
        py = pos[i, 1]
        pz = pos[i, 2] if dim == 3 else 0.0
        best = cut2
        bc = -1
        bqx = bqy = bqz = bu = bv = bw = 0.0
        bcode = 0
        b = _bin_of(px, py, pz, lo, h, nb)
        if b >= 0:
            # cheap pass: |p - centre| + radius bounds the distance to each cell, so the
            # smallest bound caps the search radius before any exact test (why: the cells
            # of a bin come in index order, often far ones first)
            ub = cutoff
            for k in range(bin_start[b], bin_start[b + 1]):
                c = bin_cells[k]
                dc = math.sqrt((px - cell_center[c, 0]) ** 2 + (py - cell_center[c, 1]) ** 2
                               + (pz - cell_center[c, 2]) ** 2) + cell_radius[c]
                ub = min(ub, dc)
            best = ub * ub * (1.0 + 1e-12) if ub < cutoff else cut2
            for k in range(bin_start[b], bin_start[b + 1]):
                c = bin_cells[k]
                # bounding-sphere test first: most listed cells are farther than the best so far
                reach = math.sqrt(best) + cell_radius[c]
                if ((px - cell_center[c, 0]) ** 2 + (py - cell_center[c, 1]) ** 2
                        + (pz - cell_center[c, 2]) ** 2) > reach * reach:
                    continue
                qx, qy, qz, u, v, w, code = _closest(px, py, pz, c, vertices, cells, dim)
                d2 = (px - qx) ** 2 + (py - qy) ** 2 + (pz - qz) ** 2
                if d2 < best or (bc < 0 and d2 <= best):
                    best = d2
                    bc = c
                    bqx, bqy, bqz, bu, bv, bw, bcode = qx, qy, qz, u, v, w, code
        cell[i] = bc
        if bc < 0:
            distance[i] = cutoff
            feature[i] = -1
            for d in range(dim):
                normal[i, d] = 0.0
                wall_point[i, d] = pos[i, d]
                wall_velocity[i, d] = 0.0
            continue
        kind, index = _feature_index(bc, bcode, dim, cells, cell_edges)
        nx, ny, nz = _pseudonormal(kind, index, cell_normal, edge_normal, vertex_normal)
        dx, dy, dz = px - bqx, py - bqy, pz - bqz
        r = math.sqrt(best)
        s = dx * nx + dy * ny + dz * nz
        sign = 1.0 if s >= 0.0 else -1.0
        feature[i] = bcode
        distance[i] = sign * r
        wall_point[i, 0] = bqx
        wall_point[i, 1] = bqy
        if r > 0.0:
            normal[i, 0] = sign * dx / r
            normal[i, 1] = sign * dy / r
        else:
            normal[i, 0] = nx
            normal[i, 1] = ny
        if dim == 3:
            wall_point[i, 2] = bqz
            normal[i, 2] = sign * dz / r if r > 0.0 else nz
        for d in range(dim):
            vel = bu * vertex_velocity[cells[bc, 0], d] + bv * vertex_velocity[cells[bc, 1], d]
            if dim == 3:
                vel += bw * vertex_velocity[cells[bc, 2], d]
            wall_velocity[i, d] = vel


def nearest_wall(positions: np.ndarray, mesh: WallMesh, bins: WallBins,
                 cutoff: float | None = None) -> WallHits:
    """Nearest wall point of each particle within ``cutoff`` (m; default the bins' cutoff).

    ``positions`` (N, dim) m.  Returns ``WallHits`` (distance signed, > 0 on the
    domain side; normal unit from the wall towards the domain side; wall_point;
    cell, -1 where no wall is within the cutoff; feature code; wall_velocity).
    """
    cutoff = bins.cutoff if cutoff is None else float(cutoff)
    pos = np.ascontiguousarray(positions, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] != mesh.dim:
        raise ValueError(f"nearest_wall: positions must be (N, {mesh.dim}); got {pos.shape}")
    _check_bins(bins, mesh, cutoff, "nearest_wall")
    n, dim = pos.shape
    out = WallHits(np.empty(n), np.empty((n, dim)), np.empty((n, dim)), np.empty(n, dtype=np.int64),
                   np.empty(n, dtype=np.int8), np.empty((n, dim)))
    nearest_wall_kernel(pos, mesh.vertices, mesh.cells, mesh.cell_edges, mesh.cell_normal,
                        mesh.edge_normal, mesh.vertex_normal, mesh.vertex_velocity,
                        bins.lo, bins.bin_size, bins.n_bins, bins.bin_start, bins.bin_cells,
                        bins.cell_center, bins.cell_radius, cutoff, *out)
    return out


# ---------------------------------------------------------------------------
# sphere contacts (DEM)


@njit(cache=True)
def _outside_bounding_sphere(px, py, pz, r, c, cell_center, cell_radius):
    reach = r + cell_radius[c]
    return ((px - cell_center[c, 0]) ** 2 + (py - cell_center[c, 1]) ** 2
            + (pz - cell_center[c, 2]) ** 2) >= reach * reach


@njit(cache=True)
def _sphere_raw_hits(px, py, pz, r, b, vertices, cells, dim, bin_start, bin_cells,
                     cell_center, cell_radius):
    """Number of cells of bin b closer than r to p (an upper bound of the contacts)."""
    n = 0
    if b < 0:
        return 0
    r2 = r * r
    for k in range(bin_start[b], bin_start[b + 1]):
        if _outside_bounding_sphere(px, py, pz, r, bin_cells[k], cell_center, cell_radius):
            continue
        qx, qy, qz, u, v, w, code = _closest(px, py, pz, bin_cells[k], vertices, cells, dim)
        if (px - qx) ** 2 + (py - qy) ** 2 + (pz - qz) ** 2 < r2:
            n += 1
    return n


@njit(cache=True)
def _is_shadowed(j, qx, qy, qz, keep, px_, py_, pz_, nx_, ny_, nz_, tol):
    """True if point q lies on or behind the tangent plane of a kept contact."""
    for k in range(keep.shape[0]):
        if keep[k] and k != j:
            if (qx - px_[k]) * nx_[k] + (qy - py_[k]) * ny_[k] + (qz - pz_[k]) * nz_[k] <= tol:
                return True
    return False


@njit(cache=True, parallel=True)
def sphere_contacts_kernel(centers, radii, vertices, cells, cell_edges, cell_normal, edge_normal,
                           vertex_normal, vertex_velocity, lo, h, nb, bin_start, bin_cells,
                           cell_center, cell_radius, offsets, n_cells, n_edges, coplanar_tol,
                           o_valid, o_cell, o_feat, o_kind, o_point, o_normal, o_overlap, o_vel):
    """Sphere-wall contacts, one per touched feature (thesis steps 1-4; see ``sphere_contacts``).

    Per sphere (centre p, radius r) and cell of its bin, Ericson's closest point
    q gives the plane-distance / inside-triangle / edge / vertex cases at once.
    With |p - q| < r, s = sign((p - q).n_f) by the feature's pseudonormal n_f:
    normal s (p - q)/|p - q| (n_c for a face: the plane normal), overlap
    r - s |p - q| (r - plane distance for a face).  A centre behind the wall
    (s < 0) counts only from the nearest feature, where the sign is exact.
    Then (why: a sphere on a floor of small triangles touches the neighbouring
    triangles' edges and vertices too, shadows of the one real contact):
    - face contacts that coincide (same plane, same point: the foot on a shared
      edge seen as interior by both cells) are kept once;
    - edge/vertex contacts are kept once per feature id, deepest first, and
      dropped when q lies on or behind (tolerance ``coplanar_tol`` r) the
      tangent plane of a kept face contact or of a deeper kept edge/vertex
      contact: the plane of that contact already gives it.
    Writes slots offsets[i] .. offsets[i+1]-1 of the o_* arrays; o_valid marks
    the slots used.
    """
    dim = centers.shape[1]
    for i in prange(centers.shape[0]):
        n_raw = offsets[i + 1] - offsets[i]
        if n_raw == 0:
            continue
        px = centers[i, 0]
        py = centers[i, 1]
        pz = centers[i, 2] if dim == 3 else 0.0
        r = radii[i]
        tol = coplanar_tol * r
        b = _bin_of(px, py, pz, lo, h, nb)
        fid = np.empty(n_raw, dtype=np.int64)
        cel = np.empty(n_raw, dtype=np.int64)
        kind = np.empty(n_raw, dtype=np.int64)
        qx_ = np.empty(n_raw)
        qy_ = np.empty(n_raw)
        qz_ = np.empty(n_raw)
        nx_ = np.empty(n_raw)
        ny_ = np.empty(n_raw)
        nz_ = np.empty(n_raw)
        ov = np.empty(n_raw)
        bu_ = np.empty(n_raw)
        bv_ = np.empty(n_raw)
        bw_ = np.empty(n_raw)
        sd2 = np.empty(n_raw)
        m = 0
        r2 = r * r
        nearest2 = np.inf
        for k in range(bin_start[b], bin_start[b + 1]):
            c = bin_cells[k]
            if _outside_bounding_sphere(px, py, pz, r, c, cell_center, cell_radius):
                continue
            qx, qy, qz, u, v, w, code = _closest(px, py, pz, c, vertices, cells, dim)
            dx, dy, dz = px - qx, py - qy, pz - qz
            d2 = dx * dx + dy * dy + dz * dz
            if d2 >= r2:
                continue
            nearest2 = min(nearest2, d2)
            kd, idx = _feature_index(c, code, dim, cells, cell_edges)
            nx, ny, nz = _pseudonormal(kd, idx, cell_normal, edge_normal, vertex_normal)
            dist = math.sqrt(d2)
            sign = 1.0 if dx * nx + dy * ny + dz * nz >= 0.0 else -1.0
            if dist > 0.0:
                nx, ny, nz = sign * dx / dist, sign * dy / dist, sign * dz / dist
            fid[m] = idx if kd == 0 else (n_cells + idx if kd == 1 else n_cells + n_edges + idx)
            cel[m] = c
            kind[m] = kd
            qx_[m], qy_[m], qz_[m] = qx, qy, qz
            nx_[m], ny_[m], nz_[m] = nx, ny, nz
            ov[m] = r - sign * dist
            sd2[m] = sign * d2
            bu_[m], bv_[m], bw_[m] = u, v, w
            m += 1
        keep = np.zeros(m, dtype=np.bool_)
        # A centre behind the wall (negative pseudonormal sign) is trusted only from the
        # nearest feature, the one for which the sign is exact (Baerentzen & Aanaes 2005);
        # a farther cell's feature may see a wrong sign and would give a huge false overlap.
        drop = np.zeros(m, dtype=np.bool_)
        for j in range(m):
            drop[j] = sd2[j] < 0.0 and -sd2[j] > nearest2 * (1.0 + 1e-9) + 1e-300
        # Faces, deepest first; a coinciding face (parallel, q on its plane) is a duplicate.
        order = np.argsort(-ov[:m], kind="mergesort")
        for jj in range(m):
            j = order[jj]
            if kind[j] != 0 or drop[j]:
                continue
            dup = False
            for k in range(m):
                if keep[k] and kind[k] == 0:
                    if (nx_[j] * nx_[k] + ny_[j] * ny_[k] + nz_[j] * nz_[k] > 1.0 - 1e-9 and
                            abs((qx_[j] - qx_[k]) * nx_[k] + (qy_[j] - qy_[k]) * ny_[k]
                                + (qz_[j] - qz_[k]) * nz_[k]) <= tol):
                        dup = True
                        break
            keep[j] = not dup
        # Edges and vertices, deepest first (edges before vertices at equal depth).
        for pass_kind in range(1, 3):
            for jj in range(m):
                j = order[jj]
                if kind[j] != pass_kind or drop[j]:
                    continue
                seen = False
                for k in range(m):
                    if keep[k] and fid[k] == fid[j]:
                        seen = True
                        # the lowest cell index names a shared feature, whichever cell found it first
                        if cel[j] < cel[k]:
                            cel[k] = cel[j]
                        break
                if seen:
                    continue
                if not _is_shadowed(j, qx_[j], qy_[j], qz_[j], keep, qx_, qy_, qz_, nx_, ny_, nz_, tol):
                    keep[j] = True
        s = offsets[i]
        for j in range(m):
            if not keep[j]:
                continue
            o_valid[s] = True
            o_cell[s] = cel[j]
            o_feat[s] = fid[j]
            o_kind[s] = kind[j]
            o_point[s, 0] = qx_[j]
            o_point[s, 1] = qy_[j]
            o_normal[s, 0] = nx_[j]
            o_normal[s, 1] = ny_[j]
            if dim == 3:
                o_point[s, 2] = qz_[j]
                o_normal[s, 2] = nz_[j]
            o_overlap[s] = ov[j]
            c = cel[j]
            # a shared feature's point is the same from every cell; recompute its
            # barycentrics in the reporting cell for the velocity
            qx, qy, qz, u, v, w, code = _closest(qx_[j], qy_[j], qz_[j], c, vertices, cells, dim)
            for d in range(dim):
                vel = u * vertex_velocity[cells[c, 0], d] + v * vertex_velocity[cells[c, 1], d]
                if dim == 3:
                    vel += w * vertex_velocity[cells[c, 2], d]
                o_vel[s, d] = vel
            s += 1


@njit(cache=True, parallel=True)
def _count_raw(centers, radii, vertices, cells, lo, h, nb, bin_start, bin_cells, cell_center,
               cell_radius, counts):
    dim = centers.shape[1]
    for i in prange(centers.shape[0]):
        pz = centers[i, 2] if dim == 3 else 0.0
        b = _bin_of(centers[i, 0], centers[i, 1], pz, lo, h, nb)
        counts[i] = _sphere_raw_hits(centers[i, 0], centers[i, 1], pz, radii[i], b, vertices, cells,
                                     dim, bin_start, bin_cells, cell_center, cell_radius)


def sphere_contacts(centers: np.ndarray, radii: np.ndarray, mesh: WallMesh, bins: WallBins,
                    coplanar_tol: float = 1e-6) -> SphereContacts:
    """Contacts of spheres (centres (N, dim) m, radii (N,) m) with the wall, one per feature.

    Thesis steps per triangle: distance to the plane, inside-triangle test, then
    edge, then vertex contact; see ``sphere_contacts_kernel`` for the rules that
    keep a sphere rolling across many small coplanar triangles at ONE contact
    with the same normal and overlap as on one large triangle.  The bins must
    have been built with a cutoff >= the largest radius.  Contacts are ordered
    by sphere.  ``coplanar_tol`` is relative to the radius.
    """
    c = np.ascontiguousarray(centers, dtype=np.float64)
    r = np.ascontiguousarray(radii, dtype=np.float64)
    if c.ndim != 2 or c.shape[1] != mesh.dim or r.shape != (c.shape[0],):
        raise ValueError(f"sphere_contacts: centers must be (N, {mesh.dim}) and radii (N,); "
                         f"got {c.shape}, {r.shape}")
    _check_bins(bins, mesh, float(r.max(initial=0.0)), "sphere_contacts")
    n, dim = c.shape
    counts = np.zeros(n, dtype=np.int64)
    _count_raw(c, r, mesh.vertices, mesh.cells, bins.lo, bins.bin_size, bins.n_bins,
               bins.bin_start, bins.bin_cells, bins.cell_center, bins.cell_radius, counts)
    offsets = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=offsets[1:])
    m = int(offsets[-1])
    valid = np.zeros(m, dtype=np.bool_)
    cell = np.empty(m, dtype=np.int64)
    feat = np.empty(m, dtype=np.int64)
    kind = np.empty(m, dtype=np.int64)
    point = np.empty((m, dim))
    normal = np.empty((m, dim))
    overlap = np.empty(m)
    vel = np.empty((m, dim))
    sphere_contacts_kernel(c, r, mesh.vertices, mesh.cells, mesh.cell_edges, mesh.cell_normal,
                           mesh.edge_normal, mesh.vertex_normal, mesh.vertex_velocity,
                           bins.lo, bins.bin_size, bins.n_bins, bins.bin_start, bins.bin_cells,
                           bins.cell_center, bins.cell_radius, offsets, mesh.n_cells, mesh.n_edges, float(coplanar_tol),
                           valid, cell, feat, kind, point, normal, overlap, vel)
    sphere = np.repeat(np.arange(n, dtype=np.int64), counts)
    return SphereContacts(sphere[valid], cell[valid], feat[valid], kind[valid].astype(np.int8),
                          point[valid], normal[valid], overlap[valid], vel[valid])
