"""Rigid bodies: torque-free clump and polyhedral block, block sliding threshold on an incline.

References (VALIDATION.md, DEM):
- torque-free asymmetric clump and polyhedral block: angular momentum and kinetic energy
  conserved, drift < 1e-6 relative over 1e4 steps;
- polyhedral block on an incline: slides only when tan(theta) > mu; threshold within 1 degree.
"""
import math

import numpy as np
import pytest

from tests.dem.harness import make_case, material, simulation
from particle_code.walls.shapes import plane_patch

STEPS = 10_000


def _free_rotation(granular, dt):
    case = make_case(granular, {"dem_integrator": {}}, end=1.0, dt=dt, max_steps=STEPS)
    sim = simulation(case)
    b = sim.state.grains.bodies
    L0 = b.angular_momentum()[0].copy()
    E0 = b.kinetic_energy()
    dL, dE = 0.0, 0.0
    for _ in range(STEPS):
        sim.advance(dt)
        dL = max(dL, np.linalg.norm(b.angular_momentum()[0] - L0) / np.linalg.norm(L0))
        dE = max(dE, abs(b.kinetic_energy() / E0 - 1))
    return sim, dL, dE


def test_torque_free_asymmetric_clump():
    members = [{"offset": [0.0, 0.0, 0.0], "radius": 0.01}, {"offset": [0.015, 0.0, 0.0], "radius": 0.008},
               {"offset": [0.0, 0.012, 0.004], "radius": 0.006}, {"offset": [-0.004, -0.003, 0.011], "radius": 0.005}]
    g = {"materials": [material()],
         "clumps": [{"position": [0.0, 0.0, 0.0], "material": "m", "members": members,
                     "angular_velocity": [3.0, 10.0, -4.0], "velocity": [0.1, 0.0, 0.0]}]}
    sim, dL, dE = _free_rotation(g, 1e-4)
    b = sim.state.grains.bodies
    I = b.inertia[0]
    print(f"clump: principal moments {I}, |omega| dt = {np.linalg.norm([3, 10, -4]) * 1e-4:.1e}, "
          f"max rel. drift over {STEPS} steps: L {dL:.2e}, E {dE:.2e}")
    assert len(set(np.round(I / I.max(), 3))) == 3        # asymmetric top: the hard case
    assert dL < 1e-6 and dE < 1e-6
    # members ride with the body: their distances from the centre are unchanged
    pos = sim.state.grains["position"]
    off = sim.state.grains["body_offset"]
    assert np.allclose(np.linalg.norm(pos - b.position[0], axis=1), np.linalg.norm(off, axis=1), atol=1e-12)


def test_torque_free_polyhedral_block():
    g = {"materials": [material()],
         "blocks": [{"position": [0.0, 0.0, 0.0], "material": "m", "size": [0.04, 0.025, 0.01],
                     "orientation": [math.cos(0.3), math.sin(0.3) * 0.6, 0.0, math.sin(0.3) * 0.8],
                     "angular_velocity": [2.0, -7.0, 12.0]}]}
    sim, dL, dE = _free_rotation(g, 1e-4)
    I = sim.state.grains.bodies.inertia[0]
    m = 2500 * 0.04 * 0.025 * 0.01
    ref = np.sort(m / 12 * np.array([0.025 ** 2 + 0.01 ** 2, 0.04 ** 2 + 0.01 ** 2, 0.04 ** 2 + 0.025 ** 2]))
    print(f"block: moments {I} (exact {ref}), max rel. drift over {STEPS} steps: L {dL:.2e}, E {dE:.2e}")
    assert np.allclose(np.sort(I), ref, rtol=1e-12)
    assert dL < 1e-6 and dE < 1e-6


def _block_on_incline(theta_deg, mu, end=0.1):
    th = math.radians(theta_deg)
    K = 1e5
    size = [0.04, 0.03, 0.02]
    m = 2500 * np.prod(size)
    rc = 0.02 * 0.02
    d0 = m * 9.81 * math.cos(th) / (4 * K)
    g = {"materials": [material(normal_stiffness=K, friction=mu, restitution=0.3)],
         "blocks": [{"position": [0.0, 0.0, 0.5 * size[2] - d0], "material": "m", "size": size}]}
    case = make_case(g, {"linear_spring_dashpot": {}, "grain_neighbours": {}, "sphere_wall_contact": {},
                         "block_contact": {}, "dem_integrator": {},
                         "gravity": {"acceleration": [9.81 * math.sin(th), 0.0, -9.81 * math.cos(th)]}},
                     end=end, walls=True)
    floor = plane_patch([-0.5, -0.1, 0.0], [1.0, 0, 0], [0, 0.2, 0], 0.02)
    sim = simulation(case, floor)
    sim.run()
    b = sim.state.grains.bodies
    return b.position[0, 0], b.velocity[0, 0], rc


@pytest.mark.parametrize("mu", [0.3, 0.6])
def test_block_sliding_threshold(mu):
    crit = math.degrees(math.atan(mu))
    end = 0.1
    x_below, v_below, _ = _block_on_incline(crit - 1.0, mu, end)
    x_above, v_above, _ = _block_on_incline(crit + 1.0, mu, end)
    th = math.radians(crit + 1.0)
    a_ref = 9.81 * (math.sin(th) - mu * math.cos(th))
    print(f"mu={mu}: threshold {crit:.2f} deg; at -1 deg: x={x_below:.2e} m v={v_below:.2e} m/s; "
          f"at +1 deg: v={v_above:.4e} m/s (sliding a*t = {a_ref * end:.4e})")
    assert abs(v_below) < 1e-4 and abs(x_below) < 1e-4        # holds
    assert v_above > 0.5 * a_ref * end                         # slides


def test_sphere_hits_free_block_conserves_momentum():
    """A sphere strikes a free polyhedral block off-centre through the block_contact faces and a
    clump's member: linear and angular momentum (about the origin) of the whole system are
    conserved (action = reaction at the contact point)."""
    mats = [material(normal_stiffness=1e5, friction=0.4, restitution=0.6)]
    g = {"materials": mats,
         "spheres": [{"position": [-0.03, 0.004, 0.006], "radius": 0.005, "material": "m",
                      "velocity": [1.0, 0.0, 0.0], "angular_velocity": [0.0, 0.0, 30.0]}],
         "blocks": [{"name": "b", "position": [0.0, 0.0, 0.0], "material": "m", "size": [0.03, 0.02, 0.02]}],
         "clumps": [{"name": "c", "position": [0.0, 0.0, 0.03], "material": "m", "velocity": [0.0, 0.0, -0.5],
                     "members": [{"offset": [0.0, 0.0, 0.0], "radius": 0.006},
                                 {"offset": [0.008, 0.0, 0.002], "radius": 0.004}]}]}
    case = make_case(g, {"grain_neighbours": {}, "linear_spring_dashpot": {}, "block_contact": {},
                         "dem_integrator": {}}, end=0.04)
    sim = simulation(case)
    gr = sim.state.grains
    b = gr.bodies

    def momenta():
        free = gr["body"] < 0
        p = (gr["mass"][free, None] * gr["velocity"][free]).sum(0) + (b.mass[:, None] * b.velocity).sum(0)
        L = (np.cross(gr["position"][free], gr["mass"][free, None] * gr["velocity"][free]).sum(0)
             + (gr["inertia"][free, None] * gr["angular_velocity"][free]).sum(0)
             + np.cross(b.position, b.mass[:, None] * b.velocity).sum(0) + b.angular_momentum().sum(0))
        return p, L
    p0, L0 = momenta()
    sim.run()
    p1, L1 = momenta()
    hit = np.linalg.norm(b.velocity[1])
    print(f"block speed after impact {hit:.4f} m/s; |dp| {np.linalg.norm(p1 - p0):.2e}, |dL| {np.linalg.norm(L1 - L0):.2e}")
    assert hit > 0.05                      # the block was struck
    assert np.linalg.norm(p1 - p0) < 1e-12 * (1 + np.linalg.norm(p0))
    assert np.linalg.norm(L1 - L0) < 1e-10
