"""Energy terms of the granular system (J), for the budget probe.

kinetic    sum 1/2 m v^2 + 1/2 I omega^2 over free spheres + sum 1/2 M V^2 + 1/2 L_b.(L_b/I) over bodies
potential  -sum m g . x over all grains (members carry the body's mass at its centre of mass)
elastic    sum over active contacts of the laws' stored spring energy (normal + tangential)
dissipated cumulative work of dashpots, the tensile cut-off, friction slip and rolling resistance

Budget: kinetic + potential + elastic + dissipated = constant (the input).
"""
from __future__ import annotations

import numpy as np


def energy_terms(state) -> dict:
    """The terms at the time of the last force evaluation, in leapfrog's discrete form.

    After a step from t to t + dt the grains hold x(t + dt) and v(t + dt/2); the
    contact energies belong to x(t).  So the kinetic energy is 1/2 m v(t - dt/2) .
    v(t + dt/2) (for leapfrog the discrete work of the trapezoidal force equals the
    change of this product exactly) and the potential is taken at x(t) = x(t + dt) - v dt.
    Before any step (or without ``track_energy``) these reduce to 1/2 m v^2 and x.
    """
    g = state.grains
    d = g.dem
    d.track_energy = True
    free = g["body"] < 0
    v, w = g["velocity"], g["angular_velocity"]
    vp = v if d.velocity_prev is None else d.velocity_prev
    wp = w if d.angular_velocity_prev is None else d.angular_velocity_prev
    dt = d.dt
    v2 = np.einsum("ij,ij->i", vp, v)
    w2 = np.einsum("ij,ij->i", wp, w)
    kin = float(0.5 * np.sum((g["mass"] * v2 + g["inertia"] * w2)[free]))
    b = g.bodies
    if b.count:
        bv = b.velocity if d.body_velocity_prev is None else d.body_velocity_prev
        bl = b.L_body if d.body_L_prev is None else d.body_L_prev
        kin += float(0.5 * np.sum(b.mass * np.einsum("ij,ij->i", bv, b.velocity))
                     + 0.5 * np.sum(bl * b.L_body / b.inertia))
    grav = np.asarray(getattr(state, "gravity", np.zeros(3)), float)
    pot = float(-np.sum(g["mass"] * ((g["position"] - v * dt) @ grav)))
    terms = d.energy_terms
    elastic = float(sum(t.elastic_energy(state) for t in terms))
    dissipated = float(sum(t.dissipated for t in terms))
    return {"kinetic": kin, "potential": pot, "elastic": elastic, "dissipated": dissipated,
            "total": kin + pot + elastic + dissipated}
