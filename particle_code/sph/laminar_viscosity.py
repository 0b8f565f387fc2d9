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

from numba import njit, prange

from scene.effects import Effect, register

from .neighbour_search import context
from .kernels import shape_fac
from .pairs import kernel_args, relative, separation


@njit(cache=True, parallel=True, fastmath=True)
def laminar_acceleration(code, fscale, inv_h, nu, x, v, rho, xs, vs, rhos, ms, start, pairs, per, acc):
    """acc[a] += sum_b ms_b nu (rho_a + rho_b)/(rho_a rho_b) F v_ab (m/s^2),
    F = (1/r) dW/dr = fscale shape_fac(code, r/h)."""
    for i in prange(x.shape[0]):
        ax = 0.0
        ay = 0.0
        az = 0.0
        for k in range(start[i], start[i + 1]):
            j = pairs[k]
            dx, dy, dz = separation(x, i, xs, j, per)
            wx, wy, wz = relative(v, i, vs, j)
            r2 = dx * dx + dy * dy + dz * dz
            f = shape_fac(code, r2 ** 0.5 * inv_h)
            s = ms[j] * nu * (rho[i] + rhos[j]) / (rho[i] * rhos[j]) * f
            ax += s * wx
            ay += s * wy
            az += s * wz
        acc[i, 0] += fscale * ax
        acc[i, 1] += fscale * ay
        if x.shape[1] == 3:
            acc[i, 2] += fscale * az


@register
class LaminarViscosity(Effect):
    """Physical (Newtonian) viscosity with Morris's SPH Laplacian."""

    name = "laminar_viscosity"
    phase = "forces"
    needs = ("fluid",)
    requires = ("fluid_neighbours",)
    fields = {"fluid": {"acceleration": "dim", "velocity": "dim", "density": 1}}

    def run(self, state, t, dt):
        ctx = context(state)
        fl, f = ctx.fl, state.fluid
        code, _, fs, ih = kernel_args(fl)
        x, v, rho = f["position"], f["velocity"], f["density"]
        laminar_acceleration(code, fs, ih, fl.nu, x, v, rho, x, v, rho, f["mass"], ctx.ff.start, ctx.ff.pairs,
                             ctx.period, f["acceleration"])
        if ctx.boundary is not None:
            w = ctx.boundary.ensure(state)
            laminar_acceleration(code, fs, ih, fl.nu, x, v, rho, w["position"], w["no_slip_velocity"], w["density"],
                                 w["mass"], ctx.fb.start, ctx.fb.pairs, ctx.period, f["acceleration"])

    def max_time_step(self, state):
        fl = context(state).fl
        return 0.5 * fl.h * fl.h / fl.nu
