"""Symmetric pressure gradient (effect ``pressure_gradient``).

    dv_a/dt = - sum_b m_b (p_a/rho_a^2 + p_b/rho_b^2) grad_a W_ab       (Monaghan 1992, ARAA 30:543, eq. 3.3)

in m/s^2, into the fluid ``acceleration``.  The pair term is antisymmetric, so
fluid-fluid pairs conserve linear momentum to round-off.  With ``particle_walls``
the wall particles enter with their extrapolated pressure and density (Adami,
Hu & Adams 2012, eq. 27 with m_b = rho0 V_b).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from scene.effects import register

from .pair_engine import VECTOR, PairEffect, PairTerm, pair_law


@njit(cache=True, fastmath=True)
def over_rho2(p, rho, out):
    """out = p / rho^2 (Pa m^6/kg^2), computed once per particle instead of once per pair."""
    for i in range(p.shape[0]):
        out[i] = p[i] / (rho[i] * rho[i])
    return out


@pair_law(VECTOR)
def pressure_pair(i, j, dx, dy, dz, r2, r, W, F, a):
    """-m_j (p_i/rho_i^2 + p_j/rho_j^2) x_ij F (m/s^2); a = (p/rho^2, p/rho^2 of the source, m_source)."""
    pr, prs, ms = a
    s = ms[j] * (pr[i] + prs[j]) * F
    return -s * dx, -s * dy, -s * dz


@register
class PressureGradient(PairEffect):
    """Pressure force of weakly compressible SPH, symmetric form."""

    name = "pressure_gradient"
    phase = "forces"
    needs = ("fluid",)
    requires = ("fluid_neighbours",)
    fields = {"fluid": {"acceleration": "dim", "pressure": 1, "density": 1}}

    def pair_terms(self, state, ctx):
        f = state.fluid
        pr = over_rho2(f["pressure"], f["density"], np.empty(f.count))
        terms = {"fluid": [PairTerm(pressure_pair, "acceleration", (pr, pr, f["mass"]))]}
        if ctx.boundary is not None:
            b = ctx.boundary.ensure(state)
            prb = over_rho2(b["pressure"], b["density"], np.empty(b.count))
            terms["walls"] = [PairTerm(pressure_pair, "acceleration", (pr, prb, b["mass"]))]
        return terms
