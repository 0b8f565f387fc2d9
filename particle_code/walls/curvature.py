"""Discrete mean curvature of the wall mesh (for the curvature-corrected SPH wall weights).

3D: the mean-curvature normal of Meyer, Desbrun, Schroeder & Barr 2003
("Discrete differential-geometry operators for triangulated 2-manifolds",
Visualization and Mathematics III, eq. 8 and the A_mixed area of fig. 4):

    K(x_i) = 1/(2 A_mixed) sum_j (cot a_ij + cot b_ij) (x_i - x_j)     (1/m)

and the mean curvature H = (k1 + k2)/2 = |K|/2 (1/m).  2D: the curvature of a
polyline at a vertex is the turning angle over the dual length,
k_i = theta_i / ((l_in + l_out)/2) (1/m).

Sign convention (both dimensions): H > 0 where the wall bends around the domain
(the side of the normals): the inside of a spherical or cylindrical tank has
H = +1/R and +1/(2R); a ball obstacle with the fluid outside has H = -1/R.
In 3D this is H = -sign(K . n_v) |K|/2 with n_v the inward vertex pseudonormal.

Creases and open boundaries: the formula assumes a smooth surface around the
vertex.  A vertex on a sharp edge (dihedral deviation above ``crease_angle``),
an open boundary or a non-manifold edge has no meaningful single value (the
rim of a cylinder's base belongs to a curved side and a flat bottom), so the
value used by a cell at such a corner (``corner_curvature``) is the mean of the
cell's smooth corners, or 0 when it has none (a flat face bounded by creases).
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .geometry import _scatter_add

DEFAULT_CREASE_ANGLE = np.radians(45.0)


def mean_curvature_normal(vertices: np.ndarray, cells: np.ndarray):
    """Meyer et al. 2003 mean-curvature normal K (V, 3) (1/m) and A_mixed (V,) (m^2).

    Per triangle with corners (i, j, l) the cotangent of the angle at a corner
    weights the opposite edge.  A_mixed is the Voronoi area (Meyer eq. 7,
    (|x_i - x_l|^2 cot j + |x_i - x_j|^2 cot l)/8) for non-obtuse triangles,
    area/2 at an obtuse corner and area/4 at the others of an obtuse triangle.
    Vertices used by no cell get K = 0, A_mixed = 0.
    """
    nv = vertices.shape[0]
    x = [vertices[cells[:, k]] for k in range(3)]
    cot = np.empty((cells.shape[0], 3))
    obtuse = np.empty((cells.shape[0], 3), dtype=bool)
    for k in range(3):
        e1 = x[(k + 1) % 3] - x[k]
        e2 = x[(k + 2) % 3] - x[k]
        dot = np.einsum("ij,ij->i", e1, e2)
        cross = np.linalg.norm(np.cross(e1, e2), axis=1)
        cot[:, k] = dot / np.maximum(cross, 1e-300)
        obtuse[:, k] = dot < 0.0
    area = 0.5 * np.linalg.norm(np.cross(x[1] - x[0], x[2] - x[0]), axis=1)
    any_obtuse = obtuse.any(axis=1)
    ksum = np.zeros((nv, 3))
    amix = np.zeros(nv)
    for k in range(3):
        j, l = (k + 1) % 3, (k + 2) % 3
        dij = x[k] - x[j]
        dil = x[k] - x[l]
        contrib = cot[:, l:l + 1] * dij + cot[:, j:j + 1] * dil
        ksum += _scatter_add(cells[:, k], contrib, nv)
        voronoi = (np.einsum("ij,ij->i", dil, dil) * cot[:, j]
                   + np.einsum("ij,ij->i", dij, dij) * cot[:, l]) / 8.0
        a = np.where(~any_obtuse, voronoi, np.where(obtuse[:, k], 0.5 * area, 0.25 * area))
        amix += np.bincount(cells[:, k], weights=a, minlength=nv)
    k_normal = np.divide(ksum, 2.0 * amix[:, None], out=np.zeros_like(ksum),
                         where=amix[:, None] > 0.0)
    return k_normal, amix


def turning_curvature(vertices: np.ndarray, cells: np.ndarray):
    """2D polyline curvature k_i = theta_i / ((l_in + l_out)/2) (1/m), signed.

    theta_i = atan2(t_in x t_out, t_in . t_out) is the turning angle from the
    incoming to the outgoing segment; it is positive for a left turn, i.e. when
    the line bends towards its left normal, the domain side.  Returns (k (V,),
    regular (V,) bool, theta (V,) rad); a vertex is regular when exactly one
    segment enters and one leaves it (elsewhere k = theta = 0).
    """
    nv = vertices.shape[0]
    n_in = np.bincount(cells[:, 1], minlength=nv)
    n_out = np.bincount(cells[:, 0], minlength=nv)
    regular = (n_in == 1) & (n_out == 1)
    seg_in = np.full(nv, -1, dtype=np.int64)
    seg_out = np.full(nv, -1, dtype=np.int64)
    seg_in[cells[:, 1]] = np.arange(cells.shape[0])
    seg_out[cells[:, 0]] = np.arange(cells.shape[0])
    k = np.zeros(nv)
    v = np.nonzero(regular)[0]
    t_in = vertices[cells[seg_in[v], 1]] - vertices[cells[seg_in[v], 0]]
    t_out = vertices[cells[seg_out[v], 1]] - vertices[cells[seg_out[v], 0]]
    theta = np.arctan2(t_in[:, 0] * t_out[:, 1] - t_in[:, 1] * t_out[:, 0],
                       np.einsum("ij,ij->i", t_in, t_out))
    dual = 0.5 * (np.linalg.norm(t_in, axis=1) + np.linalg.norm(t_out, axis=1))
    k[v] = theta / dual
    turning = np.zeros(nv)
    turning[v] = theta
    return k, regular, turning


def crease_vertices(vertices, cells, cell_normal, cell_edges, edges,
                    crease_angle: float = DEFAULT_CREASE_ANGLE) -> np.ndarray:
    """Vertices (V,) bool on a sharp edge, an open boundary or a non-manifold edge.

    3D: an edge is sharp when the angle between the normals of its two cells
    exceeds ``crease_angle`` (rad); from |n1 + n2| = 2 cos(angle/2).
    2D: a vertex is sharp when the turning angle exceeds ``crease_angle`` or it
    is not a regular polyline vertex.
    """
    nv = vertices.shape[0]
    if vertices.shape[1] == 2:
        _, regular, theta = turning_curvature(vertices, cells)
        out = ~regular | (np.abs(theta) > crease_angle)
        used = np.bincount(cells.ravel(), minlength=nv) > 0
        return out & used
    ne = edges.shape[0]
    count = np.bincount(cell_edges.ravel(), minlength=ne)
    nsum = _scatter_add(cell_edges.ravel(), np.repeat(cell_normal, 3, axis=0), ne)
    half = np.clip(np.linalg.norm(nsum, axis=1) / 2.0, -1.0, 1.0)
    sharp_edge = (count != 2) | (2.0 * np.arccos(half) > crease_angle)
    out = np.zeros(nv, dtype=bool)
    out[edges[sharp_edge, 0]] = True
    out[edges[sharp_edge, 1]] = True
    return out


def vertex_mean_curvature(vertices, cells, vertex_normal):
    """Signed mean curvature H (V,) (1/m) and the curvature normal K (V, dim) (1/m).

    3D: Meyer et al. 2003, H = -sign(K . n_v) |K| / 2.  2D: the turning-angle
    curvature, K = -k n_v (so that in both dimensions K points away from the
    domain where the wall bends around it, as Meyer's K points out of a sphere).
    """
    if vertices.shape[1] == 3:
        k_normal, _ = mean_curvature_normal(vertices, cells)
        sign = -np.sign(np.einsum("ij,ij->i", k_normal, vertex_normal))
        return sign * 0.5 * np.linalg.norm(k_normal, axis=1), k_normal
    k, _, _ = turning_curvature(vertices, cells)
    return k, -k[:, None] * vertex_normal


def corner_curvature(cells: np.ndarray, vertex_h: np.ndarray, crease: np.ndarray) -> np.ndarray:
    """Curvature (C, dim) that each cell uses at its corners (1/m).

    The vertex value where the vertex is smooth; at a crease or boundary vertex
    the mean of the cell's smooth corners (0 if none), so that a wall cell next
    to a sharp rim keeps the curvature of its own smooth patch.
    """
    hc = vertex_h[cells]
    smooth = ~crease[cells]
    n_smooth = smooth.sum(axis=1)
    mean = np.where(n_smooth > 0, (hc * smooth).sum(axis=1) / np.maximum(n_smooth, 1), 0.0)
    return np.where(smooth, hc, mean[:, None])


@njit(cache=True)
def interpolate_corner_3d(q, a, b, c, ha, hb, hc):
    """Linear (barycentric) interpolation of corner values ha, hb, hc at q in triangle abc.

    Barycentric coordinates by the projected-area formulas (Ericson 2005, 3.4);
    q is assumed to lie on the triangle (a closest point).
    """
    v0 = b - a
    v1 = c - a
    v2 = q - a
    d00 = np.dot(v0, v0)
    d01 = np.dot(v0, v1)
    d11 = np.dot(v1, v1)
    d20 = np.dot(v2, v0)
    d21 = np.dot(v2, v1)
    den = d00 * d11 - d01 * d01
    if den <= 0.0:
        return (ha + hb + hc) / 3.0
    v = (d11 * d20 - d01 * d21) / den
    w = (d00 * d21 - d01 * d20) / den
    return (1.0 - v - w) * ha + v * hb + w * hc


@njit(cache=True)
def interpolate_corner_2d(q, a, b, ha, hb):
    """Linear interpolation of end values ha, hb at q on segment ab."""
    e = b - a
    ee = np.dot(e, e)
    t = np.dot(q - a, e) / ee if ee > 0.0 else 0.5
    t = min(1.0, max(0.0, t))
    return (1.0 - t) * ha + t * hb


@njit(cache=True, parallel=True)
def curvature_at_kernel(cell, wall_point, vertices, cells, corner_h, out):
    """out[i] = curvature of ``cell[i]`` interpolated at ``wall_point[i]`` (1/m); 0 if cell < 0."""
    dim = vertices.shape[1]
    for i in prange(cell.shape[0]):
        c = cell[i]
        if c < 0:
            out[i] = 0.0
        elif dim == 3:
            out[i] = interpolate_corner_3d(wall_point[i], vertices[cells[c, 0]], vertices[cells[c, 1]],
                                           vertices[cells[c, 2]], corner_h[c, 0], corner_h[c, 1],
                                           corner_h[c, 2])
        else:
            out[i] = interpolate_corner_2d(wall_point[i], vertices[cells[c, 0]], vertices[cells[c, 1]],
                                           corner_h[c, 0], corner_h[c, 1])


def curvature_at(mesh, cell: np.ndarray, wall_point: np.ndarray) -> np.ndarray:
    """Signed mean curvature (N,) (1/m) of ``mesh`` at points on its cells.

    ``cell`` (N,) int64 and ``wall_point`` (N, dim) as returned by
    ``query.nearest_wall``; entries with cell = -1 get 0.  The value is the
    barycentric interpolation of ``mesh.corner_curvature`` (see module doc for the
    sign and the treatment of creases).
    """
    cell = np.ascontiguousarray(cell, dtype=np.int64)
    out = np.empty(cell.shape[0])
    curvature_at_kernel(cell, np.ascontiguousarray(wall_point, dtype=np.float64),
                        mesh.vertices, mesh.cells, mesh.corner_curvature, out)
    return out
