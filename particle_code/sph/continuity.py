"""Continuity equation for the density rate (effect ``continuity_density``).

    d rho_a/dt = sum_b m_b (v_a - v_b) . grad_a W_ab          (Monaghan 1992, ARAA 30:543, eq. 2.8)

in kg/(m^3 s), summed over fluid neighbours and, with ``particle_walls``, over
wall particles with their prescribed velocity (Adami, Hu & Adams 2012, JCP
231:7057, eq. 6).  Adds into the fluid ``density_rate`` accumulator.
"""
from __future__ import annotations

from numba import njit, prange

from scene.effects import Effect, register

from .neighbour_search import context
from .kernels import shape_fac
from .pairs import kernel_args, relative, separation


@njit(cache=True, parallel=True, fastmath=True)
def continuity_rate(code, fscale, inv_h, x, v, xs, vs, ms, start, pairs, per, out):
    """out[a] += sum_b ms[b] (v_a - v_b).x_ab (1/r dW/dr)  (kg/(m^3 s)).

    (1/r) dW/dr = fscale shape_fac(code, r/h) (``kernels.Kernel.scales``); pairs
    beyond the support (a Verlet skin) contribute 0."""
    for i in prange(x.shape[0]):
        acc = 0.0
        for k in range(start[i], start[i + 1]):
            j = pairs[k]
            dx, dy, dz = separation(x, i, xs, j, per)
            r = (dx * dx + dy * dy + dz * dz) ** 0.5
            wx, wy, wz = relative(v, i, vs, j)
            acc += ms[j] * shape_fac(code, r * inv_h) * (wx * dx + wy * dy + wz * dz)
        out[i] += fscale * acc


@register
class ContinuityDensity(Effect):
    """Density rate from the continuity equation (Monaghan 1992)."""

    name = "continuity_density"
    phase = "density"
    needs = ("fluid",)
    requires = ("fluid_neighbours",)
    fields = {"fluid": {"density_rate": 1, "velocity": "dim", "density": 1}}

    def run(self, state, t, dt):
        ctx = context(state)
        fl, f = ctx.fl, state.fluid
        code, _, fs, ih = kernel_args(fl)
        x, v = f["position"], f["velocity"]
        continuity_rate(code, fs, ih, x, v, x, v, f["mass"], ctx.ff.start, ctx.ff.pairs, ctx.period,
                        f["density_rate"])
        if ctx.boundary is not None:
            b = ctx.boundary.pset
            continuity_rate(code, fs, ih, x, v, b["position"], b["velocity"], b["mass"], ctx.fb.start,
                            ctx.fb.pairs, ctx.period, f["density_rate"])
