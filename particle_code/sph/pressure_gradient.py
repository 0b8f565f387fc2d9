"""Symmetric pressure gradient (effect ``pressure_gradient``).

    dv_a/dt = - sum_b m_b (p_a/rho_a^2 + p_b/rho_b^2) grad_a W_ab       (Monaghan 1992, ARAA 30:543, eq. 3.3)

in m/s^2, into the fluid ``acceleration``.  The pair term is antisymmetric, so
fluid-fluid pairs conserve linear momentum to round-off.  With ``particle_walls``
the wall particles enter with their extrapolated pressure and density (Adami,
Hu & Adams 2012, eq. 27 with m_b = rho0 V_b).
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from scene.effects import Effect, register

from .neighbour_search import context
from .kernels import shape_fac
from .pairs import kernel_args, separation


@njit(cache=True, fastmath=True)
def over_rho2(p, rho, out):
    """out = p / rho^2 (Pa m^6/kg^2), computed once per particle instead of once per pair."""
    for i in range(p.shape[0]):
        out[i] = p[i] / (rho[i] * rho[i])
    return out


@njit(cache=True, parallel=True, fastmath=True)
def pressure_acceleration(code, fscale, inv_h, x, pr, xs, prs, ms, start, pairs, per, acc):
    """acc[a] -= sum_b ms_b (pr_a + prs_b) x_ab F_ab  (m/s^2), pr = p/rho^2, F = (1/r) dW/dr = fscale shape_fac."""
    for i in prange(x.shape[0]):
        pa = pr[i]
        ax = 0.0
        ay = 0.0
        az = 0.0
        for k in range(start[i], start[i + 1]):
            j = pairs[k]
            dx, dy, dz = separation(x, i, xs, j, per)
            r = (dx * dx + dy * dy + dz * dz) ** 0.5
            s = ms[j] * (pa + prs[j]) * shape_fac(code, r * inv_h)
            ax -= s * dx
            ay -= s * dy
            az -= s * dz
        acc[i, 0] += fscale * ax
        acc[i, 1] += fscale * ay
        if x.shape[1] == 3:
            acc[i, 2] += fscale * az


@register
class PressureGradient(Effect):
    """Pressure force of weakly compressible SPH, symmetric form."""

    name = "pressure_gradient"
    phase = "forces"
    needs = ("fluid",)
    requires = ("fluid_neighbours",)
    fields = {"fluid": {"acceleration": "dim", "pressure": 1, "density": 1}}

    def run(self, state, t, dt):
        ctx = context(state)
        fl, f = ctx.fl, state.fluid
        code, _, fs, ih = kernel_args(fl)
        x = f["position"]
        pr = over_rho2(f["pressure"], f["density"], np.empty(f.count))
        pressure_acceleration(code, fs, ih, x, pr, x, pr, f["mass"], ctx.ff.start, ctx.ff.pairs, ctx.period,
                              f["acceleration"])
        if ctx.boundary is not None:
            b = ctx.boundary.ensure(state)
            prb = over_rho2(b["pressure"], b["density"], np.empty(b.count))
            pressure_acceleration(code, fs, ih, x, pr, b["position"], prb, b["mass"], ctx.fb.start, ctx.fb.pairs,
                                  ctx.period, f["acceleration"])
