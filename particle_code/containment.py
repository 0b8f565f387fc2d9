"""Geometry checked before a run: the fluid, the grains and the probe points must lie inside the walls.

A case whose fluid region reaches past its container (a region to x = 0.6 in a
box that ends at x = 0.2) used to run to "ok" with the particles outside falling
away.  The containers a case declares are known from its parameters alone:

- ``[[effects.particle_walls.regions]]`` of shape ``"container"`` (the inner box
  [min, max]; no upper bound with ``open_top``) and ``"cylinder"`` (upright, inner
  radius and height from ``base_center``);
- ``[[walls]]`` of shape ``"box"`` / ``"rectangle"`` / ``"cylinder"`` / ``"sphere"`` /
  ``"circle"`` with ``domain = "inside"`` (a box with ``open_top`` has no upper
  bound; a cylinder without ``roof`` neither).

A point (a sphere: the whole ball) is inside the walls when it is inside at least one container (a particle
wall ``block`` or an ``outside`` wall is an obstacle in it, not a container).
When the walls hold a shape these parameters do not describe -- a ``file``, an obstacle
(``domain = "outside"``) -- the points are also tested against the wall surface itself
(``watch.WallParity``: ray parity over the merged wall mesh; a probe point within 1e-9 m of
a wall, a gauge's foot on the floor, counts as inside).  The ``fem_interface`` wall comes
from the FEM program at run time: a case with one is not checked here (the run's watch
counts what leaks).  Points are the fluid's initial lattice
(``sph.setup.region_points``; a region that holds none is refused too), the
``[[granular.spheres]]`` (each with its radius: a sphere cutting a wall is refused too), the
corners of the ``[[granular.lattice]]`` boxes, the corners of blocks and the member spheres of
clumps where the orientation puts them (a clump given by its overall size: its reference
point), and the points of the ``pressure`` and ``water_height``
probes; on a periodic axis a point is taken modulo the period.  Tolerance: 1e-9 m.  Wall
files whose normals point away from the fluid are refused (``_check_normals``).
"""
from __future__ import annotations

import numpy as np

from scene.schema import CaseError

TOL = 1e-9   # m


def containers(case: dict) -> list | None:
    """Functions x (N, dim) -> inside mask for every container of the case; None if one is unknown."""
    out = []
    for w in case.get("walls") or []:
        shape = w["shape"]
        if shape in ("file", "fem_interface"):
            return None
        if w.get("domain", "inside") != "inside":
            continue
        if shape in ("box", "rectangle"):
            out.append(_box(np.asarray(w["lo"], float), np.asarray(w["hi"], float), w["open_top"]))
        elif shape == "cylinder":
            base = np.array([*w["center"], w["bottom"]], float)
            out.append(_cylinder(base, w["radius"], w["height"], not w["roof"]))
        elif shape in ("sphere", "circle"):
            out.append(_ball(np.asarray(w["center"], float), w["radius"]))
    return out + particle_wall_containers(case)


def particle_wall_containers(case: dict) -> list:
    """The containers among the particle walls' regions (``[[effects.particle_walls.regions]]``)."""
    dim = case["case"]["dimension"]
    out = []
    pw = case.get("effects", {}).get("particle_walls")
    for reg in (pw or {}).get("regions", []):
        if reg["shape"] == "container":
            out.append(_box(np.asarray(reg["min"], float), np.asarray(reg["max"], float), reg["open_top"]))
        elif reg["shape"] == "cylinder" and dim == 3:
            out.append(_cylinder(np.asarray(reg["base_center"], float), reg["radius"], reg["height"],
                                 reg["open_top"]))
    return out


# Each container is called as (x (N, dim) m, margin (N,) m) -> mask of the balls of radius
# margin around x that lie wholly inside it (margin 0: the points).  Classes, not closures, so
# that a run's watch (which holds them) goes into a checkpoint.

class _box:
    def __init__(self, lo, hi, open_top):
        self.lo = lo
        self.top = np.where(np.arange(len(hi)) == len(hi) - 1, np.inf if open_top else hi[-1], hi)

    def __call__(self, x, margin):
        m = margin[:, None]
        return np.all((x - m >= self.lo - TOL) & (x + m <= self.top + TOL), axis=1)


class _cylinder:
    def __init__(self, base, radius, height, open_top):
        self.base, self.radius, self.height, self.open_top = base, radius, height, open_top

    def __call__(self, x, margin):
        rho = np.hypot(x[:, 0] - self.base[0], x[:, 1] - self.base[1])
        z = x[:, 2] - self.base[2]
        return ((rho + margin <= self.radius + TOL) & (z - margin >= -TOL)
                & ((z + margin <= self.height + TOL) | self.open_top))


class _ball:
    def __init__(self, center, radius):
        self.center, self.radius = center, radius

    def __call__(self, x, margin):
        return np.sqrt(np.sum((x - self.center) ** 2, axis=1)) + margin <= self.radius + TOL


def wrapped(x, period) -> np.ndarray:
    """The points x (N, dim) m (a copy) taken modulo the period on each periodic axis (period > 0)."""
    x = np.array(x, float, ndmin=2)
    for k, p in enumerate(period):
        if p > 0:
            x[:, k] = np.mod(x[:, k], p)
    return x


def outside(x, tests, period, margin=0.0):
    """Mask of the points x (N, dim) m (balls of radius ``margin``) inside none of the containers ``tests``."""
    x = wrapped(x, period)
    margin = np.broadcast_to(np.asarray(margin, float), (len(x),))
    inside = np.zeros(len(x), bool)
    for test in tests:
        inside |= test(x, margin)
    return ~inside


def wall_mesh(case: dict):
    """The case's walls as one mesh, when they hold a shape the containers above do not know (a
    file, an obstacle) and none comes from the FEM program at run time; else None."""
    walls = case.get("walls") or []
    if not walls or any(w["shape"] == "fem_interface" for w in walls):
        return None
    if not any(w["shape"] == "file" or w.get("domain", "inside") == "outside" for w in walls):
        return None
    from .walls.schema import build_walls

    return build_walls(case)


def _points(case: dict):
    """(key, points (N, dim) m, margin (N,) m, what the points are) of everything that must lie inside."""
    dim = case["case"]["dimension"]
    fluid = case.get("fluid")
    if fluid is not None:
        from .sph.setup import region_points

        for i, reg in enumerate(fluid["regions"]):
            pts = region_points(reg, dim, fluid["spacing"])
            yield (f"fluid.regions[{i}]", pts, 0.0,
                   lambda out, pts=pts: f"{int(out.sum())} of its {len(pts)} particles lie outside the walls (the "
                   f"first at {np.round(pts[out][0], 6).tolist()} m); move the region inside the container or "
                   "enlarge the container")
    grains = case.get("granular") or {}
    for i, sphere in enumerate(grains.get("spheres", [])):
        yield (f"granular.spheres[{i}].position", np.array([sphere["position"]], float), sphere["radius"],
               lambda out, s=sphere: f"the sphere of radius {s['radius']} m at {list(s['position'])} m is not "
               "wholly inside the walls (it lies outside, cuts a wall or sits in an obstacle)")
    for i, box in enumerate(grains.get("lattice", [])):
        corners = np.array([[(box["box_max"] if (c >> k) & 1 else box["box_min"])[k] for k in range(3)]
                            for c in range(8)], float)
        yield (f"granular.lattice[{i}]", corners, 0.0,
               lambda out, b=box: f"the box {list(b['box_min'])} .. {list(b['box_max'])} m reaches outside the walls")
    for kind in ("clumps", "blocks"):
        for i, body in enumerate(grains.get(kind, [])):
            pts, margin = _body_points(body)
            yield (f"granular.{kind}[{i}]", pts, margin,
                   lambda out, pts=pts: f"{int(out.sum())} of its {len(pts)} corners or member spheres are not wholly "
                   f"inside the walls (the first at {np.round(pts[out][0], 6).tolist()} m)")
    for i, probe in enumerate(case.get("probes") or []):
        if probe["kind"] in ("pressure", "water_height") and probe.get("point") is not None:
            yield (f"probes[{i}].point", np.array([probe["point"]], float), 0.0,
                   lambda out, p=probe: f"{list(p['point'])} m lies outside the walls (or inside an obstacle); "
                   "a probe there records nothing")


def _body_points(body: dict) -> tuple[np.ndarray, np.ndarray | float]:
    """A clump's member spheres (centres, radii) or a block's corners (margin 0), in the world
    (m); the reference point alone for a clump given by its overall size."""
    from .dem.bodies import rotation_matrix_np

    q = np.asarray(body["orientation"], float)
    rotation = rotation_matrix_np(q / np.linalg.norm(q))
    origin = np.asarray(body["position"], float)
    if "size" in body:  # a block
        if body["shape"] == "box":
            half = 0.5 * np.asarray(body["size"], float)
            local = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
        else:
            local = np.asarray(body["vertices"], float).reshape(-1, 3)
        return origin + local @ rotation.T, 0.0
    if body["shape"] == "members" and body["members"]:
        local = np.array([m["offset"] for m in body["members"]], float)
        return origin + local @ rotation.T, np.array([m["radius"] for m in body["members"]], float)
    return origin[None, :], 0.0


def check_case(case: dict, file: str | None) -> None:
    """Refuse fluid regions that hold no particle, and fluid regions, grains and probe points
    outside the walls (CaseError naming the key):
    against the containers known from the case's parameters, and against the wall surface itself
    (``watch.WallParity``) when the walls hold a file or an obstacle."""
    items = list(_points(case))
    for key, pts, _, _ in items:
        if not len(pts):
            raise CaseError(file, key, f"holds no particle at fluid.spacing = {case['fluid']['spacing']:g} m "
                                       "(the region is smaller than the spacing)")
    tests = containers(case)
    mesh = wall_mesh(case)
    if not tests and mesh is None:
        return
    fluid = case.get("fluid")
    dim = case["case"]["dimension"]
    period = np.zeros(dim)
    if fluid is not None and fluid["periodic_length"] is not None:
        period = np.asarray(fluid["periodic_length"], float)
    if mesh is not None:
        from .watch import WallParity, distance_to_walls, obstacle_regions

        parity = WallParity(mesh, obstacle_regions(case))
    for key, pts, margin, say in items:
        out = outside(pts, tests, period, margin) if tests else np.zeros(len(pts), bool)
        if mesh is not None:
            x = wrapped(pts, period)
            by_mesh = parity.outside(x)
            if key.startswith("probes") and by_mesh.any():  # a gauge's foot on the floor is on the wall
                by_mesh &= distance_to_walls(x, mesh.vertices, mesh.cells) > TOL
            if np.any(margin):  # spheres: the whole ball, not only its centre
                by_mesh |= distance_to_walls(x, mesh.vertices, mesh.cells) < margin - TOL
            out |= by_mesh
        if out.any():
            raise CaseError(file, key, say(out))
    if mesh is not None and fluid is not None and any(w["shape"] == "file" for w in case["walls"]):
        fluid_points = np.concatenate([pts for key, pts, _, _ in items if key.startswith("fluid.regions")])
        _check_normals(case, mesh, fluid_points, file)


def _check_normals(case: dict, mesh, pts: np.ndarray, file) -> None:
    """The normals of each file wall point to the fluid: the fluid's initial particles within two
    spacings of it lie on its positive side (``walls.query.nearest``)."""
    from .walls.query.bins import build_wall_bins
    from .walls.query.nearest import nearest_wall

    hits = nearest_wall(pts, mesh, build_wall_bins(mesh, 2.0 * case["fluid"]["spacing"]))
    for i, w in enumerate(case["walls"]):
        if w["shape"] != "file":
            continue
        near = (hits.cell >= 0) & (mesh.cell_region[np.maximum(hits.cell, 0)] == i)
        behind = int(np.count_nonzero(hits.distance[near] < 0.0))
        if behind > near.sum() // 2:
            raise CaseError(file, f"walls[{i}].flip_normals",
                            f"the normals of {w['path']} point away from the fluid ({behind} of the "
                            f"{int(near.sum())} fluid particles near it are behind it); set flip_normals = "
                            f"{str(not w['flip_normals']).lower()}")
