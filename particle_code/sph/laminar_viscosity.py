"""Morris laminar viscosity (effect ``laminar_viscosity``).

    dv_a/dt = sum_b m_b (mu_a + mu_b) (x_ab . grad_a W_ab) / (rho_a rho_b r_ab^2) v_ab
                                            (Morris, Fox & Zhu 1997, JCP 136:214, eq. 8)

with mu = rho nu (nu = ``[fluid] viscosity``, m^2/s), in m/s^2 into the fluid
``acceleration``.  Against wall particles v_b is the no-slip extrapolated wall
velocity 2 v_w - v~_f (Adami, Hu & Adams 2012, eq. 22-23).  Raw time-step limit
0.5 h^2/nu, so that time.cfl = 0.25 gives Morris's 0.125 h^2/nu (1997, eq. 10).

(x_ab . grad_a W_ab) / r^2 = F_ab = W'(r)/r, which is finite at r = 0 for the kernels
here, so the term is evaluated as F without Morris's regularisation r^2 + 0.01 h^2.
That regularisation made the operator too weak by a fixed fraction at every dp: on a
lattice the Laplacian of y^2 came out 1.9698 (Wendland C2, h = 1.5 and 2 dp), 1.9254
(h = 1.3 dp) and 1.9879 (Morris quintic, h = dp) against 2, which was the Poiseuille
error that did not shrink with dp (1.5 % for Wendland C2).
"""
from __future__ import annotations

from scene.effects import register

from .neighbour_search import context
from .pair_engine import VECTOR, PairEffect, PairTerm, pair_law
from .pairs import relative


@pair_law(VECTOR)
def laminar_pair(i, j, dx, dy, dz, r2, r, W, F, a):
    """m_j nu (rho_i + rho_j)/(rho_i rho_j) F v_ij (m/s^2); a = (nu, v, v_source, rho, rho_source, m_source)."""
    nu, v, vs, rho, rhos, ms = a
    wx, wy, wz = relative(v, i, vs, j)
    s = ms[j] * nu * (rho[i] + rhos[j]) / (rho[i] * rhos[j]) * F
    return s * wx, s * wy, s * wz


@register
class LaminarViscosity(PairEffect):
    """Physical (Newtonian) viscosity with Morris's SPH Laplacian."""

    name = "laminar_viscosity"
    phase = "forces"
    needs = ("fluid",)
    requires = ("fluid_neighbours",)
    fields = {"fluid": {"acceleration": "dim", "velocity": "dim", "density": 1}}

    def pair_terms(self, state, ctx):
        f = state.fluid
        nu, v, rho = float(ctx.fl.nu), f["velocity"], f["density"]
        terms = {"fluid": [PairTerm(laminar_pair, "acceleration", (nu, v, v, rho, rho, f["mass"]))]}
        if ctx.boundary is not None:
            w = ctx.boundary.ensure(state)
            terms["walls"] = [PairTerm(laminar_pair, "acceleration",
                                       (nu, v, w["no_slip_velocity"], rho, w["density"], w["mass"]))]
        return terms

    def max_time_step(self, state):
        fl = context(state).fl
        return 0.5 * fl.h * fl.h / fl.nu
