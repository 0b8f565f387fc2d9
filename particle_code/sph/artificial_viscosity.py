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

from numba import njit, prange

from scene.effects import Effect, register
from scene.schema import Bool, Float

from .neighbour_search import context
from .kernels import shape_fac
from .pairs import kernel_args, relative, separation


@njit(cache=True, parallel=True, fastmath=True)
def artificial_viscosity_acceleration(code, fscale, inv_h, alpha, beta, c0, x, v, rho, xs, vs, rhos, ms, start,
                                      pairs, per, acc):
    """acc[a] -= sum_b ms_b Pi_ab x_ab F_ab (m/s^2), F = (1/r) dW/dr = fscale shape_fac(code, r/h)."""
    h = 1.0 / inv_h
    eta2 = 0.01 * h * h
    for i in prange(x.shape[0]):
        ax = 0.0
        ay = 0.0
        az = 0.0
        for k in range(start[i], start[i + 1]):
            j = pairs[k]
            dx, dy, dz = separation(x, i, xs, j, per)
            wx, wy, wz = relative(v, i, vs, j)
            vr = wx * dx + wy * dy + wz * dz
            if vr < 0.0:
                r2 = dx * dx + dy * dy + dz * dz
                mu = h * vr / (r2 + eta2)
                pi = (-alpha * c0 * mu + beta * mu * mu) / (0.5 * (rho[i] + rhos[j]))
                s = ms[j] * pi * shape_fac(code, r2 ** 0.5 * inv_h)
                ax -= s * dx
                ay -= s * dy
                az -= s * dz
        acc[i, 0] += fscale * ax
        acc[i, 1] += fscale * ay
        if x.shape[1] == 3:
            acc[i, 2] += fscale * az


@register
class ArtificialViscosity(Effect):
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

    def run(self, state, t, dt):
        ctx = context(state)
        fl, f = ctx.fl, state.fluid
        code, _, fs, ih = kernel_args(fl)
        a, b = self.params["alpha"], self.params["beta"]
        x, v, rho = f["position"], f["velocity"], f["density"]
        artificial_viscosity_acceleration(code, fs, ih, a, b, fl.c0, x, v, rho, x, v, rho, f["mass"],
                                          ctx.ff.start, ctx.ff.pairs, ctx.period, f["acceleration"])
        if ctx.boundary is not None and self.params["walls"]:
            w = ctx.boundary.ensure(state)
            artificial_viscosity_acceleration(code, fs, ih, a, b, fl.c0, x, v, rho, w["position"], w["velocity"],
                                              w["density"], w["mass"], ctx.fb.start, ctx.fb.pairs, ctx.period,
                                              f["acceleration"])

    def max_time_step(self, state):
        fl = context(state).fl
        return fl.h / (fl.c0 * (1.0 + 0.6 * self.params["alpha"]))
