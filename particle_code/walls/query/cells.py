"""What a wall query learns from one cell: its closest point, the feature holding it, that feature's normal.

numba kernels shared by the binning (``bins``), the nearest wall (``nearest``)
and the sphere contacts (``contacts``), and by the SPH wall sheets.  3D and 2D
go through one code path: 2D points carry z = 0 (a 2D cell is a segment).  The
closest point is Ericson's (2005, Real-Time Collision Detection, 5.1.2 and
5.1.5; ``walls.geometry``), with its barycentric coordinates and feature code;
the feature ids and pseudonormals are those of ``walls.mesh`` (Baerentzen &
Aanaes 2005: the angle-weighted pseudonormal of the feature holding the
closest point gives the exact inside/outside sign).  Units: m.
"""
from __future__ import annotations

from numba import njit

from ..geometry import closest_point_on_segment_xy, closest_point_on_triangle_xyz


@njit(cache=True)
def closest_point_on_cell(px, py, pz, c, vertices, cells, dim):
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
def feature_of(c, code, dim, cells, cell_edges):
    """(kind, index) of the feature with ``code`` in cell c: kind 0 face, 1 edge, 2 vertex."""
    if code == 0:
        return 0, c
    if dim == 3:
        if code <= 3:
            return 1, cell_edges[c, code - 1]
        return 2, cells[c, code - 4]
    return 2, cells[c, code - 1]


@njit(cache=True)
def feature_pseudonormal(kind, index, cell_normal, edge_normal, vertex_normal):
    if kind == 0:
        n = cell_normal[index]
    elif kind == 1:
        n = edge_normal[index]
    else:
        n = vertex_normal[index]
    if n.shape[0] == 3:
        return n[0], n[1], n[2]
    return n[0], n[1], 0.0


@njit(cache=True, inline="always")
def point_velocity(bary, c, cells, vertex_velocity, d):
    """Component d (m/s) of the velocity of cell c's point with barycentric coordinates ``bary``
    (the interpolation of its vertex velocities)."""
    vel = 0.0
    for a in range(cells.shape[1]):
        vel += bary[a] * vertex_velocity[cells[c, a], d]
    return vel
