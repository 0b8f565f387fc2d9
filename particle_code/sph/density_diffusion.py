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

import numpy as np
from numba import njit, prange

from scene.effects import Effect, register
from scene.schema import Choice, Float

from .neighbour_search import context
from .kernels import shape_fac
from .pairs import kernel_args, separation


@njit(cache=True, parallel=True, fastmath=True)
def diffusion_rate(code, fscale, inv_h, coef, rho0, B, g, hydro, x, rho, m, start, pairs, per, out):
    """out[a] += coef sum_b 2 (rho_b - rho_a - hydro*rho^H_ba) (-r^2 F)/(r^2 + 0.01 h^2) m_b/rho_b,
    F = (1/r) dW/dr = fscale shape_fac(code, r/h)."""
    eta2 = 0.01 / (inv_h * inv_h)
    hfac = rho0 * rho0 / (7.0 * B)  # rho0 / c0^2
    for i in prange(x.shape[0]):
        acc = 0.0
        for k in range(start[i], start[i + 1]):
            j = pairs[k]
            dx, dy, dz = separation(x, i, x, j, per)
            r2 = dx * dx + dy * dy + dz * dz
            psi = rho[j] - rho[i]
            if hydro:
                gx = g[0] * dx + g[1] * dy + (g[2] * dz if x.shape[1] == 3 else 0.0)
                psi += gx * hfac
            acc += 2.0 * psi * (-r2 * shape_fac(code, r2 ** 0.5 * inv_h)) / (r2 + eta2) * m[j] / rho[j]
        out[i] += coef * fscale * acc


@register
class DeltaSPH(Effect):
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

    def run(self, state, t, dt):
        ctx = context(state)
        fl, f = ctx.fl, state.fluid
        g = np.zeros(3)
        g[:fl.dim] = fl.gravity
        code, _, fs, ih = kernel_args(fl)
        diffusion_rate(code, fs, ih, self.params["delta"] * fl.h * fl.c0, fl.rho0, fl.B, g,
                       self.params["variant"] == "fourtakas", f["position"], f["density"], f["mass"],
                       ctx.ff.start, ctx.ff.pairs, ctx.period, f["density_rate"])
