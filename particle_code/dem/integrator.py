"""Effect ``dem_integrator``: symplectic Euler (leapfrog) for the grains and their rigid bodies.

Free spheres (body = -1), with F and T the accumulated force and torque at t:

    v += F/m dt,   x += v dt,   omega += T/I dt      (I = 2/5 m r^2, a sphere needs no attitude)

This is the kick-drift form of leapfrog (velocities live at half steps), second
order in positions and symplectic for conservative forces (Hairer, Lubich &
Wanner 2006, ch. VI.3).  Rigid bodies (clumps, blocks): member forces and torques
are summed at the centre of mass (``bodies.gather_member_loads``), the body is
kicked and drifted the same way and rotated with the torque-free splitting of
``bodies.advance_bodies``; then the members are placed from the body, and the
faces of wetted blocks (``fluid_solid.wet_blocks``) with it.

The stability limit of the step is the contact laws' (``max_time_step``); this
effect adds none.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from scene.effects import Effect, register

from .bodies import advance_bodies, gather_member_loads, place_members


@njit(cache=True, parallel=True)
def advance_spheres(idx, pos, vel, omega, force, torque, mass, inertia, dt):
    """Symplectic Euler for the spheres ``idx`` (see module doc); SI units."""
    for a in prange(idx.shape[0]):
        i = idx[a]
        im = dt / mass[i]
        ii = dt / inertia[i]
        for k in range(3):
            vel[i, k] += force[i, k] * im
            pos[i, k] += vel[i, k] * dt
            omega[i, k] += torque[i, k] * ii


@register
class DemIntegrator(Effect):
    """Symplectic Euler / leapfrog for free spheres, clumps and polyhedral blocks."""

    name = "dem_integrator"
    phase = "integrate"
    parameters = {}
    fields = {"grains": {"position": "dim", "velocity": "dim", "angular_velocity": 3, "force": "dim",
                         "torque": 3, "mass": 1, "inertia": 1}}
    needs = ("granular",)

    def setup(self, state):
        g = state.grains
        self.free = np.nonzero(g["body"] < 0)[0].astype(np.int64)
        self.bodies = g.bodies

    def run(self, state, t, dt):
        g = state.grains
        b = self.bodies
        d = g.dem
        if d.track_energy:
            # leapfrog's kinetic energy at t is 1/2 m v(t - dt/2) . v(t + dt/2) (energy.py)
            d.velocity_prev = g["velocity"].copy()
            d.angular_velocity_prev = g["angular_velocity"].copy()
            d.body_velocity_prev = b.velocity.copy()
            d.body_L_prev = b.L_body.copy()
            d.dt = dt
        advance_spheres(self.free, g["position"], g["velocity"], g["angular_velocity"], g["force"],
                        g["torque"], g["mass"], g["inertia"], dt)
        if b.count == 0:
            return
        gather_member_loads(b.members_start, b.members, g["position"], g["force"], g["torque"], b.position,
                            b.force, b.torque)
        # contact loads for probes: total minus the body force (gravity) the members carried
        grav = np.asarray(getattr(state, "gravity", np.zeros(3)), float)
        np.subtract(b.force, b.mass[:, None] * grav[None, :], out=b.contact_force)
        b.contact_torque[:] = b.torque
        advance_bodies(b.position, b.velocity, b.quat, b.L_body, b.inertia, b.mass, b.force, b.torque, dt)
        place_members(b.members_start, b.members, g["body_offset"], b.position, b.velocity, b.quat, b.L_body,
                      b.inertia, g["position"], g["velocity"], g["angular_velocity"])
        if d.wet_blocks is not None:
            d.wet_blocks.move(state)    # the faces the fluid sees go with their blocks
        b.force[:] = 0.0
        b.torque[:] = 0.0
