"""The grains' reaction on the wall vertices: force- and moment-exact (what loads the structure).

A sphere sliding with spin over a floor of many small triangles crosses faces,
edges and vertices; every step the vertex forces it leaves in
``state.wall_loads`` must sum to minus the contact forces on the sphere, and
their moment about the origin must be minus the moment of those forces at the
points where they act on the sphere (q - delta/2 n: the lever of the sphere's
contact torque), both to round-off (1e-12 of the force and of |x| |F|).  The
sphere's own balance closes the loop: the moment the wall receives is minus
x_i x F + T of the sphere's wall loads (its force and torque accumulators, the
weight taken out).  With rolling resistance the sphere also feels a couple; its
reaction (normal vertex forces of zero sum) must close that balance too.
"""
import math

import numpy as np
import pytest

from particle_code.walls.shapes import plane_patch
from tests.dem.harness import make_case, material, simulation

R, RHO, K, G = 0.01, 2500.0, 1e5, 9.81
M = RHO * 4 / 3 * math.pi * R ** 3


@pytest.mark.parametrize("mu_roll", [0.0, 0.2], ids=["no-rolling-resistance", "rolling-resistance"])
def test_vertex_reactions_are_force_and_moment_exact(mu_roll):
    d0 = M * G / K
    rolling = {"rolling_resistance": {}} if mu_roll else {}
    case = make_case({"materials": [material(normal_stiffness=K, friction=0.3, restitution=0.5,
                                             rolling_friction=mu_roll)],
                      "spheres": [{"position": [-0.03, -0.02, R - 1.5 * d0], "radius": R, "material": "m",
                                   "velocity": [0.5, 0.3, 0.0], "angular_velocity": [2.0, -4.0, 5.0]}]},
                     {"grain_neighbours": {}, "linear_spring_dashpot": {}, "sphere_wall_contact": {},
                      "gravity": {"acceleration": [0.0, 0.0, -G]}, "dem_integrator": {}, **rolling},
                     end=0.03, dt=0.05 / math.sqrt(K / M), walls=True)
    floor = plane_patch([-0.05, -0.05, 0.0], [0.1, 0, 0], [0, 0.1, 0], 0.1 * R)
    sim = simulation(case, floor)
    worst = {"force": 0.0, "moment": 0.0, "sphere": 0.0, "couple": 0.0}
    kinds = set()
    g = sim.state.grains

    def check(s):
        walls = s.state.grains.dem.walls.contacts
        h, F = walls.hits, walls.force
        if h is None or len(h.sphere) == 0:
            return
        kinds.update(int(k) for k in h.kind)
        loads = s.state.wall_loads.force
        x = s.state.walls.vertices
        p = h.point - 0.5 * h.overlap[:, None] * h.normal
        scale_f = np.abs(F).sum()
        scale_m = np.linalg.norm(p, axis=1).max() * scale_f
        worst["force"] = max(worst["force"], np.abs(loads.sum(axis=0) + F.sum(axis=0)).max() / scale_f)
        moment = np.cross(x, loads).sum(axis=0)
        # without couples, the moment of -F at the points p; the rest is the rolling couples' reaction
        couple = np.abs(moment + np.cross(p, F).sum(axis=0)).max() / scale_m
        worst["couple"] = max(worst["couple"], couple)
        if not mu_roll:
            worst["moment"] = max(worst["moment"], couple)
        # the sphere's side: its force and torque accumulators hold the contact loads and the weight
        f_i = g["force"][0] - M * np.array([0.0, 0.0, -G])
        x_i = h.point[0] + (R - h.overlap[0]) * h.normal[0]  # where the contact saw the centre
        sphere = np.cross(x_i, f_i) + g["torque"][0]
        worst["sphere"] = max(worst["sphere"], np.abs(moment + sphere).max() / scale_m)

    sim.run(on_step=check)
    print(f"contact kinds seen {sorted(kinds)} (0 face, 1 edge, 2 vertex); worst relative errors {worst}")
    assert kinds >= {0, 1}
    assert worst["force"] < 1e-12
    assert worst["moment"] < 1e-12
    assert worst["sphere"] < 1e-12
    if mu_roll:
        assert worst["couple"] > 1e-6  # the couples are real and carried
