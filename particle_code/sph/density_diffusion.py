"""delta-SPH density diffusion (effect ``delta_sph``), fluid-fluid pairs only.

    d rho_a/dt += delta h c0 sum_b psi_ab (-r_ab^2 F_ab)/(r_ab^2 + 0.01 h^2) V_b,   F = (1/r) dW/dr

with V_b = m_b/rho_b and, by ``variant``:

- ``"molteni"``: psi_ab = 2 (rho_b - rho_a)                 (Molteni & Colagrossi 2009, CPC 180:861, eq. 7);
- ``"fourtakas"``: psi_ab = 2 [(rho_b - rho_a) - rho^H_ba], the hydrostatic part
  rho^H_ba = -rho0 g.x_ab / c0^2 removed (the linearised
  inverse Tait law of the hydrostatic pressure difference; the exact 1/7 power per pair
  cost as much as the rest of the density phase), so that a hydrostatic
  column is not diffused (Fourtakas, Dominguez, Vacondio & Rogers 2019, Comput.
  Fluids 190:346, eq. 13; the same idea as Antuono et al. 2010's correction).

delta (dimensionless, default 0.1), h (m), c0 (m/s); adds kg/(m^3 s) into ``density_rate``.
"""
from __future__ import annotations

from scene.effects import register
from scene.schema import Choice, Float

from .pair_engine import SCALAR, PairEffect, PairTerm, pair_law


@pair_law(SCALAR)
def diffusion_pair(i, j, dx, dy, dz, r2, r, W, F, a):
    """coef 2 (rho_j - rho_i + g.x_ij rho0/c0^2) (-r^2 F)/(r^2 + 0.01 h^2) m_j/rho_j (kg/(m^3 s));
    a = (coef = delta h c0, eta2 = 0.01 h^2, rho0/c0^2 (0: molteni), gx, gy, gz, rho, m)."""
    coef, eta2, hfac, gx, gy, gz, rho, m = a
    psi = rho[j] - rho[i] + (gx * dx + gy * dy + gz * dz) * hfac
    return coef * 2.0 * psi * (-r2 * F) / (r2 + eta2) * m[j] / rho[j]


@register
class DeltaSPH(PairEffect):
    """Density diffusion of delta-SPH (Molteni & Colagrossi 2009; hydrostatic correction of Fourtakas et al. 2019)."""

    name = "delta_sph"
    phase = "density"
    needs = ("fluid",)
    requires = ("fluid_neighbours", "continuity_density")
    parameters = {
        "delta": Float(default=0.1, min=0.0, max=1.0, doc="diffusion coefficient delta (dimensionless)"),
        "variant": Choice(default="fourtakas", choices=("molteni", "fourtakas"),
                          doc="molteni: plain density differences; fourtakas: hydrostatic part removed"),
    }
    fields = {"fluid": {"density_rate": 1, "density": 1}}

    def pair_terms(self, state, ctx):
        fl, f = ctx.fl, state.fluid
        g = [0.0, 0.0, 0.0]
        g[:fl.dim] = [float(c) for c in fl.gravity]
        hfac = fl.rho0 / fl.c0 ** 2 if self.params["variant"] == "fourtakas" else 0.0
        coef = float(self.params["delta"] * fl.h * fl.c0)
        args = (coef, float(0.01 * fl.h * fl.h), float(hfac), *g, f["density"], f["mass"])
        return {"fluid": [PairTerm(diffusion_pair, "density_rate", args)]}
