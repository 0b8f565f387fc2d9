"""Mesh generators for the structures the cases need, and import of meshio files.

Every generator returns a linear scikit-fem mesh (``MeshHex1``; the quadratic
element is chosen separately, STYLE.md item 9: mesh, element, basis and form are
kept apart) with named boundary regions (``mesh.boundaries``: name -> facet
indices).  Lengths in m; the vertical axis is z.

scikit-fem has no shell elements, so thin walls are solids: use quadratic
elements with at least two element layers through the thickness, and grade the
mesh toward a clamped edge where the shell bending boundary layer sits
(length ``0.78 sqrt(R t)``, Timoshenko & Woinowsky-Krieger 1959, sec. 114).
"""
from __future__ import annotations

import math

import numpy as np
from skfem import MeshHex, MeshTet

# skfem's local hex node order as offsets (dx, dy, dz) in the logical block grid
# (read off MeshHex1.init_tensor); blocks below are built so that their logical
# axes are right-handed, which keeps every element's Jacobian positive.
_HEX_OFFSETS = ((0, 0, 0), (0, 1, 0), (1, 0, 0), (0, 0, 1),
                (1, 1, 0), (0, 1, 1), (1, 0, 1), (1, 1, 1))


def _block(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hexes of a logically structured block ``P`` (n1+1, n2+1, n3+1, 3)."""
    n1, n2, n3 = (s - 1 for s in P.shape[:3])
    idx = np.arange((n1 + 1) * (n2 + 1) * (n3 + 1)).reshape(n1 + 1, n2 + 1, n3 + 1)
    t = np.stack([idx[a:a + n1, b:b + n2, c:c + n3].ravel() for a, b, c in _HEX_OFFSETS])
    return P.reshape(-1, 3), t


def _merge(blocks: list[tuple[np.ndarray, np.ndarray]], scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Glue blocks by merging coincident nodes (to 1e-8 of the structure size)."""
    pts, ts, off = [], [], 0
    for p, t in blocks:
        pts.append(p)
        ts.append(t + off)
        off += len(p)
    p = np.vstack(pts)
    key = np.round(p / (1e-8 * scale)).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    return p[first], inverse.ravel()[np.hstack(ts)]


def _check_positive(p: np.ndarray, t: np.ndarray) -> None:
    # Jacobian sign at the element centre from the three logical edge vectors.
    a = p[t[2]] - p[t[0]]
    b = p[t[1]] - p[t[0]]
    c = p[t[3]] - p[t[0]]
    det = np.einsum("ij,ij->i", np.cross(a, b), c)
    if np.any(det <= 0):
        raise RuntimeError("mesh generator produced an inverted hexahedron")


def graded_coordinates(length: float, coarse: float, fine_start: float | None = None,
                       fine_end: float | None = None, growth: float = 1.25) -> np.ndarray:
    """Node coordinates on [0, length]: element size ``fine_*`` at a graded end,
    growing geometrically by ``growth`` up to ``coarse`` (all in m)."""
    def ramp(fine):
        sizes, h = [], fine
        while h < coarse and sum(sizes) + h <= 0.45 * length:
            sizes.append(h)
            h *= growth
        return sizes

    left = ramp(fine_start) if fine_start else []
    right = ramp(fine_end) if fine_end else []
    middle = length - sum(left) - sum(right)
    n_mid = max(1, math.ceil(middle / coarse - 1e-9))
    sizes = np.array(left + [middle / n_mid] * n_mid + right[::-1])
    return np.concatenate([[0.0], np.cumsum(sizes)]) * (length / sizes.sum())


def box(lengths, divisions, names: dict[str, tuple[int, float]] | None = None) -> MeshHex:
    """Box [0, Lx] x [0, Ly] x [0, Lz] of (nx, ny, nz) hexes.

    Regions: ``x0, x1, y0, y1, z0, z1`` (the six faces) plus ``names``, aliases
    mapping a name to (axis, coordinate) of a face.
    """
    L = [float(v) for v in lengths]
    x, y, z = (np.linspace(0, L[k], int(divisions[k]) + 1) for k in range(3))
    m = MeshHex.init_tensor(x, y, z)
    regions = {}
    for k, ax in enumerate("xyz"):
        regions[f"{ax}0"] = (k, 0.0)
        regions[f"{ax}1"] = (k, L[k])
    regions.update(names or {})
    tol = 1e-9 * max(L)
    return m.with_boundaries({
        name: (lambda xs, k=k, c=c: np.abs(xs[k] - c) < tol) for name, (k, c) in regions.items()})


def cantilever(length: float, width: float, height: float, divisions) -> MeshHex:
    """Box beam along x, clamped end at x = 0. Regions: ``root`` (x = 0),
    ``tip`` (x = L), ``top``/``bottom`` (z), ``front``/``back`` (y) and the box faces."""
    return box((length, width, height), divisions, {
        "root": (0, 0.0), "tip": (0, length), "front": (1, 0.0), "back": (1, width),
        "bottom": (2, 0.0), "top": (2, height)})


def plate(length: float, width: float, thickness: float, divisions) -> MeshHex:
    """Flat plate / wall panel [0, L] x [0, W] x [0, t] (thickness along z).
    Regions: ``bottom`` (z = 0), ``top`` (z = t), ``edge_x0``, ``edge_x1``,
    ``edge_y0``, ``edge_y1``, ``edges`` (all four edge faces: support it
    ``fix = "xyz"`` for a panel clamped along its edges), ``wetted`` (= ``top``,
    the face a liquid above the panel wets) and the box faces."""
    mesh = box((length, width, thickness), divisions, {
        "bottom": (2, 0.0), "top": (2, thickness), "edge_x0": (0, 0.0), "edge_x1": (0, length),
        "edge_y0": (1, 0.0), "edge_y1": (1, width)})
    b = dict(mesh.boundaries)
    b["edges"] = np.unique(np.concatenate([b[k] for k in ("edge_x0", "edge_x1", "edge_y0", "edge_y1")]))
    b["wetted"] = b["top"]
    return _set_boundaries(mesh, b)


def _disc_quarter(radius: float, m: int, nr: int, z: np.ndarray, core: float = 0.5) -> list:
    """O-grid of the quarter disc r <= radius, 0 <= theta <= 90 deg, extruded over z.

    A square core [0, core R]^2 (m x m) and two blocks that blend its outer edges
    straight into the arc; the arc has 2m intervals, uniform in theta.
    """
    s = core * radius
    u = np.linspace(0, 1, m + 1)
    w = np.linspace(0, 1, nr + 1)
    Z = z[None, None, :]
    X, Y = np.meshgrid(s * u, s * u, indexing="ij")
    blocks = [np.stack(np.broadcast_arrays(X[..., None], Y[..., None], Z), axis=-1)]
    th = 0.25 * math.pi * u
    # block A: square edge x = s (param j) -> arc 0..45 deg; axes (radial k, j)
    sq = np.stack([np.full_like(u, s), s * u], -1)
    arc = radius * np.stack([np.cos(th), np.sin(th)], -1)
    xy = (1 - w)[:, None, None] * sq[None] + w[:, None, None] * arc[None]
    blocks.append(np.stack(np.broadcast_arrays(xy[..., 0:1], xy[..., 1:2], Z), axis=-1))
    # block B: square edge y = s (param i) -> arc 90..45 deg; axes (i, radial k)
    sq = np.stack([s * u, np.full_like(u, s)], -1)
    arc = radius * np.stack([np.cos(0.5 * math.pi - th), np.sin(0.5 * math.pi - th)], -1)
    xy = (1 - w)[None, :, None] * sq[:, None] + w[None, :, None] * arc[:, None]
    blocks.append(np.stack(np.broadcast_arrays(xy[..., 0:1], xy[..., 1:2], Z), axis=-1))
    return [_block(b) for b in blocks]


def _annulus_quarter(r: np.ndarray, ntheta: int, z: np.ndarray) -> tuple:
    """Polar block r x theta (0..90 deg, ``ntheta`` intervals) x z."""
    th = np.linspace(0, 0.5 * math.pi, ntheta + 1)
    R, T, Z = np.meshgrid(r, th, z, indexing="ij")
    return _block(np.stack([R * np.cos(T), R * np.sin(T), Z], -1))


def cylindrical_tank(radius: float, height: float, wall_thickness: float,
                     base_thickness: float = 0.0, roof_thickness: float = 0.0,
                     sector: str = "quarter", element_size: float | None = None,
                     circumferential: int = 16, layers: int = 2,
                     elements_per_bending_length: int = 4, plate_layers: int = 2,
                     growth: float = 1.25) -> MeshHex:
    """Upright cylindrical tank: wall, optional base plate and optional fixed roof.

    ``radius`` is the inner radius R of the wall (m), the wall occupies
    R <= r <= R + t, 0 <= z <= height; a base plate (``base_thickness`` > 0) fills
    r <= R + t, -t_b <= z <= 0; a roof (``roof_thickness`` > 0) fills
    r <= R + t, H <= z <= H + t_r.  ``sector`` "quarter" (0..90 deg, symmetry
    planes x = 0 and y = 0), "half" (0..180 deg, plane y = 0) or "full".
    ``circumferential`` intervals per 90 deg (even), ``layers`` through the
    wall thickness.  Axial spacing: ``element_size`` away from the ends, graded
    geometrically down to L_b / ``elements_per_bending_length`` at the base (and
    at the roof), L_b = 0.78 sqrt(R t) (Timoshenko & Woinowsky-Krieger 1959).

    Regions: ``base`` (bottom face: plate underside, or the wall foot), ``wall_foot``
    (z = 0 ring under the wall when there is no base plate), ``wall_inner``,
    ``wall_outer``, ``wall_top`` (open roof), ``base_top`` (wetted top of the
    base plate, r < R), ``roof_bottom``, ``roof_top``, ``wetted`` (``wall_inner`` +
    ``base_top`` + ``roof_bottom``), ``symmetry_x`` (x = 0), ``symmetry_y`` (y = 0).
    """
    if circumferential % 2 or circumferential < 2:
        raise ValueError("circumferential intervals per 90 deg must be even and >= 2")
    if layers < 1:
        raise ValueError("layers through the wall must be >= 1")
    R, t, H = float(radius), float(wall_thickness), float(height)
    Lb = 0.78 * math.sqrt(R * t)
    fine = Lb / elements_per_bending_length
    h = element_size or 4 * fine
    zw = graded_coordinates(H, max(h, fine), fine, fine if roof_thickness > 0 else None, growth)
    rw = np.linspace(R, R + t, layers + 1)
    m = circumferential // 2
    # radial O-grid intervals from the core to r = R: about as fine as the arc spacing
    nr = max(1, round(0.5 * R / (0.5 * math.pi * R / circumferential)))
    blocks = [_annulus_quarter(rw, circumferential, zw)]
    for zt, thick in ((np.array([0.0]), base_thickness), (np.array([H]), roof_thickness)):
        if thick <= 0:
            continue
        sign = -1.0 if zt[0] == 0.0 else 1.0
        zz = np.sort(zt[0] + sign * np.linspace(0, thick, plate_layers + 1))
        blocks += _disc_quarter(R, m, nr, zz)
        blocks.append(_annulus_quarter(rw, circumferential, zz))
    p, tt = _merge(blocks, R + t + H)
    copies = {"quarter": 1, "half": 2, "full": 4}[sector]
    if copies > 1:
        rot = [(np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]]))
               for a in 0.5 * math.pi * np.arange(copies)]
        p, tt = _merge([(p @ Q.T, tt) for Q in rot], R + t + H)
    _check_positive(p, tt)
    mesh = MeshHex(p.T.copy(), tt.astype(np.int64))
    tol = 1e-6 * t
    zb = -base_thickness if base_thickness > 0 else 0.0
    ztop = H + roof_thickness

    def r_of(x):
        return np.sqrt(x[0] ** 2 + x[1] ** 2)

    regions = {
        "base": lambda x: np.abs(x[2] - zb) < tol,
        "wall_inner": lambda x: (np.abs(r_of(x) - R) < 1e-3 * t) & (x[2] > -tol) & (x[2] < H + tol),
        "wall_outer": lambda x: np.abs(r_of(x) - (R + t)) < 1e-3 * t,
        "base_top": lambda x: (np.abs(x[2]) < tol) & (r_of(x) < R) if base_thickness > 0
        else np.zeros(x.shape[1], bool),
        "roof_bottom": lambda x: (np.abs(x[2] - H) < tol) & (r_of(x) < R) if roof_thickness > 0
        else np.zeros(x.shape[1], bool),
        "roof_top": lambda x: np.abs(x[2] - ztop) < tol if roof_thickness > 0
        else np.zeros(x.shape[1], bool),
        "wall_top": lambda x: np.abs(x[2] - H) < tol if roof_thickness <= 0
        else np.zeros(x.shape[1], bool),
    }
    if sector in ("quarter",):
        regions["symmetry_x"] = lambda x: np.abs(x[0]) < tol
    if sector in ("quarter", "half"):
        regions["symmetry_y"] = lambda x: np.abs(x[1]) < tol
    mesh = mesh.with_boundaries(regions)
    b = dict(mesh.boundaries)
    # the chord facets of the inner wall lie inside radius R: select them by their nodes
    b["wall_inner"] = _facets_with_nodes_on(mesh, lambda x: (np.abs(r_of(x) - R) < 1e-9 * R)
                                            & (x[2] > -tol) & (x[2] < H + tol))
    b["wall_outer"] = _facets_with_nodes_on(mesh, lambda x: np.abs(r_of(x) - (R + t)) < 1e-9 * R)
    if base_thickness <= 0:
        b["wall_foot"] = b["base"]
    b["wetted"] = np.unique(np.concatenate([b["wall_inner"], b["base_top"], b["roof_bottom"]]))
    return _set_boundaries(mesh, b)


def _facets_with_nodes_on(mesh, predicate) -> np.ndarray:
    """Boundary facets all of whose corner nodes satisfy ``predicate``."""
    on = predicate(mesh.p)
    bf = mesh.boundary_facets()
    return bf[np.all(on[mesh.facets[:, bf]], axis=0)]


def _set_boundaries(mesh, boundaries: dict):
    return mesh.with_boundaries({k: np.asarray(v, dtype=np.int64) for k, v in boundaries.items()})


def from_file(path: str, regions: list[dict] | None = None):
    """Import a tetra or hexa mesh that meshio reads (Gmsh .msh, .vtu, ...).

    Named facet groups in the file (Gmsh physical surfaces) become regions;
    ``regions`` adds plane regions: dicts with ``name``, ``axis`` ("x", "y", "z"),
    ``value`` (m) and ``tolerance`` (m), selecting the boundary facets whose
    nodes all lie on that plane.
    """
    import meshio
    from skfem.io.meshio import from_meshio

    m = meshio.read(path)
    kinds = {c.type for c in m.cells}
    if not kinds & {"tetra", "hexahedron", "tetra10", "hexahedron27"}:
        raise ValueError(f"{path}: no tetra or hexahedron cells (found {', '.join(sorted(kinds))})")
    mesh = from_meshio(m)
    if not isinstance(mesh, (MeshHex, MeshTet)) and mesh.dim() != 3:
        raise ValueError(f"{path}: not a 3D solid mesh")
    return add_plane_regions(mesh, regions or [])


def add_plane_regions(mesh, regions: list[dict]):
    b = dict(mesh.boundaries or {})
    for r in regions:
        k = "xyz".index(r["axis"])
        b[r["name"]] = _facets_with_nodes_on(
            mesh, lambda x, k=k, r=r: np.abs(x[k] - r["value"]) <= r["tolerance"])
    return _set_boundaries(mesh, b)
