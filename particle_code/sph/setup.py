"""Initial fluid particles: lattice fill of the ``[[fluid.regions]]``, masses, hydrostatic density."""
from __future__ import annotations

from collections.abc import Callable, Iterator

import numpy as np

from ..decomposition import PARTICLE_ID
from ..fields import ParticleSet


def lattice(lo, hi, dp: float) -> np.ndarray:
    """Points lo + (i + 1/2) dp inside the box [lo, hi] (m): a square / cubic lattice, (N, dim)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    axes = []
    for a, b in zip(lo, hi):
        n = int(np.floor((b - a) / dp + 1e-9))
        axes.append(a + (np.arange(n) + 0.5) * dp)
    grids = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grids], axis=1) if axes else np.zeros((0, len(lo)))


def region_points(region: dict, dim: int, dp: float) -> np.ndarray:
    """Lattice points (m) filling one region (box / rectangle / cylinder / sphere / circle), (N, dim)."""
    chunks = list(region_chunks(region, dim, dp))
    return np.concatenate(chunks) if chunks else np.zeros((0, dim))


def region_chunks(region: dict, dim: int, dp: float) -> Iterator[np.ndarray]:
    """The points of ``region_points`` in the same order, a lattice layer at a time (along the first axis for
    a box, circle or sphere; a horizontal layer of rings for a cylinder): a rank streams the whole fluid
    through these and keeps its own slab, never holding every point (``decomposition.SlabDecomposition``)."""
    shape = region["shape"]
    if shape == "cylinder":
        yield from cylinder_layers(np.asarray(region["base_center"], float), region["radius"], region["height"], dp)
        return
    if shape in ("box", "rectangle"):
        lo, hi = np.asarray(region["min"], float), np.asarray(region["max"], float)
    elif shape in ("sphere", "circle"):
        c, r = np.asarray(region["center"], float), region["radius"]
        lo, hi = c - r, c + r
    else:
        raise ValueError(f"unknown region shape {shape!r}")
    across = lattice(lo[1:], hi[1:], dp)  # the first axis varies slowest in ``lattice``'s order
    for x0 in lattice(lo[:1], hi[:1], dp)[:, 0]:
        pts = np.column_stack([np.full(len(across), x0), across])
        if shape in ("sphere", "circle"):
            pts = pts[np.sum((pts - c) ** 2, axis=1) <= r * r]
        yield pts


def cylinder_rings(base: np.ndarray, radius: float, height: float, dp: float) -> np.ndarray:
    """Points (m) filling an upright cylinder in concentric rings, (N, 3).

    Layers at z = (k + 1/2) dp; in each, rings at r_j = R - (j + 1/2) dp holding
    round(2 pi r_j / dp) points, alternate layers turned by half a step.  The
    outer ring sits half a spacing from the wall all round, as a lattice does
    next to a flat wall; a cubic lattice clipped at r <= R instead leaves points
    within a few hundredths of dp of a curved wall, which the wall force then
    throws inwards at start.
    """
    layers = list(cylinder_layers(base, radius, height, dp))
    return np.concatenate(layers) if layers else np.zeros((0, 3))


def cylinder_layers(base: np.ndarray, radius: float, height: float, dp: float) -> Iterator[np.ndarray]:
    """The layers of ``cylinder_rings``, bottom up, each (n, 3)."""
    rings = int(np.floor(radius / dp + 1e-9))
    if rings == 0:
        return
    for k in range(int(np.floor(height / dp + 1e-9))):
        yield np.concatenate([ring(base, radius - (j + 0.5) * dp, k, dp) for j in range(rings)])


def ring(base: np.ndarray, r: float, layer: int, dp: float) -> np.ndarray:
    """round(2 pi r / dp) points (m) on the circle of radius r about the axis through ``base``,
    at height base_z + (layer + 1/2) dp, odd layers turned by half a step, (n, 3)."""
    n = max(1, int(round(2 * np.pi * r / dp)))
    phi = 2 * np.pi * (np.arange(n) + 0.5 * (layer % 2)) / n
    return np.column_stack([base[0] + r * np.cos(phi), base[1] + r * np.sin(phi),
                            np.full(n, base[2] + (layer + 0.5) * dp)])


def region_top(region: dict) -> float:
    """Highest point (m) of a region along the vertical (last) axis: its initial free surface."""
    shape = region["shape"]
    if shape in ("box", "rectangle"):
        return region["max"][-1]
    if shape in ("sphere", "circle"):
        return region["center"][-1] + region["radius"]
    return region["base_center"][-1] + region["height"]


def tait_density(p, rho0: float, B: float):
    """Inverse Tait: rho = rho0 (1 + p/B)^(1/7) (kg/m^3) for pressure p (Pa) (Monaghan 1994)."""
    return rho0 * np.power(1.0 + np.asarray(p) / B, 1.0 / 7.0)


def lattice_chunks(case: dict, fl) -> Iterator[tuple[dict, np.ndarray]]:
    """Every ``[[fluid.regions]]`` entry's lattice points (m), a layer at a time, with the region they fill,
    in the fluid's particle order.  ``fl``: the run's ``constants.Fluid``."""
    for reg in case["fluid"]["regions"]:
        for pts in region_chunks(reg, fl.dim, fl.dp):
            yield reg, pts


def create_fluid(case: dict, fl, keep: Callable[[np.ndarray], np.ndarray] | None = None) -> ParticleSet:
    """The fluid particle set: position (m), velocity (m/s), mass (kg), density (kg/m^3).

    Mass m = rho0 dp^dim (exact mass conservation: masses never change).  With
    ``initial_pressure = "hydrostatic"`` the density follows p = rho0 |g| (z_s - z)
    through the inverse Tait law, z_s the top of each region; with ``projection`` (incompressible)
    it is rho0.  ``fl``: the run's ``constants.Fluid``.  With ``keep`` (positions -> mask) only the
    points it keeps, built a layer at a time, each with its index in the whole fluid as ``PARTICLE_ID``
    (a rank's own slab: ``decomposition.SlabDecomposition.owns``).
    """
    f = case["fluid"]
    dim = fl.dim
    g = float(np.linalg.norm(fl.gravity))
    hydrostatic = f["initial_pressure"] == "hydrostatic" and g > 0 and "projection" not in case["effects"]
    pos, vel, rho, index = [], [], [], []
    first = 0
    for reg, pts in lattice_chunks(case, fl):
        ids = np.arange(first, first + len(pts))
        first += len(pts)
        if keep is not None:
            mine = keep(pts)
            pts, ids = pts[mine], ids[mine]
        pos.append(pts)
        index.append(ids)
        v = np.zeros(dim) if reg["velocity"] is None else np.asarray(reg["velocity"], float)
        vel.append(np.tile(v, (len(pts), 1)))
        if hydrostatic:
            rho.append(tait_density(fl.rho0 * g * (region_top(reg) - pts[:, -1]), fl.rho0, fl.B))
        else:
            rho.append(np.full(len(pts), fl.rho0))
    position = np.concatenate(pos) if pos else np.zeros((0, dim))
    fluid = ParticleSet("fluid", len(position), dim)
    fluid.set("position", position, unit="m")
    fluid.set("velocity", np.concatenate(vel) if vel else np.zeros((0, dim)), unit="m/s")
    fluid.set("mass", np.full(len(position), fl.mass), unit="kg")
    fluid.set("density", np.concatenate(rho) if rho else np.zeros(0), unit="kg/m^3")
    if keep is not None:
        fluid.set(PARTICLE_ID, np.concatenate(index) if index else np.zeros(0, np.int64))
    return fluid
