"""DEM cases of the accuracy/cost study: contact laws against their closed forms, a block sliding on an incline.

==================  =====================================  ===========================================
case                methods                                error (target), resolution
==================  =====================================  ===========================================
dem_restitution     linear spring-dashpot, e = 0.5:         |e_num / e_ref - 1|, e_ref = exp(-pi zeta /
                    sphere on a wall; sphere on sphere     sqrt(1 - zeta^2)) (1 %); dt = t_c / N
dem_hertz           Hertz head-on, undamped                 |delta_max / delta_Hertz - 1| (2 %); dt = t_H / N
dem_incline         polyhedral block on a 17.7 deg          |a / g (sin theta - mu cos theta) - 1| (1 %);
                    incline, mu = 0.3 (its case file)       time.cfl of the contact limit
==================  =====================================  ===========================================

The contact cases are built as tests/dem/test_contact_laws.py builds them (no gravity: the
closed forms are for a free impact); the ladder is the time step as a fraction of the contact
time, the only resolution a contact has.
"""
from __future__ import annotations

import math
import time

import numpy as np

from tests.dem.harness import make_case, material, simulation

from . import Study

R, RHO, K = 0.01, 2500.0, 1e5
M = RHO * 4 / 3 * math.pi * R ** 3
E_YOUNG, NU = 1e8, 0.3
RESTITUTION = 0.5
INCLINE_DEG, INCLINE_MU = 17.7, 0.3


def timed_run(sim, overlap) -> tuple[np.ndarray, float]:
    """Overlap (m) after every step of a run to its end, and the wall time of the run (s)."""
    d = [overlap(sim)]
    sim.advance(sim.time_step())     # untimed: numba's cached kernels loaded
    d.append(overlap(sim))
    start = time.perf_counter()
    sim.run(on_step=lambda s: d.append(overlap(s)))
    return np.array(d), time.perf_counter() - start


def restitution(method: str, res: str) -> dict:
    from particle_code.dem.materials import damping_ratio
    from particle_code.walls.shapes import plane_patch

    zeta = damping_ratio(RESTITUTION)
    wall = method == "sphere on a wall"
    m_star = M if wall else M / 2
    tc = math.pi / (math.sqrt(K / m_star) * math.sqrt(1 - zeta ** 2))
    v0, gap = 0.5, 0.2 * 0.5 * tc
    mat = material(restitution=RESTITUTION, normal_stiffness=K, friction=0.0)
    if wall:
        spheres = [{"position": [0.0, 0.0, R + gap], "radius": R, "material": "m", "velocity": [0.0, 0.0, -v0]}]
        effects = {"grain_neighbours": {}, "linear_spring_dashpot": {}, "sphere_wall_contact": {}, "dem_integrator": {}}
    else:
        spheres = [{"position": [0.0, 0.0, 0.0], "radius": R, "material": "m", "velocity": [0.5 * v0, 0.0, 0.0]},
                   {"position": [2 * R + gap, 0.0, 0.0], "radius": R, "material": "m",
                    "velocity": [-0.5 * v0, 0.0, 0.0]}]
        effects = {"grain_neighbours": {}, "linear_spring_dashpot": {}, "dem_integrator": {}}
    case = make_case({"materials": [mat], "spheres": spheres}, effects, end=gap / v0 + 1.3 * tc,
                     dt=tc / int(res.split("/")[1]), walls=wall)
    sim = simulation(case, plane_patch([-0.05, -0.05, 0.0], [0.1, 0, 0], [0, 0.1, 0], 0.1) if wall else None)
    g = sim.state.grains
    _, wall_s = timed_run(sim, lambda s: 0.0)
    v = g["velocity"]
    e_num = v[0, 2] / v0 if wall else (v[1, 0] - v[0, 0]) / v0
    e_ref = math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2))
    return {"error": abs(e_num / e_ref - 1), "size": g.count, "size_kind": "particles", "steps": sim.state.steps,
            "wall_s": wall_s, "restitution": e_num}


def hertz(method: str, res: str) -> dict:
    v = 1.0
    mat = material(young_modulus=E_YOUNG, poisson_ratio=NU, restitution=1.0)
    case = make_case({"materials": [mat], "spheres": [
        {"position": [0.0, 0.0, 0.0], "radius": R, "material": "m", "velocity": [0.5 * v, 0.0, 0.0]},
        {"position": [2 * R + 1e-5, 0.0, 0.0], "radius": R, "material": "m", "velocity": [-0.5 * v, 0.0, 0.0]}]},
        {"grain_neighbours": {}, "hertz_mindlin": {}, "dem_integrator": {}}, end=1.0)
    e_star, m_star, r_star = E_YOUNG / (2 * (1 - NU ** 2)), M / 2, R / 2
    d_ref = (15 * m_star * v ** 2 / (16 * e_star * math.sqrt(r_star))) ** 0.4
    t_hz = 2.87 * (m_star ** 2 / (r_star * e_star ** 2 * v)) ** 0.2
    case["time"]["end"] = 1e-5 / v + 1.2 * t_hz
    case["time"]["dt"] = t_hz / int(res.split("/")[1])
    sim = simulation(case)
    x = sim.state.grains["position"]
    d, wall_s = timed_run(sim, lambda s: 2 * R - (x[1, 0] - x[0, 0]))
    return {"error": abs(d.max() / d_ref - 1), "size": 2, "size_kind": "particles", "steps": sim.state.steps,
            "wall_s": wall_s}


def incline(method: str, res: str) -> dict:
    from particle_code.program import Simulation
    from tests.sph.harness import CASES, load

    sim = Simulation(load(CASES / "dem_block_incline.toml", [f"time.cfl={res.split('=')[1]}"]))
    _, wall_s = timed_run(sim, lambda s: 0.0)
    series = sim.timeseries.arrays()
    t, v = series["time"], series["block_velocity"][:, 0]
    late = t > 0.5 * t[-1]                 # sliding steadily once the drop onto the floor has settled
    a = np.polyfit(t[late], v[late], 1)[0]
    th = math.radians(INCLINE_DEG)
    a_ref = 9.81 * (math.sin(th) - INCLINE_MU * math.cos(th))
    return {"error": abs(a / a_ref - 1), "size": sim.state.grains.count, "size_kind": "particles",
            "steps": sim.state.steps, "wall_s": wall_s, "acceleration_m_s2": a}


CONTACT_LADDER = [(f"t_c/{n}", 1.0 / n) for n in (20, 40, 80, 160)]
STUDIES = [
    Study("dem_restitution", "Normal impact, linear spring-dashpot (e = 0.5)",
          "|e_num / e_ref - 1|", 0.01, ["sphere on a wall", "sphere on sphere"], CONTACT_LADDER, restitution,
          resolution_unit="contact times"),
    Study("dem_hertz", "Hertz head-on impact (undamped)", "|delta_max / delta_Hertz - 1|", 0.02,
          ["Hertz-Mindlin"], CONTACT_LADDER, hertz, resolution_unit="contact times"),
    Study("dem_incline", "Polyhedral block sliding down a 17.7 deg incline (mu = 0.3)",
          "|a / g (sin theta - mu cos theta) - 1| over the second half of 0.1 s", 0.01, ["linear spring-dashpot"],
          [(f"cfl={c}", c) for c in (0.4, 0.2, 0.1, 0.05)], incline, resolution_unit="of the contact limit"),
]
