"""Monaghan artificial viscosity (effect ``artificial_viscosity``).

    dv_a/dt = - sum_b m_b Pi_ab grad_a W_ab,
    Pi_ab = (-alpha c0 mu_ab + beta mu_ab^2) / rho_ab   if v_ab.x_ab < 0, else 0,
    mu_ab = h v_ab.x_ab / (r_ab^2 + 0.01 h^2),  rho_ab = (rho_a + rho_b)/2
                                                        (Monaghan 1992, ARAA 30:543, eq. 4.1-4.2)

m/s^2 into the fluid ``acceleration``; alpha, beta dimensionless.  Against wall
particles (``particle_walls``) it uses their prescribed velocity.  Raw time-step
limit: h / (c0 (1 + 0.6 alpha))  (Monaghan 1992, sec. 10).
"""
from __future__ import annotations

from scene.effects import register
from scene.schema import Bool, Float

from .neighbour_search import context
from .pair_engine import VECTOR, PairEffect, PairTerm, pair_law
from .pairs import relative


@pair_law(VECTOR)
def artificial_viscosity_pair(i, j, dx, dy, dz, r2, r, W, F, a):
    """-m_j Pi_ij x_ij F (m/s^2); a = (alpha, beta, c0, h, v, v_source, rho, rho_source, m_source)."""
    alpha, beta, c0, h, v, vs, rho, rhos, ms = a
    wx, wy, wz = relative(v, i, vs, j)
    # receding pairs (v_ij.x_ij >= 0) get mu = 0, so Pi = 0: no branch (a branch per pair cost 20 %)
    mu = h * min(wx * dx + wy * dy + wz * dz, 0.0) / (r2 + 0.01 * h * h)
    s = ms[j] * (-alpha * c0 * mu + beta * mu * mu) / (0.5 * (rho[i] + rhos[j])) * F
    return -s * dx, -s * dy, -s * dz


@register
class ArtificialViscosity(PairEffect):
    """Monaghan's artificial viscosity (alpha, beta) for shocks and stability."""

    name = "artificial_viscosity"
    phase = "forces"
    needs = ("fluid",)
    requires = ("fluid_neighbours",)
    parameters = {
        "alpha": Float(default=0.01, min=0.0, doc="linear coefficient (dimensionless)"),
        "beta": Float(default=0.0, min=0.0, doc="quadratic coefficient (dimensionless)"),
        "walls": Bool(default=True, doc="also between fluid and wall particles"),
    }
    fields = {"fluid": {"acceleration": "dim", "velocity": "dim", "density": 1}}

    def pair_terms(self, state, ctx):
        fl, f = ctx.fl, state.fluid
        coef = (float(self.params["alpha"]), float(self.params["beta"]), float(fl.c0), float(fl.h))
        v, rho = f["velocity"], f["density"]
        terms = {"fluid": [PairTerm(artificial_viscosity_pair, "acceleration", coef + (v, v, rho, rho, f["mass"]))]}
        if ctx.boundary is not None and self.params["walls"]:
            w = ctx.boundary.ensure(state)
            terms["walls"] = [PairTerm(artificial_viscosity_pair, "acceleration",
                                       coef + (v, w["velocity"], rho, w["density"], w["mass"]))]
        return terms

    def max_time_step(self, state):
        fl = context(state).fl
        return fl.h / (fl.c0 * (1.0 + 0.6 * self.params["alpha"]))
