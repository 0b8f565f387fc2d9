"""Initial fluid particles: lattice fill of the ``[[fluid.regions]]``, masses, hydrostatic density."""
from __future__ import annotations

import numpy as np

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
    """Lattice points (m) filling one region (box / rectangle / cylinder / sphere / circle)."""
    shape = region["shape"]
    if shape in ("box", "rectangle"):
        return lattice(region["min"], region["max"], dp)
    if shape in ("sphere", "circle"):
        c, r = np.asarray(region["center"]), region["radius"]
        pts = lattice(c - r, c + r, dp)
        return pts[np.sum((pts - c) ** 2, axis=1) <= r * r]
    if shape == "cylinder":
        return cylinder_rings(np.asarray(region["base_center"], float), region["radius"], region["height"], dp)
    raise ValueError(f"unknown region shape {shape!r}")


def cylinder_rings(base: np.ndarray, radius: float, height: float, dp: float) -> np.ndarray:
    """Points (m) filling an upright cylinder in concentric rings, (N, 3).

    Layers at z = (k + 1/2) dp; in each, rings at r_j = R - (j + 1/2) dp holding
    round(2 pi r_j / dp) points, alternate layers turned by half a step.  The
    outer ring sits half a spacing from the wall all round, as a lattice does
    next to a flat wall; a cubic lattice clipped at r <= R instead leaves points
    within a few hundredths of dp of a curved wall, which the wall force then
    throws inwards at start.
    """
    layers = int(np.floor(height / dp + 1e-9))
    rings = int(np.floor(radius / dp + 1e-9))
    pts = [ring(base, radius - (j + 0.5) * dp, k, dp) for k in range(layers) for j in range(rings)]
    return np.concatenate(pts) if pts else np.zeros((0, 3))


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


def create_fluid(case: dict, fl) -> ParticleSet:
    """The fluid particle set: position (m), velocity (m/s), mass (kg), density (kg/m^3).

    Mass m = rho0 dp^dim (exact mass conservation: masses never change).  With
    ``initial_pressure = "hydrostatic"`` the density follows p = rho0 |g| (z_s - z)
    through the inverse Tait law, z_s the top of each region; with ``projection`` (incompressible)
    it is rho0.  ``fl``: the run's ``constants.Fluid``.
    """
    f = case["fluid"]
    dim = fl.dim
    g = float(np.linalg.norm(fl.gravity))
    pos, vel, rho = [], [], []
    for reg in f["regions"]:
        pts = region_points(reg, dim, fl.dp)
        pos.append(pts)
        v = np.zeros(dim) if reg["velocity"] is None else np.asarray(reg["velocity"], float)
        vel.append(np.tile(v, (len(pts), 1)))
        if f["initial_pressure"] == "hydrostatic" and g > 0 and "projection" not in case["effects"]:
            p = fl.rho0 * g * (region_top(reg) - pts[:, -1])
            rho.append(tait_density(p, fl.rho0, fl.B))
        else:
            rho.append(np.full(len(pts), fl.rho0))
    position = np.concatenate(pos) if pos else np.zeros((0, dim))
    fluid = ParticleSet("fluid", len(position), dim)
    fluid.set("position", position, unit="m")
    fluid.set("velocity", np.concatenate(vel) if vel else np.zeros((0, dim)), unit="m/s")
    fluid.set("mass", np.full(len(position), fl.mass), unit="kg")
    fluid.set("density", np.concatenate(rho) if rho else np.zeros(0), unit="kg/m^3")
    return fluid
