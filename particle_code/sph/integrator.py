"""Time integration of the fluid set (effect ``leapfrog``), one rate evaluation per step.

Kick-drift leapfrog (symplectic Euler; the velocity is the half-step velocity
of the leapfrog scheme, so for a fixed dt it is the Verlet / leapfrog method,
second order and symplectic for position-dependent forces; Hairer, Lubich &
Wanner 2003, Acta Numerica 12:399, eq. 1.5)::

    v^{n+1}   = v^n + dt a^n
    x^{n+1}   = x^n + dt v^{n+1}
    rho^{n+1} = rho^n + dt (d rho/dt)^n

with a^n (m/s^2) and (d rho/dt)^n (kg/(m^3 s)) from this step's rate phases.

Together with ``tait_eos`` (pressure from rho^n + dt (d rho/dt)^n, the density
this step stores) one step is, read from one rate evaluation to the next, the
symplectic Euler map

    v' = v + dt a(x, rho),   x' = x + dt v',   rho' = rho + dt D(x', v')

in which position and density are both advanced with the velocity that moved
the particles, and the force uses the advanced density: first order, symplectic
for the conservative part, non-dissipative for the acoustic (rho, v) pair
(stable for c0 dt/h < 2).  A two-evaluation scheme (DualSPHysics's symplectic
predictor-corrector) was not needed: the validation cases pass with this one,
and the slow growth of a near-wall mode in the hydrostatic box at low
artificial viscosity was the same with dt / 2.5 (so not a time-integration error).
Positions on periodic axes are wrapped into [origin, origin + period).
Raw time-step limit: sqrt(h / |a|max) (Monaghan 1992, ARAA 30:543, sec. 10),
with |a|max from the last step (gravity before the first).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from scene.effects import Effect, register

from .neighbour_search import context


# Serial on purpose (as tait_pressure): memory-bound, cheaper than a thread-pool launch.
@njit(cache=True, fastmath=True)
def kick_drift(x, v, rho, a, drho, dt, origin, period):
    """In place: v += dt a; x += dt v; rho += dt drho; wrap x on periodic axes. Returns max |a|^2."""
    n, dim = x.shape
    amax = 0.0
    for i in range(n):
        s = 0.0
        for k in range(dim):
            v[i, k] += dt * a[i, k]
            x[i, k] += dt * v[i, k]
            s += a[i, k] * a[i, k]
            if period[k] > 0.0:
                x[i, k] = origin[k] + (x[i, k] - origin[k]) % period[k]
        rho[i] += dt * drho[i]
        amax = max(amax, s)
    return amax


@register
class Leapfrog(Effect):
    """Symplectic kick-drift integration of fluid velocity, position and density."""

    name = "leapfrog"
    phase = "integrate"
    needs = ("fluid",)
    fields = {"fluid": {"position": "dim", "velocity": "dim", "density": 1, "acceleration": "dim",
                        "density_rate": 1}}

    def setup(self, state):
        fl = context(state).fl
        self.amax = float(np.linalg.norm(fl.gravity))

    def run(self, state, t, dt):
        fl = context(state).fl
        f = state.fluid
        a2 = kick_drift(f["position"], f["velocity"], f["density"], f["acceleration"], f["density_rate"], dt,
                        fl.periodic_origin, fl.period)
        self.amax = float(np.sqrt(a2))

    def max_time_step(self, state):
        fl = context(state).fl
        return float(np.sqrt(fl.h / self.amax)) if self.amax > 0 else float("inf")
