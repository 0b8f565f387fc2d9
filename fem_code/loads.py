"""Prescribed loads: surface pressure and traction, point loads, base excitation.

Surface loads are linear forms on a facet basis of the named region (STYLE.md
item 9):  f_i = int_S t(x) . phi_i dA  with the traction t = -p n for a pressure p
(Pa) acting on the surface whose outward normal is n (a positive pressure pushes
into the solid).  Hydrostatic pressure p(z) = gamma max(0, z_s - z) with the
specific weight gamma = rho g (N/m^3) and the free-surface level z_s (m).

Base excitation in the frame of the base (Chopra, Dynamics of Structures, sec. 1.7 and
9.4): M u'' + C u' + K u = -M 1 a_g(t), with u relative to the base and 1 the
rigid-body influence vectors (1 in the components of a_g, per node).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from skfem import FacetBasis, LinearForm
from skfem.helpers import dot

from .supports import AXES, region_facets


def facet_basis(basis, mesh, region: str) -> FacetBasis:
    return FacetBasis(mesh, basis.elem, facets=region_facets(mesh, region),
                      intorder=basis.elem.maxdeg + 2)


def pressure_load(basis, mesh, region: str, pressure: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """f = int_S -p(x) n . v dA; ``pressure(x)`` takes coordinates (3, ...) in m, returns Pa."""
    fb = facet_basis(basis, mesh, region)

    @LinearForm
    def form(v, w):
        return -pressure(w.x) * dot(w.n, v)

    return form.assemble(fb)


def hydrostatic(gamma: float, surface_level: float) -> Callable[[np.ndarray], np.ndarray]:
    """p(x) = gamma max(0, z_s - z), gamma in N/m^3, z_s in m."""
    return lambda x: gamma * np.maximum(0.0, surface_level - x[2])


def uniform(p0: float) -> Callable[[np.ndarray], np.ndarray]:
    return lambda x: p0 + 0.0 * x[0]


def region_area(basis, mesh, region: str) -> float:
    from skfem import Functional

    fb = FacetBasis(mesh, basis.elem, facets=region_facets(mesh, region), intorder=2)
    return Functional(lambda w: 1.0 + 0.0 * w.x[0]).assemble(fb)


def traction_load(basis, mesh, region: str, force) -> np.ndarray:
    """Total force ``force`` (N, 3 components) spread as a uniform traction over the region."""
    fb = facet_basis(basis, mesh, region)
    t = np.asarray(force, dtype=float) / region_area(basis, mesh, region)

    @LinearForm
    def form(v, w):
        return t[0] * v[0] + t[1] * v[1] + t[2] * v[2]

    return form.assemble(fb)


def point_load(basis, mesh, point, force) -> tuple[np.ndarray, np.ndarray]:
    """Force (N) at the mesh vertex nearest to ``point`` (m); returns (f, vertex position)."""
    k = int(np.argmin(np.sum((mesh.p.T - np.asarray(point, float)) ** 2, axis=1)))
    f = np.zeros(basis.N)
    f[3 * k:3 * k + 3] = np.asarray(force, dtype=float)  # vertex k is scalar DOF k
    return f, mesh.p[:, k].copy()


def influence_vectors(ndof: int) -> np.ndarray:
    """Rigid-body influence vectors (3, ndof): 1 in every DOF of component c."""
    e = np.zeros((3, ndof))
    for c in range(3):
        e[c, c::3] = 1.0
    return e


def time_factor(ramp: float) -> Callable[[float], float]:
    """Load history: linear ramp from 0 to 1 over ``ramp`` s (0: applied at once)."""
    if ramp <= 0:
        return lambda t: 1.0
    return lambda t: min(1.0, max(0.0, t / ramp))


@dataclass
class LoadSet:
    """f(t) = sum_k g_k(t) f_k - sum_c a_g,c(t) M e_c  (N), over the full DOF vector."""

    ndof: int
    terms: list = field(default_factory=list)
    inertial: np.ndarray | None = None      # (3, ndof): M e_c
    ground: Callable[[float], np.ndarray] | None = None

    def add(self, f: np.ndarray, history: Callable[[float], float]) -> None:
        self.terms.append((f, history))

    def set_base_excitation(self, M, ground) -> None:
        """Effective load -M 1 a_g(t); ``ground(t)`` returns a_g (m/s^2, 3 components)."""
        self.inertial = np.asarray([M @ e for e in influence_vectors(self.ndof)])
        self.ground = ground

    def __call__(self, t: float) -> np.ndarray:
        f = np.zeros(self.ndof)
        for fk, g in self.terms:
            f += g(t) * fk
        if self.ground is not None:
            f -= np.asarray(self.ground(t), dtype=float) @ self.inertial
        return f


__all__ = ["AXES", "LoadSet", "pressure_load", "hydrostatic", "uniform", "traction_load",
           "point_load", "influence_vectors", "time_factor", "region_area"]
