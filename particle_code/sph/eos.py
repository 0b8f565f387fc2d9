"""Tait equation of state (effect ``tait_eos``).

    p = B [(rho*/rho0)^7 - 1] + p_b,   B = rho0 c0^2 / 7         (Monaghan 1994, JCP 110:399, eq. 3.3; Batchelor 1967)

evaluated at the end-of-step density rho* = rho^n + dt (d rho/dt)^n, the value
``leapfrog`` will store.  Why: with one rate evaluation a step, forces from
rho^n and a density advanced with v^n make the (density, velocity) update an
explicit Euler step of the acoustic oscillator, which grows (a 2D column blows
up in ~300 steps); with rho* the pair is updated as symplectic Euler (density
first, then velocity), stable for c0 dt / h < 2 and non-dissipative.

p in Pa, rho in kg/m^3, c0 in m/s (``[fluid] sound_speed`` or 10 x expected_max_speed).
Time-step limit (raw, before ``time.cfl``): h / (c0 + |v|max)  (Monaghan 1992, ARAA 30:543, sec. 10).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from scene.effects import Effect, register
from scene.schema import Float, FloatOrName

from .neighbour_search import context


# Serial on purpose: a few flops per particle cost less than waking the thread
# pool (measured ~1 ms a call on the shared machine, more than 1e5 particles take).
@njit(cache=True, fastmath=True)
def tait_pressure(rho, drho, dt, rho0, B, background, clipped, floor, p):
    """p[a] = B (((rho_a + dt drho_a)/rho0)^7 - 1) + background (Pa), with ``clipped`` not below
    ``floor`` (Pa)."""
    inv = 1.0 / rho0
    for i in range(rho.shape[0]):
        s = (rho[i] + dt * drho[i]) * inv
        s2 = s * s
        p[i] = B * (s2 * s2 * s2 * s - 1.0) + background
        if clipped and p[i] < floor:
            p[i] = floor
    return p


@njit(cache=True)
def max_speed(v):
    """max_a |v_a| (m/s)."""
    best = 0.0
    for i in range(v.shape[0]):
        s = 0.0
        for k in range(v.shape[1]):
            s += v[i, k] * v[i, k]
        best = max(best, s)
    return np.sqrt(best)


@register
class TaitEOS(Effect):
    """Weakly compressible pressure from density (Tait, gamma = 7)."""

    name = "tait_eos"
    phase = "pressure"
    needs = ("fluid",)
    parameters = {"background_pressure": Float(default=0.0, min=0.0, unit="Pa",
                                               doc="constant added to p (a uniform p has no force)"),
                  "minimum_pressure": FloatOrName(default="none", names=("none",), unit="Pa",
                                                  doc="lowest pressure the liquid takes (a tension cut-off; "
                                                      "0 with no background: no tension); none: Tait's -B")}
    fields = {"fluid": {"pressure": 1, "density": 1, "density_rate": 1}}

    def run(self, state, t, dt):
        fl = context(state).fl
        f = state.fluid
        floor = self.params["minimum_pressure"]
        clipped = floor != "none"
        tait_pressure(f["density"], f["density_rate"], dt, fl.rho0, fl.B, fl.background_pressure, clipped,
                      float(floor) if clipped else 0.0, f["pressure"])

    def max_time_step(self, state):
        fl = context(state).fl
        return fl.h / (fl.c0 + max_speed(state.fluid["velocity"]))
