"""Linear elastic isotropic material as small closures over the Lamé parameters.

Lamé parameters from Young's modulus E (Pa) and Poisson's ratio nu:
lambda = E nu / ((1 + nu)(1 - 2 nu)),  mu = E / (2 (1 + nu))
(e.g. Timoshenko & Goodier 1970, sec. 6).  Stress sigma = 2 mu eps + lambda tr(eps) I (Pa).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from skfem.helpers import dot, eye, trace


def lame(E: float, nu: float) -> tuple[float, float]:
    """(lambda, mu) in Pa from E in Pa and nu (-)."""
    if not (E > 0 and -1.0 < nu < 0.5):
        raise ValueError(f"need E > 0 and -1 < nu < 0.5, got E={E}, nu={nu}")
    return E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))


@dataclass(frozen=True)
class Material:
    """E (Pa), nu (-), density (kg/m^3)."""

    E: float
    nu: float
    density: float

    @property
    def lame(self) -> tuple[float, float]:
        return lame(self.E, self.nu)

    def stress(self):
        """sigma(eps) as a closure: 2 mu eps + lambda tr(eps) I."""
        lam, mu = self.lame

        def sigma(eps):
            return 2.0 * mu * eps + lam * eye(trace(eps), eps.shape[0])

        return sigma

    def stiffness_integrand(self):
        """a(u, v) = sigma(eps(u)) : eps(v), the elastic energy density form."""
        lam, mu = self.lame

        def integrand(u, v, w):
            # 2 mu eps(u):eps(v) + lam div u div v, written on the gradients so that
            # no stress tensor is built per basis-function pair (assembly cost)
            gu, gv = u.grad, v.grad
            return (mu * (np.einsum("ij...,ij...->...", gu, gv) + np.einsum("ij...,ji...->...", gu, gv))
                    + lam * (gu[0, 0] + gu[1, 1] + gu[2, 2]) * (gv[0, 0] + gv[1, 1] + gv[2, 2]))

        return integrand

    def mass_integrand(self):
        """m(u, v) = rho u . v."""
        rho = self.density

        def integrand(u, v, w):
            return rho * dot(u, v)

        return integrand


def von_mises(sig: np.ndarray) -> np.ndarray:
    """sqrt(3/2 s:s), s = sigma - tr(sigma)/3 I, for stress arrays (3, 3, ...) in Pa."""
    tr = sig[0, 0] + sig[1, 1] + sig[2, 2]
    s = sig.copy()
    for i in range(3):
        s[i, i] -= tr / 3.0
    return np.sqrt(1.5 * np.einsum("ij...,ij...->...", s, s))
