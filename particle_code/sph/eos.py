"""Tait equation of state (effect ``tait_eos``).

    p = B [(rho*/rho0)^7 - 1] + p_b,   B = rho0 c0^2 / 7         (Monaghan 1994, JCP 110:399, eq. 3.3; Batchelor 1967)

evaluated at the end-of-step density rho* = rho^n + dt (d rho/dt)^n, the value
``leapfrog`` will store.  Why: with one rate evaluation a step, forces from
rho^n and a density advanced with v^n make the (density, velocity) update an
explicit Euler step of the acoustic oscillator, which grows (a 2D column blows
up in ~300 steps); with rho* the pair is updated as symplectic Euler (density
first, then velocity), stable for c0 dt / h < 2 and non-dissipative.

With ``minimum_pressure`` p_min the pressure is cut off there (no tension below
it).  A liquid at its cut-off separates instead of stretching; with
``density_floor`` the density does the same: it does not fall below the density
of p_min, rho_min = rho0 ((p_min - p_b)/B + 1)^(1/7) (the step's rate is limited
so that rho* = rho_min).  Why: without it a particle thrown off the bulk goes on
integrating the divergence of a separating spray, its density drifts to a
fraction of rho0 (0.24 rho0 in the 4 x 2D dam break), and when it lands it
takes no pressure until it is compressed back (tests/hard_cases/test_sph_violent.py).

p in Pa, rho in kg/m^3, c0 in m/s (``[fluid] sound_speed`` or 10 x expected_max_speed).
Time-step limit (raw, before ``time.cfl``): h / (c0 + |v|max)  (Monaghan 1992, ARAA 30:543, sec. 10).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from scene.effects import Effect, register
from scene.schema import Bool, Float, FloatOrName

from .constants import fluid_constants
from .neighbour_search import context


# Serial on purpose: a few flops per particle cost less than waking the thread
# pool (measured ~1 ms a call on the shared machine, more than 1e5 particles take).
@njit(cache=True, fastmath=True)
def tait_pressure(rho, drho, dt, rho0, B, background, clipped, floor, rho_floor, p):
    """p[a] = B (((rho_a + dt drho_a)/rho0)^7 - 1) + background (Pa), with ``clipped`` not below
    ``floor`` (Pa); where rho* = rho_a + dt drho_a < ``rho_floor`` (kg/m^3; -inf: none), drho_a is
    set so that rho* = rho_floor."""
    inv = 1.0 / rho0
    for i in range(rho.shape[0]):
        r = rho[i] + dt * drho[i]
        if r < rho_floor:
            drho[i] = (rho_floor - rho[i]) / dt
            r = rho_floor
        s = r * inv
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


def density_floor(case: dict) -> float:
    """rho_min = rho0 ((p_min - p_b)/B + 1)^(1/7) (kg/m^3) of ``effects.tait_eos.minimum_pressure``;
    NaN where p_min is at or below Tait's lowest pressure p_b - B (no density has it)."""
    fl = fluid_constants(case)
    ratio = (float(case["effects"]["tait_eos"]["minimum_pressure"]) - fl.background_pressure) / fl.B + 1.0
    return fl.rho0 * ratio ** (1.0 / 7.0) if ratio > 0.0 else float("nan")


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
                                                      "0 with no background: no tension); none: Tait's -B"),
                  "density_floor": Bool(default=False,
                                        doc="with minimum_pressure: the density does not fall below that "
                                            "pressure's (the liquid separates instead of stretching)")}
    fields = {"fluid": {"pressure": 1, "density": 1, "density_rate": 1}}

    def __init__(self, params, case):
        super().__init__(params, case)
        self.rho_floor = density_floor(case) if params["density_floor"] else -np.inf    # kg/m^3

    def run(self, state, t, dt):
        fl = context(state).fl
        f = state.fluid
        floor = self.params["minimum_pressure"]
        clipped = floor != "none"
        tait_pressure(f["density"], f["density_rate"], dt, fl.rho0, fl.B, fl.background_pressure, clipped,
                      float(floor) if clipped else 0.0, self.rho_floor, f["pressure"])

    def max_time_step(self, state):
        fl = context(state).fl
        return fl.h / (fl.c0 + max_speed(state.fluid["velocity"]))
