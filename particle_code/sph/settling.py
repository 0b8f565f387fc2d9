"""Damped start of a settling run (effect ``settling_damping``).

A fluid set up on a lattice with the hydrostatic density field is close to,
but not exactly at, the equilibrium of the discrete SPH system (the lattice
is cut by curved walls, the kernel's discrete gradient moment differs from
the identity by 0-3 %, the free surface truncates the sums).  Released
undamped, the difference starts acoustic modes of the column that weakly
compressible SPH damps only slowly (artificial viscosity damps the lowest
mode of a 0.1 m column at about 0.3 /s).  This effect adds a velocity
damping during the first ``duration`` seconds only::

    dv_a/dt += -zeta(t) v_a,   zeta(t) = rate (1 + cos(pi t / duration)) / 2   for t < duration,
                               zeta(t) = 0                                      after

(m/s^2, rate in 1/s), the dynamic relaxation used to reach a discrete
equilibrium (Day 1965; in SPH e.g. the "damping" phase of the initial state in
Adami, Hu & Adams 2012, JCP 231:7057, sec. 4.1, there by ramping gravity).
The cosine switches the damping off without a jolt; after ``duration`` the
run is undamped physics, so that a test measuring after ``duration`` (plus a
free interval) measures the fluid, not the damping.  The damping force acts
on the fluid alone (it is not a wall force and is not in the wall loads); the
wall reaction then equals the weight only once the fluid is at rest, which is
what settling reaches.

Raw time-step limit 1/rate (explicit damping is stable for rate dt < 2).
"""
from __future__ import annotations

import math

from numba import njit, prange

from scene.effects import Effect, register
from scene.schema import Float


@njit(cache=True, parallel=True)
def add_damping(zeta, v, acc):
    """acc[a] += -zeta v[a]  (m/s^2)."""
    n, dim = v.shape
    for i in prange(n):
        for d in range(dim):
            acc[i, d] -= zeta * v[i, d]


def damping_rate(rate: float, duration: float, t: float) -> float:
    """zeta(t) (1/s): rate (1 + cos(pi t/duration))/2 before ``duration``, 0 after."""
    if t >= duration:
        return 0.0
    return rate * 0.5 * (1.0 + math.cos(math.pi * t / duration))


@register
class SettlingDamping(Effect):
    """Velocity damping during the first seconds of a settling run, switched off smoothly."""

    name = "settling_damping"
    phase = "forces"
    needs = ("fluid",)
    parameters = {
        "rate": Float(positive=True, unit="1/s",
                      doc="damping rate at t = 0; about twice the lowest acoustic angular frequency "
                          "pi c0 / (2 H) of the column damps it critically"),
        "duration": Float(positive=True, unit="s", doc="time at which the damping has ramped to zero"),
    }
    fields = {"fluid": {"acceleration": "dim", "velocity": "dim"}}

    def run(self, state, t, dt):
        zeta = damping_rate(self.params["rate"], self.params["duration"], t)
        if zeta > 0.0:
            add_damping(zeta, state.fluid["velocity"], state.fluid["acceleration"])

    def max_time_step(self, state):
        return 1.0 / self.params["rate"]
