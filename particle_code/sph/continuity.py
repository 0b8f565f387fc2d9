"""Continuity equation for the density rate (effect ``continuity_density``).

    d rho_a/dt = sum_b m_b (v_a - v_b) . grad_a W_ab          (Monaghan 1992, ARAA 30:543, eq. 2.8)

in kg/(m^3 s), summed over fluid neighbours and, with ``particle_walls``, over
wall particles with their prescribed velocity (Adami, Hu & Adams 2012, JCP
231:7057, eq. 6).  Adds into the fluid ``density_rate`` accumulator.
"""
from __future__ import annotations

from scene.effects import register

from .pair_engine import SCALAR, PairEffect, PairTerm, pair_law
from .pairs import relative


@pair_law(SCALAR)
def continuity_pair(i, j, dx, dy, dz, r2, r, W, F, a):
    """m_j (v_i - v_j) . x_ij F (kg/(m^3 s)); a = (v, v_source, m_source)."""
    v, vs, ms = a
    wx, wy, wz = relative(v, i, vs, j)
    return ms[j] * F * (wx * dx + wy * dy + wz * dz)


@register
class ContinuityDensity(PairEffect):
    """Density rate from the continuity equation (Monaghan 1992)."""

    name = "continuity_density"
    phase = "density"
    needs = ("fluid",)
    requires = ("fluid_neighbours",)
    fields = {"fluid": {"density_rate": 1, "velocity": "dim", "density": 1}}

    def pair_terms(self, state, ctx):
        f = state.fluid
        v = f["velocity"]
        terms = {"fluid": [PairTerm(continuity_pair, "density_rate", (v, v, f["mass"]))]}
        if ctx.boundary is not None:
            b = ctx.boundary.pset
            terms["walls"] = [PairTerm(continuity_pair, "density_rate", (v, b["velocity"], b["mass"]))]
        return terms
