"""Granular materials and the per-pair parameter tables the contact laws read.

Each material of ``[[granular.materials]]`` has a density and the parameters of
both contact laws; a pair of materials (a, b) gets one row of a table
``(M, M, K)`` so the kernels look up their parameters by the two material
indices.  Unlike materials are mixed as follows (the like-material pair gets the
material's own values):

- stiffness k_n: harmonic mean 2 k_a k_b / (k_a + k_b) (two equal springs in
  series that together give k_a for a like pair);
- restitution, friction, rolling friction: arithmetic mean;
- Hertz: E* = 1 / ((1 - nu_a^2)/E_a + (1 - nu_b^2)/E_b),
  G* = 1 / (2 (2 - nu_a)(1 + nu_a)/E_a + 2 (2 - nu_b)(1 + nu_b)/E_b)
  (Di Renzo & Di Maio 2004, Chem. Eng. Sci. 59:525).

Damping from restitution e: zeta = -ln e / sqrt(pi^2 + ln^2 e), so that a linear
spring-dashpot pair has e = exp(-pi zeta / sqrt(1 - zeta^2)) (Tsuji et al. 1992).
"""
from __future__ import annotations

import math

import numpy as np

# Columns of the linear table.
LIN_KN, LIN_KT, LIN_ZETA, LIN_MU, LIN_MUR = range(5)
# Columns of the Hertz table.
HZ_E, HZ_G, HZ_BETA, HZ_MU, HZ_MUR = range(5)


def damping_ratio(e: float) -> float:
    """zeta(e) = -ln e / sqrt(pi^2 + ln^2 e) (dimensionless); 0 for e = 1."""
    le = math.log(e)
    return -le / math.sqrt(math.pi ** 2 + le * le)


class Materials:
    """Material list of a case with name -> index and the pair tables."""

    def __init__(self, specs: list[dict]):
        self.specs = list(specs)
        self.names = [m["name"] for m in specs]
        self.index = {n: i for i, n in enumerate(self.names)}
        self.density = np.array([m["density"] for m in specs], dtype=float)

    def __len__(self):
        return len(self.specs)

    def _mix(self, key):
        v = np.array([m[key] for m in self.specs], dtype=float)
        return 0.5 * (v[:, None] + v[None, :])

    def linear_table(self) -> np.ndarray:
        """(M, M, 5): k_n (N/m), k_t (N/m), zeta, mu, mu_roll for the linear law."""
        m = len(self)
        kn = np.array([s["normal_stiffness"] or np.nan for s in self.specs])
        ratio = np.array([s["tangential_stiffness_ratio"] for s in self.specs])
        t = np.zeros((m, m, 5))
        t[:, :, LIN_KN] = 2 * kn[:, None] * kn[None, :] / (kn[:, None] + kn[None, :])
        t[:, :, LIN_KT] = t[:, :, LIN_KN] * 0.5 * (ratio[:, None] + ratio[None, :])
        e = self._mix("restitution")
        t[:, :, LIN_ZETA] = np.vectorize(damping_ratio)(e)
        t[:, :, LIN_MU] = self._mix("friction")
        t[:, :, LIN_MUR] = self._mix("rolling_friction")
        return t

    def hertz_table(self) -> np.ndarray:
        """(M, M, 5): E* (Pa), G* (Pa), beta = zeta(e), mu, mu_roll for Hertz-Mindlin."""
        m = len(self)
        E = np.array([s["young_modulus"] or np.nan for s in self.specs])
        nu = np.array([s["poisson_ratio"] for s in self.specs])
        ce = (1 - nu ** 2) / E
        cg = 2 * (2 - nu) * (1 + nu) / E
        t = np.zeros((m, m, 5))
        t[:, :, HZ_E] = 1.0 / (ce[:, None] + ce[None, :])
        t[:, :, HZ_G] = 1.0 / (cg[:, None] + cg[None, :])
        t[:, :, HZ_BETA] = np.vectorize(damping_ratio)(self._mix("restitution"))
        t[:, :, HZ_MU] = self._mix("friction")
        t[:, :, HZ_MUR] = self._mix("rolling_friction")
        return t

    def shear_modulus(self, i: int) -> float:
        s = self.specs[i]
        return s["young_modulus"] / (2 * (1 + s["poisson_ratio"]))
