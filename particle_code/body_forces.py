"""Body forces on every particle set: gravity and base excitation.

Both add an acceleration (m/s^2) into the fluid set's ``acceleration`` and the
corresponding force m*a (N) into the grains set's ``force`` accumulator.
Base excitation acts in the frame of the tank base: the body force per unit
mass is -a_g(t) (DESIGN.md, "Seismic excitation").
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from scene.effects import Effect, register
from scene.excitation import PARAMETERS as EXCITATION_PARAMETERS
from scene.schema import Vector


# Serial on purpose (as the integrators): a memory-bound sweep is cheaper than waking the
# thread pool (the parallel form took 6.5 ms a step for 62k particles on the shared 2 cores).
@njit(cache=True)
def add_uniform_acceleration(acceleration, a):
    """acceleration[i] += a for every particle (m/s^2)."""
    for i in range(acceleration.shape[0]):
        for k in range(acceleration.shape[1]):
            acceleration[i, k] += a[k]


@njit(cache=True, parallel=True)
def add_uniform_body_force(force, mass, a):
    """force[i] += mass[i] * a (N)."""
    for i in prange(force.shape[0]):
        for k in range(force.shape[1]):
            force[i, k] += mass[i] * a[k]


def _apply(state, a: np.ndarray) -> None:
    if state.fluid is not None:
        add_uniform_acceleration(state.fluid["acceleration"], a)
    if state.grains is not None:
        add_uniform_body_force(state.grains["force"], state.grains["mass"], a)


@register
class Gravity(Effect):
    """Uniform gravity g (m/s^2) on all particles; default -9.81 along the vertical (last) axis."""

    name = "gravity"
    phase = "forces"
    parameters = {"acceleration": Vector(default=None, length="dim", unit="m/s^2",
                                         doc="gravity vector; default 9.81 m/s^2 downwards along the last axis")}
    fields = {"fluid": {"acceleration": "dim"}, "grains": {"force": "dim"}}

    def __init__(self, params, case):
        super().__init__(params, case)
        dim = case["case"]["dimension"]
        g = params["acceleration"]
        self.g = np.array(g, dtype=float) if g is not None else np.eye(dim)[dim - 1] * -9.81

    def setup(self, state):
        state.gravity = self.g

    def run(self, state, t, dt):
        _apply(state, self.g)


@register
class BaseExcitation(Effect):
    """Ground acceleration a_g(t) of the base; particles feel -a_g(t) in the base frame."""

    name = "base_excitation"
    program = "both"
    phase = "forces"
    parameters = EXCITATION_PARAMETERS
    fields = {"fluid": {"acceleration": "dim"}, "grains": {"force": "dim"}}

    def run(self, state, t, dt):
        _apply(state, -state.ground_motion(t))   # the state's GroundMotion, read from these parameters
