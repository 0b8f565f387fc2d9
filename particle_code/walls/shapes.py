"""Wall generators, mesh files and merging.

Every generator takes a target edge length ``spacing`` (m) and returns a
watertight-where-closed, consistently oriented ``WallMesh`` whose cell normals
point into the domain (``inward=True``: the particles are inside the box,
cylinder, sphere, circle, rectangle; ``inward=False`` for an obstacle with the
particles outside).  3D shapes are triangle meshes, 2D shapes are polylines
(dim = 2, vertical axis y).  Coincident vertices are welded so that edges and
vertices are shared (one feature each for the pseudonormals and DEM contacts).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .mesh import WallMesh

# Icosahedron with circumradius 1: edge length 4 / sqrt(10 + 2 sqrt 5).
_ICO_EDGE = 4.0 / math.sqrt(10.0 + 2.0 * math.sqrt(5.0))


def _count(length: float, spacing: float, minimum: int = 1) -> int:
    """Number of intervals so that each is at most ``spacing`` (and at least ``minimum``)."""
    if not spacing > 0.0:
        raise ValueError(f"spacing must be > 0 m; got {spacing!r}")
    return max(minimum, int(math.ceil(length / spacing - 1e-9)))


def weld(vertices: np.ndarray, cells: np.ndarray, tol: float | None = None):
    """Merge vertices closer than ``tol`` (default 1e-9 of the bounding-box diagonal).

    Drops cells that collapse (repeated vertex) and unused vertices.  Returns
    (vertices, cells).  Why: generated patches and STL files repeat the
    vertices of shared edges; the topology needs each one once.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    vertices = np.asarray(vertices, dtype=np.float64)
    cells = np.asarray(cells, dtype=np.int64)
    if tol is None:
        diag = float(np.linalg.norm(np.ptp(vertices, axis=0))) if len(vertices) else 1.0
        tol = 1e-9 * max(diag, 1e-300)
    pairs = cKDTree(vertices).query_pairs(tol, output_type="ndarray")
    nv = len(vertices)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(nv, nv))
    _, label = connected_components(graph, directed=False)
    # representative = first vertex of each group, keeps the generator's order
    first = np.full(label.max() + 1 if nv else 0, nv, dtype=np.int64)
    np.minimum.at(first, label, np.arange(nv))
    cells = first[label][cells]
    ok = np.ones(len(cells), dtype=bool)
    for a in range(cells.shape[1]):
        for b in range(a + 1, cells.shape[1]):
            ok &= cells[:, a] != cells[:, b]
    cells = cells[ok]
    used, inverse = np.unique(cells, return_inverse=True)
    return vertices[used], inverse.reshape(cells.shape).astype(np.int64)


def _orient(vertices, cells, desired) -> np.ndarray:
    """Flip triangles whose normal disagrees with ``desired`` (C, 3) directions."""
    a, b, c = (vertices[cells[:, k]] for k in range(3))
    flip = np.einsum("ij,ij->i", np.cross(b - a, c - a), desired) < 0.0
    cells = cells.copy()
    cells[flip, 1], cells[flip, 2] = cells[flip, 2].copy(), cells[flip, 1].copy()
    return cells


def _grid(origin, u, v, nu, nv):
    """Vertices and triangles of the parallelogram origin + s u + t v, normals along u x v."""
    s = np.linspace(0.0, 1.0, nu + 1)
    t = np.linspace(0.0, 1.0, nv + 1)
    ss, tt = np.meshgrid(s, t, indexing="ij")
    pts = origin + ss.reshape(-1, 1) * u + tt.reshape(-1, 1) * v
    idx = np.arange((nu + 1) * (nv + 1)).reshape(nu + 1, nv + 1)
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    # Alternate the diagonal in a checkerboard so the mesh has no preferred direction.
    alt = ((np.arange(nu)[:, None] + np.arange(nv)[None, :]) % 2).ravel().astype(bool)
    t1 = np.where(alt[:, None], np.stack([a, b, d], 1), np.stack([a, b, c], 1))
    t2 = np.where(alt[:, None], np.stack([b, c, d], 1), np.stack([a, c, d], 1))
    return pts, np.concatenate([t1, t2])


def _finish(parts, desired_fn, region: str) -> WallMesh:
    verts, cells, off = [], [], 0
    for p, c in parts:
        verts.append(p)
        cells.append(c + off)
        off += len(p)
    v, c = weld(np.concatenate(verts), np.concatenate(cells))
    centroid = v[c].mean(axis=1)
    c = _orient(v, c, desired_fn(centroid, c))
    return WallMesh(v, c, region_names=[region])


def plane_patch(origin, u, v, spacing: float, region: str = "wall") -> WallMesh:
    """Flat parallelogram origin + s u + t v (s, t in [0, 1]) in 3D, domain on the u x v side.

    origin, u, v: 3-vectors in m; spacing: target edge length (m).
    """
    o, u, v = (np.asarray(x, dtype=np.float64) for x in (origin, u, v))
    n = np.cross(u, v)
    if np.linalg.norm(n) == 0.0:
        raise ValueError("plane_patch: u and v are parallel")
    parts = [_grid(o, u, v, _count(np.linalg.norm(u), spacing), _count(np.linalg.norm(v), spacing))]
    return _finish(parts, lambda x, c: np.broadcast_to(n, x.shape), region)


BOX_FACES = ("x0", "x1", "y0", "y1", "z0", "z1")  # face axis and side (0: lo, 1: hi)


def box(lo, hi, spacing: float, open_top: bool = False, inward: bool = True,
        region: str = "wall", open_faces=()) -> WallMesh:
    """Axis-aligned box [lo, hi] (m) of triangles, normals inward (or outward for an obstacle).

    ``open_top`` leaves out the face z = hi[2] (a tank without roof);
    ``open_faces`` leaves out further faces by name (``BOX_FACES``: "x0" is
    x = lo[0], "z1" is z = hi[2], ...), e.g. the face that another wall (an
    elastic FEM panel) closes, so that the two do not double it.
    """
    unknown = [f for f in open_faces if f not in BOX_FACES]
    if unknown:
        raise ValueError(f"box: unknown face(s) {unknown}; faces are {', '.join(BOX_FACES)}")
    skip = set(open_faces) | ({"z1"} if open_top else set())
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    if lo.shape != (3,) or hi.shape != (3,) or np.any(hi <= lo):
        raise ValueError(f"box: need 3-vectors with lo < hi; got lo={lo.tolist()}, hi={hi.tolist()}")
    size = hi - lo
    parts = []
    for axis in range(3):
        a1, a2 = (axis + 1) % 3, (axis + 2) % 3
        u = np.zeros(3)
        v = np.zeros(3)
        u[a1], v[a2] = size[a1], size[a2]
        for side, value in ((-1, lo[axis]), (1, hi[axis])):
            if f"{'xyz'[axis]}{(side + 1) // 2}" in skip:
                continue
            o = lo.copy()
            o[axis] = value
            parts.append(_grid(o, u, v, _count(size[a1], spacing), _count(size[a2], spacing)))
    sign = 1.0 if inward else -1.0
    center = 0.5 * (lo + hi)

    def desired(x, c):
        # The face a centroid lies on is the axis where it touches the box surface.
        rel = (x - center) / (0.5 * size)
        axis = np.argmax(np.abs(rel), axis=1)
        d = np.zeros_like(x)
        d[np.arange(len(x)), axis] = -np.sign(rel[np.arange(len(x)), axis]) * sign
        return d

    return _finish(parts, desired, region)


def _ring(n, radius, z, offset, center):
    ang = (np.arange(n) + offset) * (2.0 * math.pi / n)
    return np.stack([center[0] + radius * np.cos(ang), center[1] + radius * np.sin(ang),
                     np.full(n, z)], axis=1)


def _disk(rim, radius, z, spacing, center):
    """Triangulated disk whose boundary is the given rim ring (Delaunay of concentric rings)."""
    from scipy.spatial import Delaunay

    m = _count(radius, spacing)
    pts = [np.array([[center[0], center[1], z]])]
    for j in range(1, m):
        rj = radius * j / m
        pts.append(_ring(_count(2.0 * math.pi * rj, spacing, 6), rj, z, 0.5 * (j % 2), center))
    pts.append(rim)
    p = np.concatenate(pts)
    tri = Delaunay(p[:, :2]).simplices.astype(np.int64)
    return p, tri


def cylinder(radius: float, height: float, spacing: float, base: bool = True, roof: bool = False,
             center=(0.0, 0.0), z0: float = 0.0, inward: bool = True,
             region: str = "wall") -> WallMesh:
    """Upright circular cylinder (axis z through ``center``, from z0 to z0 + height), in m.

    Side: rings of max(12, ceil(2 pi R / spacing)) vertices, staggered by half a
    step from ring to ring (near-equilateral triangles, rows sqrt(3)/2 spacing
    apart); ``base`` / ``roof`` close it with flat triangulated disks.  Normals
    inward (the tank) unless ``inward=False``.
    """
    if not (radius > 0.0 and height > 0.0):
        raise ValueError(f"cylinder: need radius > 0 and height > 0; got {radius}, {height}")
    cx, cy = float(center[0]), float(center[1])
    n = _count(2.0 * math.pi * radius, spacing, 12)
    nz = _count(height, spacing * math.sqrt(3.0) / 2.0)
    rings = [_ring(n, radius, z0 + height * k / nz, 0.5 * (k % 2), (cx, cy)) for k in range(nz + 1)]
    pts = np.concatenate(rings)
    tris = []
    for k in range(nz):
        a = k * n + np.arange(n)
        b = (k + 1) * n + np.arange(n)
        a1, b1 = np.roll(a, -1), np.roll(b, -1)
        if k % 2 == 0:   # ring k+1 is shifted +half a step: b_i lies between a_i and a_i+1
            tris += [np.stack([a, a1, b], 1), np.stack([a1, b1, b], 1)]
        else:            # ring k+1 is shifted -half a step: b_i+1 lies between a_i and a_i+1
            tris += [np.stack([a, a1, b1], 1), np.stack([a, b1, b], 1)]
    parts = [(pts, np.concatenate(tris))]
    if base:
        parts.append(_disk(rings[0], radius, z0, spacing, (cx, cy)))
    if roof:
        parts.append(_disk(rings[-1], radius, z0 + height, spacing, (cx, cy)))
    sign = 1.0 if inward else -1.0
    eps = 1e-6 * min(height, radius)

    def desired(x, c):
        d = np.zeros_like(x)
        d[:, 0], d[:, 1] = cx - x[:, 0], cy - x[:, 1]        # side: towards the axis
        bottom = np.abs(x[:, 2] - z0) < eps
        top = np.abs(x[:, 2] - (z0 + height)) < eps
        d[bottom | top, :2] = 0.0
        d[bottom, 2] = 1.0
        d[top, 2] = -1.0
        return sign * d

    return _finish(parts, desired, region)


def sphere(center, radius: float, spacing: float, inward: bool = True, region: str = "wall") -> WallMesh:
    """Geodesic icosphere: each icosahedron face cut into f^2 triangles and projected.

    f = ceil(1.0515 R / spacing) (icosahedron edge / spacing).  Normals inward
    (fluid inside the sphere) unless ``inward=False``.
    """
    if not radius > 0.0:
        raise ValueError(f"sphere: need radius > 0; got {radius}")
    c0 = np.asarray(center, dtype=np.float64)
    phi = (1.0 + math.sqrt(5.0)) / 2.0
    ico_v = np.array([[-1, phi, 0], [1, phi, 0], [-1, -phi, 0], [1, -phi, 0],
                      [0, -1, phi], [0, 1, phi], [0, -1, -phi], [0, 1, -phi],
                      [phi, 0, -1], [phi, 0, 1], [-phi, 0, -1], [-phi, 0, 1]], dtype=np.float64)
    ico_v /= np.linalg.norm(ico_v, axis=1, keepdims=True)
    ico_f = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11],
                      [1, 5, 9], [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8],
                      [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9],
                      [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]])
    f = _count(_ICO_EDGE * radius, spacing)
    ij = [(i, j) for i in range(f + 1) for j in range(f + 1 - i)]
    local = {p: k for k, p in enumerate(ij)}
    tri = []
    for i in range(f):
        for j in range(f - i):
            tri.append((local[(i, j)], local[(i + 1, j)], local[(i, j + 1)]))
            if i + j < f - 1:
                tri.append((local[(i + 1, j)], local[(i + 1, j + 1)], local[(i, j + 1)]))
    tri = np.array(tri, dtype=np.int64)
    w = np.array(ij, dtype=np.float64) / f
    parts = []
    for a, b, c in ico_f:
        p = ico_v[a] + w[:, :1] * (ico_v[b] - ico_v[a]) + w[:, 1:] * (ico_v[c] - ico_v[a])
        p /= np.linalg.norm(p, axis=1, keepdims=True)
        parts.append((c0 + radius * p, tri))
    sign = -1.0 if inward else 1.0
    return _finish(parts, lambda x, c: sign * (x - c0), region)


# ---------------------------------------------------------------------------
# 2D


def polyline(points, spacing: float | None = None, closed: bool = False,
             region: str = "wall") -> WallMesh:
    """2D wall through ``points`` (K, 2) m, each leg cut into pieces <= ``spacing``.

    The domain is on the LEFT of the walking direction (normal = left normal),
    so a counter-clockwise closed polygon has inward normals.
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2:
        raise ValueError(f"polyline: need at least two 2D points; got shape {pts.shape}")
    legs = np.concatenate([pts, pts[:1]]) if closed else pts
    out = [legs[0:1]]
    for a, b in zip(legs[:-1], legs[1:]):
        n = 1 if spacing is None else _count(float(np.linalg.norm(b - a)), spacing)
        t = np.linspace(0.0, 1.0, n + 1)[1:, None]
        out.append(a + t * (b - a))
    v = np.concatenate(out)
    if closed:
        v = v[:-1]
    k = len(v)
    seg = np.stack([np.arange(k), np.arange(1, k + 1)], 1)
    if closed:
        seg[-1, 1] = 0
    else:
        seg = seg[:-1]
    return WallMesh(v, seg, region_names=[region])


def rectangle(lo, hi, spacing: float, open_top: bool = False, inward: bool = True,
              region: str = "wall") -> WallMesh:
    """2D rectangular tank [lo, hi] (m) as a polyline; ``open_top`` leaves out y = hi[1]."""
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    if lo.shape != (2,) or hi.shape != (2,) or np.any(hi <= lo):
        raise ValueError(f"rectangle: need 2-vectors with lo < hi; got lo={lo.tolist()}, hi={hi.tolist()}")
    # counter-clockwise from the top-left corner: left side down, bottom, right side up
    pts = [[lo[0], hi[1]], [lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]]]
    if not inward:
        pts = pts[::-1]
    return polyline(pts, spacing, closed=not open_top, region=region)


def circle(center, radius: float, spacing: float, inward: bool = True, region: str = "wall") -> WallMesh:
    """2D circle of max(12, ceil(2 pi R / spacing)) segments; normals inward unless ``inward=False``."""
    if not radius > 0.0:
        raise ValueError(f"circle: need radius > 0; got {radius}")
    n = _count(2.0 * math.pi * radius, spacing, 12)
    ang = np.arange(n) * (2.0 * math.pi / n)
    if not inward:
        ang = ang[::-1]
    pts = np.stack([center[0] + radius * np.cos(ang), center[1] + radius * np.sin(ang)], 1)
    k = np.arange(n)
    return WallMesh(pts, np.stack([k, (k + 1) % n], 1), region_names=[region])


# ---------------------------------------------------------------------------
# files and merging

_IGNORED_CELLS = {"vertex", "line", "line3"}  # boundary / point markers of surface-mesh files


def from_file(path, flip_normals: bool = False, scale: float = 1.0, region: str = "wall",
              check_orientation: bool = True) -> WallMesh:
    """Triangle surface from any file meshio reads (STL, OBJ, PLY, OFF, VTU, VTK, Gmsh...).

    Coordinates are multiplied by ``scale`` (to m).  Only triangle cells are
    accepted (point and line markers are ignored); quads, polygons or volume
    cells raise ``ValueError`` naming them.  Duplicate vertices (STL) are welded.
    The file's vertex order gives the normals (right-hand rule) and must point
    into the domain; ``flip_normals`` reverses them.  A surface whose
    neighbouring triangles disagree in orientation is refused
    (``check_orientation``), because the signed distance would be wrong there.
    """
    import warnings

    import meshio

    path = Path(path)
    try:
        with warnings.catch_warnings():
            # meshio's binary-STL size probe overflows harmlessly on ASCII files
            warnings.filterwarnings("ignore", "overflow encountered", RuntimeWarning)
            m = meshio.read(path)
    except Exception as err:  # meshio raises many types; say which file and why
        raise ValueError(f"{path}: cannot read as a mesh ({type(err).__name__}: {err})") from None
    tris, bad = [], {}
    for block in m.cells:
        if block.type == "triangle":
            tris.append(np.asarray(block.data, dtype=np.int64))
        elif block.type not in _IGNORED_CELLS:
            bad[block.type] = bad.get(block.type, 0) + len(block.data)
    if bad:
        what = ", ".join(f"{n} {t}" for t, n in bad.items())
        raise ValueError(f"{path}: only triangle cells are supported for walls; the file has {what}. "
                         "Triangulate the surface first (e.g. meshio or your mesher's export options).")
    if not tris:
        raise ValueError(f"{path}: no triangle cells in the file")
    pts = np.asarray(m.points, dtype=np.float64)
    if pts.shape[1] == 2:
        pts = np.concatenate([pts, np.zeros((len(pts), 1))], axis=1)
    v, c = weld(scale * pts[:, :3], np.concatenate(tris))
    if flip_normals:
        c = c[:, [0, 2, 1]]
    mesh = WallMesh(v, c, region_names=[region])
    if check_orientation:
        bad_edges = mesh.misoriented_edges()
        if len(bad_edges):
            raise ValueError(f"{path}: the triangles are not consistently oriented "
                             f"({len(bad_edges)} shared edges walked the same way by both "
                             "neighbours); fix the normals in the file")
    return mesh


def merge(meshes, names: list[str] | None = None) -> WallMesh:
    """One mesh of several; regions with the same name are joined.

    ``names`` (one per mesh) renames each mesh's single region.  Vertices are NOT
    welded across meshes: separate walls that touch stay separate surfaces
    (welding them would make non-manifold edges).
    """
    meshes = list(meshes)
    if not meshes:
        raise ValueError("merge: no meshes")
    dims = {m.dim for m in meshes}
    if len(dims) != 1:
        raise ValueError(f"merge: meshes of different dimensions {sorted(dims)}")
    region_names: list[str] = []
    verts, cells, vel, reg = [], [], [], []
    off = 0
    for k, m in enumerate(meshes):
        local = [names[k]] * len(m.region_names) if names is not None else m.region_names
        mapping = []
        for name in local:
            if name not in region_names:
                region_names.append(name)
            mapping.append(region_names.index(name))
        verts.append(m.vertices)
        vel.append(m.vertex_velocity)
        cells.append(m.cells + off)
        reg.append(np.asarray(mapping, dtype=np.int32)[m.cell_region])
        off += m.n_vertices
    return WallMesh(np.concatenate(verts), np.concatenate(cells), np.concatenate(vel),
                    np.concatenate(reg), region_names, meshes[0].crease_angle)
