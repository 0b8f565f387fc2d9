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
When a case has a wall whose inside is not known from its parameters (``file``,
``fem_interface``) or no container at all (a periodic channel), nothing is
checked.  Points are the fluid's initial lattice (``sph.setup.region_points``),
the ``[[granular.spheres]]`` (each with its radius: a sphere cutting a wall is
refused too), the corners of the ``[[granular.lattice]]`` boxes, and the points of
the ``pressure`` and ``water_height`` probes; on a periodic
axis a point is taken modulo the period.  Tolerance: 1e-9 m.
"""
from __future__ import annotations

import numpy as np

from scene.schema import CaseError

TOL = 1e-9   # m


def containers(case: dict) -> list | None:
    """Functions x (N, dim) -> inside mask for every container of the case; None if one is unknown."""
    dim = case["case"]["dimension"]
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
    pw = case.get("effects", {}).get("particle_walls")
    for reg in (pw or {}).get("regions", []):
        if reg["shape"] == "container":
            out.append(_box(np.asarray(reg["min"], float), np.asarray(reg["max"], float), reg["open_top"]))
        elif reg["shape"] == "cylinder" and dim == 3:
            out.append(_cylinder(np.asarray(reg["base_center"], float), reg["radius"], reg["height"],
                                 reg["open_top"]))
    return out


# Each container is a function (x (N, dim) m, margin (N,) m) -> mask of the balls of radius
# margin around x that lie wholly inside it (margin 0: the points).

def _box(lo, hi, open_top):
    def inside(x, margin):
        top = np.where(np.arange(len(hi)) == len(hi) - 1, np.inf if open_top else hi[-1], hi)
        m = margin[:, None]
        return np.all((x - m >= lo - TOL) & (x + m <= top + TOL), axis=1)
    return inside


def _cylinder(base, radius, height, open_top):
    def inside(x, margin):
        rho = np.hypot(x[:, 0] - base[0], x[:, 1] - base[1])
        z = x[:, 2] - base[2]
        return (rho + margin <= radius + TOL) & (z - margin >= -TOL) & ((z + margin <= height + TOL) | open_top)
    return inside


def _ball(center, radius):
    def inside(x, margin):
        return np.sqrt(np.sum((x - center) ** 2, axis=1)) + margin <= radius + TOL
    return inside


def _outside(x, tests, period, margin=0.0):
    x = np.array(x, float, ndmin=2)
    margin = np.broadcast_to(np.asarray(margin, float), (len(x),))
    for k, p in enumerate(period):
        if p > 0:
            x[:, k] = np.mod(x[:, k], p)
    inside = np.zeros(len(x), bool)
    for test in tests:
        inside |= test(x, margin)
    return ~inside


def check_case(case: dict, file: str | None) -> None:
    """Refuse fluid regions, grains and probe points outside every container (CaseError naming the key)."""
    tests = containers(case)
    if not tests:
        return
    fluid = case.get("fluid")
    dim = case["case"]["dimension"]
    period = np.zeros(dim)
    if fluid is not None and fluid["periodic_length"] is not None:
        period = np.asarray(fluid["periodic_length"], float)
    if fluid is not None:
        from .sph.setup import region_points

        for i, reg in enumerate(fluid["regions"]):
            pts = region_points(reg, dim, fluid["spacing"])
            out = _outside(pts, tests, period) if len(pts) else np.zeros(0, bool)
            if out.any():
                raise CaseError(file, f"fluid.regions[{i}]",
                                f"{int(out.sum())} of its {len(pts)} particles lie outside the walls "
                                f"(the first at {np.round(pts[out][0], 6).tolist()} m); move the region "
                                "inside the container or enlarge the container")
    grains = case.get("granular")
    for i, sphere in enumerate((grains or {}).get("spheres", [])):
        if _outside(sphere["position"], tests, period, sphere["radius"])[0]:
            raise CaseError(file, f"granular.spheres[{i}].position",
                            f"the sphere of radius {sphere['radius']} m at {list(sphere['position'])} m is not "
                            "wholly inside the walls (it lies outside or cuts a wall)")
    for i, box in enumerate((grains or {}).get("lattice", [])):
        corners = np.array([[(box["box_max"] if (c >> k) & 1 else box["box_min"])[k] for k in range(3)]
                            for c in range(8)], float)
        if _outside(corners, tests, period).any():
            raise CaseError(file, f"granular.lattice[{i}]",
                            f"the box {list(box['box_min'])} .. {list(box['box_max'])} m reaches outside the walls")
    for i, probe in enumerate(case.get("probes") or []):
        if probe["kind"] in ("pressure", "water_height") and probe.get("point") is not None:
            if _outside(probe["point"], tests, period)[0]:
                raise CaseError(file, f"probes[{i}].point",
                                f"{list(probe['point'])} m lies outside the walls; a probe there records nothing")
