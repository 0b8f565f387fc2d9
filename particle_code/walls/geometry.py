"""Geometric primitives of the wall mesh: closest points, normals, pseudonormals.

Two families live here:

- numba kernels (``@njit(cache=True)``) for the closest point of a point on a
  triangle or a segment, usable inside other kernels.  The ``*_xyz`` / ``*_xy``
  scalar forms allocate nothing and are the ones to call in hot loops; the
  array forms are for tests and glue.
- vectorised numpy functions for the derived geometry of a whole mesh (cell
  normals and areas, angle-weighted vertex pseudonormals, edge pseudonormals),
  called once per wall update by ``WallMesh.move_to``.

Feature codes (what part of a cell the closest point lies on):

- triangle: 0 face interior, 1/2/3 edges ab/bc/ca, 4/5/6 vertices a/b/c;
- segment:  0 interior, 1/2 end points a/b.

Units: whatever the coordinates are in (m).
"""
from __future__ import annotations

import numpy as np
from numba import njit

# Feature codes, named for readers of the kernels.
FACE = 0
EDGE_AB, EDGE_BC, EDGE_CA = 1, 2, 3
VERTEX_A, VERTEX_B, VERTEX_C = 4, 5, 6
SEG_INTERIOR, SEG_A, SEG_B = 0, 1, 2


@njit(cache=True)
def closest_point_on_triangle_xyz(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """Closest point of triangle abc to p (Ericson 2005, Real-Time Collision Detection, 5.1.5).

    Voronoi-region walk: vertex regions, then edge regions, then the face.
    Returns ``(qx, qy, qz, u, v, w, code)`` with q = u a + v b + w c (barycentric,
    u + v + w = 1) and the feature code (0 face, 1/2/3 edges ab/bc/ca, 4/5/6
    vertices a/b/c).  Degenerate (zero-area) triangles fall back to the nearest
    of their three edges.
    """
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        return ax, ay, az, 1.0, 0.0, 0.0, 4
    bpx, bpy, bpz = px - bx, py - by, pz - bz
    d3 = abx * bpx + aby * bpy + abz * bpz
    d4 = acx * bpx + acy * bpy + acz * bpz
    if d3 >= 0.0 and d4 <= d3:
        return bx, by, bz, 0.0, 1.0, 0.0, 5
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        t = d1 / (d1 - d3)
        return ax + t * abx, ay + t * aby, az + t * abz, 1.0 - t, t, 0.0, 1
    cpx, cpy, cpz = px - cx, py - cy, pz - cz
    d5 = abx * cpx + aby * cpy + abz * cpz
    d6 = acx * cpx + acy * cpy + acz * cpz
    if d6 >= 0.0 and d5 <= d6:
        return cx, cy, cz, 0.0, 0.0, 1.0, 6
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        t = d2 / (d2 - d6)
        return ax + t * acx, ay + t * acy, az + t * acz, 1.0 - t, 0.0, t, 3
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        t = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return (bx + t * (cx - bx), by + t * (cy - by), bz + t * (cz - bz),
                0.0, 1.0 - t, t, 2)
    s = va + vb + vc
    if s <= 0.0:
        # Zero-area triangle: the face has no interior, take the nearest edge.
        return _nearest_edge_of_degenerate(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz)
    v = vb / s
    w = vc / s
    return (ax + abx * v + acx * w, ay + aby * v + acy * w, az + abz * v + acz * w,
            1.0 - v - w, v, w, 0)


@njit(cache=True)
def _segment_t(px, py, pz, ax, ay, az, bx, by, bz):
    ex, ey, ez = bx - ax, by - ay, bz - az
    ee = ex * ex + ey * ey + ez * ez
    if ee <= 0.0:
        return 0.0
    t = ((px - ax) * ex + (py - ay) * ey + (pz - az) * ez) / ee
    return min(1.0, max(0.0, t))


@njit(cache=True)
def _nearest_edge_of_degenerate(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz):
    best = np.inf
    qx = qy = qz = u = v = w = 0.0
    code = 1
    for e in range(3):
        if e == 0:
            t = _segment_t(px, py, pz, ax, ay, az, bx, by, bz)
            x, y, z = ax + t * (bx - ax), ay + t * (by - ay), az + t * (bz - az)
            uu, vv, ww = 1.0 - t, t, 0.0
        elif e == 1:
            t = _segment_t(px, py, pz, bx, by, bz, cx, cy, cz)
            x, y, z = bx + t * (cx - bx), by + t * (cy - by), bz + t * (cz - bz)
            uu, vv, ww = 0.0, 1.0 - t, t
        else:
            t = _segment_t(px, py, pz, cx, cy, cz, ax, ay, az)
            x, y, z = cx + t * (ax - cx), cy + t * (ay - cy), cz + t * (az - cz)
            uu, vv, ww = t, 0.0, 1.0 - t
        d = (px - x) ** 2 + (py - y) ** 2 + (pz - z) ** 2
        if d < best:
            best = d
            qx, qy, qz, u, v, w, code = x, y, z, uu, vv, ww, e + 1
    return qx, qy, qz, u, v, w, code


@njit(cache=True)
def closest_point_on_triangle(p, a, b, c):
    """Array form of ``closest_point_on_triangle_xyz``: returns (q (3,), code)."""
    qx, qy, qz, u, v, w, code = closest_point_on_triangle_xyz(
        p[0], p[1], p[2], a[0], a[1], a[2], b[0], b[1], b[2], c[0], c[1], c[2])
    q = np.empty(3)
    q[0], q[1], q[2] = qx, qy, qz
    return q, code


@njit(cache=True)
def closest_point_on_segment_xy(px, py, ax, ay, bx, by):
    """Closest point of segment ab to p in 2D (Ericson 2005, 5.1.2).

    q = a + t (b - a), t = clamp((p - a).(b - a) / |b - a|^2, 0, 1).
    Returns ``(qx, qy, t, code)``: code 0 interior, 1 end point a (t = 0),
    2 end point b (t = 1).
    """
    ex, ey = bx - ax, by - ay
    ee = ex * ex + ey * ey
    t = ((px - ax) * ex + (py - ay) * ey) / ee if ee > 0.0 else 0.0
    if t <= 0.0:
        return ax, ay, 0.0, 1
    if t >= 1.0:
        return bx, by, 1.0, 2
    return ax + t * ex, ay + t * ey, t, 0


@njit(cache=True)
def closest_point_on_segment(p, a, b):
    """Closest point of segment ab to p, any dimension: returns (q, code).

    code 0 interior, 1 end point a, 2 end point b (Ericson 2005, 5.1.2).
    """
    e = b - a
    ee = np.dot(e, e)
    t = np.dot(p - a, e) / ee if ee > 0.0 else 0.0
    if t <= 0.0:
        return a.copy(), 1
    if t >= 1.0:
        return b.copy(), 2
    return a + t * e, 0


# ---------------------------------------------------------------------------
# Derived geometry of a whole mesh (numpy, vectorised).


def _normalise(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=1, keepdims=True)
    # A zero vector stays zero (an isolated vertex, a degenerate cell) instead of NaN.
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0.0)


def _scatter_add(index: np.ndarray, values: np.ndarray, n: int) -> np.ndarray:
    """out[index[k]] += values[k] for (K, dim) values; bincount is far faster than add.at."""
    out = np.empty((n, values.shape[1]))
    for d in range(values.shape[1]):
        out[:, d] = np.bincount(index, weights=values[:, d], minlength=n)
    return out


def cell_normals_and_areas(vertices: np.ndarray, cells: np.ndarray):
    """Unit normals and areas of the cells.

    3D triangle (a, b, c): n = (b - a) x (c - a) / |...|, area = |...| / 2 (m^2);
    the normal follows the right-hand rule on the vertex order and is the side
    of the domain (where particles live).
    2D segment (a, b): n = (-t_y, t_x), the left normal of t = b - a; area is the
    length (m).  So a counter-clockwise polygon has inward normals.
    """
    if vertices.shape[1] == 3:
        a, b, c = (vertices[cells[:, k]] for k in range(3))
        cr = np.cross(b - a, c - a)
        twice = np.linalg.norm(cr, axis=1)
        return _normalise(cr), 0.5 * twice
    t = vertices[cells[:, 1]] - vertices[cells[:, 0]]
    length = np.linalg.norm(t, axis=1)
    return _normalise(np.stack([-t[:, 1], t[:, 0]], axis=1)), length


def corner_angles(vertices: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Interior angles (C, 3) of each triangle at its corners a, b, c (rad)."""
    out = np.empty(cells.shape, dtype=np.float64)
    for k in range(3):
        p = vertices[cells[:, k]]
        e1 = vertices[cells[:, (k + 1) % 3]] - p
        e2 = vertices[cells[:, (k + 2) % 3]] - p
        # atan2(|e1 x e2|, e1.e2) is accurate for angles near 0 and pi, arccos is not.
        out[:, k] = np.arctan2(np.linalg.norm(np.cross(e1, e2), axis=1),
                               np.einsum("ij,ij->i", e1, e2))
    return out


def vertex_pseudonormals(vertices, cells, cell_normal) -> np.ndarray:
    """Angle-weighted vertex pseudonormals (Baerentzen & Aanaes 2005, IEEE TVCG 11:243, eq. 4).

    3D: n_v = sum_c alpha_c n_c / |...|, alpha_c the angle of cell c at v.
    2D: both segments meeting at a vertex subtend pi, so n_v = (n_1 + n_2)/|...|.
    With this normal, sign((p - q).n) is the correct inside/outside sign when the
    closest point q of a closed mesh is the vertex itself (B&A theorem 1).
    """
    nv = vertices.shape[0]
    if vertices.shape[1] == 3:
        w = corner_angles(vertices, cells)
        acc = sum(_scatter_add(cells[:, k], w[:, k:k + 1] * cell_normal, nv) for k in range(3))
    else:
        acc = _scatter_add(cells[:, 0], cell_normal, nv) + _scatter_add(cells[:, 1], cell_normal, nv)
    return _normalise(acc)


@njit(cache=True)
def _group_normals(cells, cell_normal, weight, start, members, crease_cos, out):
    nc, nv = cells.shape
    dim = cell_normal.shape[1]
    for c in range(nc):
        for a in range(nv):
            v = cells[c, a]
            acc = np.zeros(dim)
            for k in range(start[v], start[v + 1]):
                c2 = members[k] // nv
                dot = 0.0
                for d in range(dim):
                    dot += cell_normal[c2, d] * cell_normal[c, d]
                if dot < crease_cos:
                    continue
                w = weight[c2, members[k] % nv]
                for d in range(dim):
                    acc[d] += w * cell_normal[c2, d]
            s = 0.0
            for d in range(dim):
                s += acc[d] * acc[d]
            s = 1.0 / np.sqrt(s)
            for d in range(dim):
                out[c, a, d] = acc[d] * s


def smoothing_group_normals(vertices, cells, cell_normal, crease_angle: float) -> np.ndarray:
    """(C, nv, dim) unit normal at each corner of each cell, from the cell's smoothing group at the vertex.

    The angle-weighted pseudonormal (3D; plain mean in 2D) of the cells around the
    vertex whose normals lie within ``crease_angle`` (rad) of the cell's own: at a
    smooth vertex the vertex pseudonormal, at a crease (a tank's floor-wall edge)
    the normal of the cell's own side of it -- the side wall's radial normal at the
    bottom ring, not its facet normal.
    """
    nc, nv = cells.shape
    weight = corner_angles(vertices, cells) if vertices.shape[1] == 3 else np.ones((nc, nv))
    flat = cells.ravel()
    members = np.argsort(flat, kind="stable")           # entries c * nv + a, grouped by vertex
    start = np.searchsorted(flat[members], np.arange(vertices.shape[0] + 1))
    out = np.empty((nc, nv, cell_normal.shape[1]))
    _group_normals(cells, np.ascontiguousarray(cell_normal), np.ascontiguousarray(weight), start, members,
                   float(np.cos(crease_angle)), out)
    return out


def face_groups(joints, cell_normal, crease_angle: float) -> np.ndarray:
    """(C,) int64 label of each cell's face group: the cells joined to it across shared
    ``joints`` (C, k) -- the cells' edge ids in 3D (``cell_edges``), their vertices in 2D --
    whose normals differ by less than ``crease_angle`` (rad).

    A tank's faceted cylindrical wall is one group and its floor another: the wall bends by
    the facet angle at every edge, never by the crease angle, however far it turns in all.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    nc, k = joints.shape
    joint = joints.ravel()
    owner = np.repeat(np.arange(nc), k)
    order = np.argsort(joint, kind="stable")
    joint, owner = joint[order], owner[order]
    # each cell with the next one on the same joint (two on a manifold edge)
    same = joint[1:] == joint[:-1]
    left, right = owner[:-1][same], owner[1:][same]
    smooth = np.einsum("ij,ij->i", cell_normal[left], cell_normal[right]) > np.cos(crease_angle)
    graph = coo_matrix((np.ones(int(smooth.sum())), (left[smooth], right[smooth])), shape=(nc, nc))
    return connected_components(graph, directed=False)[1].astype(np.int64)


def edge_pseudonormals(cell_edges, cell_normal, n_edges) -> np.ndarray:
    """Edge pseudonormals (Baerentzen & Aanaes 2005): n_e = (n_1 + n_2)/|n_1 + n_2|.

    The sum runs over every cell having the edge (one on an open boundary, two on
    a manifold edge, more on a non-manifold one).  3D only; in 2D the cells are
    the edges and their normals serve.
    """
    if cell_edges.shape[1] == 0:
        return np.zeros((0, cell_normal.shape[1]))
    idx = cell_edges.ravel()
    vals = np.repeat(cell_normal, cell_edges.shape[1], axis=0)
    return _normalise(_scatter_add(idx, vals, n_edges))


def unique_edges(cells: np.ndarray):
    """Unique undirected edges (E, 2) (sorted pairs) and cell_edges (C, 3).

    cell_edges[c, k] is the edge from corner k to corner k+1 (ab, bc, ca), so the
    triangle feature code 1 + k maps to edge cell_edges[c, k].
    """
    c = cells.shape[0]
    pairs = np.stack([cells, np.roll(cells, -1, axis=1)], axis=2).reshape(-1, 2)
    pairs = np.sort(pairs, axis=1)
    edges, inverse = np.unique(pairs, axis=0, return_inverse=True)
    return edges.astype(np.int64), inverse.reshape(c, 3).astype(np.int64)


def edge_cell_count(cell_edges: np.ndarray, n_edges: int) -> np.ndarray:
    """Number of cells sharing each edge (1 open boundary, 2 manifold, >2 non-manifold)."""
    return np.bincount(cell_edges.ravel(), minlength=n_edges).astype(np.int64)


def misoriented_edges(cells: np.ndarray, cell_edges: np.ndarray, n_edges: int) -> np.ndarray:
    """Indices of manifold edges traversed in the same direction by both their cells.

    A consistently oriented surface walks every shared edge once each way; an edge
    walked twice the same way means the normals flip across it, which breaks the
    pseudonormal sign test.
    """
    if cells.shape[1] != 3 or cells.shape[0] == 0:
        return np.zeros(0, dtype=np.int64)
    forward = (cells < np.roll(cells, -1, axis=1)).astype(np.int64).ravel()
    idx = cell_edges.ravel()
    n_fwd = np.bincount(idx, weights=forward, minlength=n_edges)
    n_all = np.bincount(idx, minlength=n_edges)
    return np.nonzero((n_all == 2) & (n_fwd != 1))[0]
