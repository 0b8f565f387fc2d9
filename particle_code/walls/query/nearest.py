"""Nearest wall point of each particle within a cutoff, with its signed distance (the SPH query).

For each particle the closest point on the wall within the cutoff and its
SIGNED distance, positive on the domain side, by the pseudonormal of the
feature that holds the closest point (Baerentzen & Aanaes 2005:
sign((p - q).n_feature) is exact for a closed, consistently oriented mesh
whatever the feature -- face, edge or vertex).  Gather form over the cells of
the particle's own bin (``bins``) or its own wall candidates (``candidates``).  Units: m, m/s.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from ..mesh import WallMesh
from .bins import WallBins, bin_of, check_bins
from .candidates import WallCandidates
from .cells import closest_point_on_cell, feature_of, feature_pseudonormal, point_velocity

class WallHits(NamedTuple):
    """Result of ``nearest_wall`` (N particles)."""

    distance: np.ndarray       # (N,) m, signed: > 0 on the domain side; = cutoff where cell = -1
    normal: np.ndarray         # (N, dim) unit, from the wall point towards the domain side; 0 if none
    wall_point: np.ndarray     # (N, dim) m, closest point on the wall; the particle itself if none
    cell: np.ndarray           # (N,) int64, cell holding the wall point; -1 if no wall within cutoff
    feature: np.ndarray        # (N,) int8, feature code in that cell (geometry module); -1 if none
    wall_velocity: np.ndarray  # (N, dim) m/s, barycentric interpolation of vertex velocities


@njit(cache=True, parallel=True)
def nearest_wall_kernel(pos, vertices, cells, cell_edges, cell_normal, edge_normal, vertex_normal,
                        vertex_velocity, rows, list_start, list_cells, cell_center, cell_radius,
                        cutoff, distance, normal, wall_point, cell, feature, wall_velocity):
    """Per particle: closest wall point within ``cutoff`` and its signed distance.

    Gather form: particle i scans the cells list_cells[list_start[b]:list_start[b + 1]],
    b = rows[i] (its bin, or its own candidate row; < 0: none).  Sign by the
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
        b = rows[i]
        if b >= 0:
            # cheap pass: |p - centre| + radius bounds the distance to each cell, so the
            # smallest bound caps the search radius before any exact test (why: the cells
            # of a bin come in index order, often far ones first)
            ub = cutoff
            for k in range(list_start[b], list_start[b + 1]):
                c = list_cells[k]
                dc = math.sqrt((px - cell_center[c, 0]) ** 2 + (py - cell_center[c, 1]) ** 2
                               + (pz - cell_center[c, 2]) ** 2) + cell_radius[c]
                ub = min(ub, dc)
            best = ub * ub * (1.0 + 1e-12) if ub < cutoff else cut2
            for k in range(list_start[b], list_start[b + 1]):
                c = list_cells[k]
                # bounding-sphere test first: most listed cells are farther than the best so far
                reach = math.sqrt(best) + cell_radius[c]
                if ((px - cell_center[c, 0]) ** 2 + (py - cell_center[c, 1]) ** 2
                        + (pz - cell_center[c, 2]) ** 2) > reach * reach:
                    continue
                qx, qy, qz, u, v, w, code = closest_point_on_cell(px, py, pz, c, vertices, cells, dim)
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
        kind, index = feature_of(bc, bcode, dim, cells, cell_edges)
        nx, ny, nz = feature_pseudonormal(kind, index, cell_normal, edge_normal, vertex_normal)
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
            wall_velocity[i, d] = point_velocity((bu, bv, bw), bc, cells, vertex_velocity, d)


@njit(cache=True, parallel=True)
def bin_rows(pos, lo, h, nb, rows):
    """rows[i] = the bin holding particle i (``bins.bin_of``), -1 outside the grid."""
    dim = pos.shape[1]
    for i in prange(pos.shape[0]):
        rows[i] = bin_of(pos[i, 0], pos[i, 1], pos[i, 2] if dim == 3 else 0.0, lo, h, nb)


def nearest_wall(positions: np.ndarray, mesh: WallMesh, bins: WallBins, cutoff: float | None = None,
                 candidates: WallCandidates | None = None) -> WallHits:
    """Nearest wall point of each particle within ``cutoff`` (m; default the bins' cutoff).

    ``positions`` (N, dim) m.  With ``candidates`` (``candidates.wall_candidates``, made
    with a reach of at least the cutoff, still complete: the caller's part) each particle
    scans its own candidate cells instead of its bin's: the same result to the bit.  Returns ``WallHits`` (distance signed, > 0 on the
    domain side; normal unit from the wall towards the domain side; wall_point;
    cell, -1 where no wall is within the cutoff; feature code; wall_velocity).
    """
    cutoff = bins.cutoff if cutoff is None else float(cutoff)
    pos = np.ascontiguousarray(positions, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] != mesh.dim:
        raise ValueError(f"nearest_wall: positions must be (N, {mesh.dim}); got {pos.shape}")
    check_bins(bins, mesh, cutoff, "nearest_wall")
    n, dim = pos.shape
    out = WallHits(np.empty(n), np.empty((n, dim)), np.empty((n, dim)), np.empty(n, dtype=np.int64),
                   np.empty(n, dtype=np.int8), np.empty((n, dim)))
    rows, list_start, list_cells = query_rows(pos, mesh, bins, candidates, "nearest_wall")
    nearest_wall_kernel(pos, mesh.vertices, mesh.cells, mesh.cell_edges, mesh.cell_normal,
                        mesh.edge_normal, mesh.vertex_normal, mesh.vertex_velocity, rows, list_start, list_cells,
                        bins.cell_center, bins.cell_radius, cutoff, *out)
    return out


def query_rows(pos, mesh, bins, candidates, what):
    """(rows (N,), list_start, list_cells): the cell list each particle scans, from its bin or
    from ``candidates`` when given (made for this mesh, else a ValueError naming ``what``)."""
    if candidates is None:
        rows = np.empty(pos.shape[0], dtype=np.int64)
        bin_rows(pos, bins.lo, bins.bin_size, bins.n_bins, rows)
        return rows, bins.bin_start, bins.bin_cells
    if candidates.n_cells != mesh.n_cells:
        raise ValueError(f"{what}: candidates for {candidates.n_cells} cells, mesh has {mesh.n_cells}")
    return candidates.rows(pos.shape[0]), candidates.start, candidates.cell
