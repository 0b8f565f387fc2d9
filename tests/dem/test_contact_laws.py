"""Normal impact: linear spring-dashpot restitution and contact time, Hertz maximum overlap.

References (VALIDATION.md, DEM):
- linear: e = exp(-pi zeta / sqrt(1 - zeta^2)), t_c = pi / (omega0 sqrt(1 - zeta^2)), omega0 = sqrt(k/m*),
  within 1 %;
- Hertz head-on: delta_max = (15 m* v^2 / (16 E* sqrt(R*)))^(2/5) (v the approach speed), within 2 %.
"""
import math

import numpy as np
import pytest

from tests.dem.harness import make_case, material, simulation
from particle_code.dem.materials import damping_ratio
from particle_code.walls.shapes import plane_patch

R = 0.01
RHO = 2500.0
K = 1e5
M = RHO * 4 / 3 * math.pi * R ** 3


def _zero_crossings(t, d):
    """Times where d(t) crosses zero upwards and downwards (linear interpolation)."""
    s = np.sign(d)
    up = np.nonzero((s[:-1] <= 0) & (s[1:] > 0))[0]
    down = np.nonzero((s[:-1] > 0) & (s[1:] <= 0))[0]
    f = lambda k: t[k] - d[k] * (t[k + 1] - t[k]) / (d[k + 1] - d[k])
    return [f(k) for k in up], [f(k) for k in down]


def _run(sim, overlap_of, steps_after=5):
    ts, ds = [0.0], [overlap_of(sim)]
    sim.run(on_step=lambda s: (ts.append(s.state.t), ds.append(overlap_of(s))))
    return np.array(ts), np.array(ds)


@pytest.mark.parametrize("e", [0.9, 0.5, 0.1])
def test_sphere_wall_restitution_and_contact_time(e):
    zeta = damping_ratio(e)
    omega0 = math.sqrt(K / M)            # rigid wall: m* = m
    tc = math.pi / (omega0 * math.sqrt(1 - zeta ** 2))
    v0 = 0.5
    gap = 0.2 * v0 * tc
    case = make_case({"materials": [material(restitution=e, normal_stiffness=K, friction=0.0)],
                      "spheres": [{"position": [0.0, 0.0, R + gap], "radius": R, "material": "m",
                                   "velocity": [0.0, 0.0, -v0]}]},
                     {"grain_neighbours": {}, "linear_spring_dashpot": {}, "sphere_wall_contact": {},
                      "dem_integrator": {}}, end=gap / v0 + 1.3 * tc, dt=tc / 400, walls=True)
    floor = plane_patch([-0.05, -0.05, 0.0], [0.1, 0, 0], [0, 0.1, 0], 0.1)
    sim = simulation(case, floor)
    t, d = _run(sim, lambda s: R - s.state.grains["position"][0, 2])
    up, down = _zero_crossings(t, d)
    assert len(up) == 1 and len(down) == 1
    e_num = sim.state.grains["velocity"][0, 2] / v0
    tc_num = down[0] - up[0]
    e_ref = math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2))
    print(f"e={e}: e_num={e_num:.6f} (ref {e_ref:.6f}, err {e_num / e_ref - 1:+.2e}), "
          f"t_c={tc_num:.6e} (ref {tc:.6e}, err {tc_num / tc - 1:+.2e})")
    assert abs(e_num / e_ref - 1) < 0.01
    assert abs(tc_num / tc - 1) < 0.01


def test_sphere_sphere_restitution_and_contact_time():
    e = 0.5
    zeta = damping_ratio(e)
    omega0 = math.sqrt(K / (M / 2))
    tc = math.pi / (omega0 * math.sqrt(1 - zeta ** 2))
    v = 0.5
    gap = 0.2 * v * tc
    case = make_case({"materials": [material(restitution=e, normal_stiffness=K)],
                      "spheres": [{"position": [0.0, 0.0, 0.0], "radius": R, "material": "m",
                                   "velocity": [0.5 * v, 0.0, 0.0]},
                                  {"position": [2 * R + gap, 0.0, 0.0], "radius": R, "material": "m",
                                   "velocity": [-0.5 * v, 0.0, 0.0]}]},
                     {"grain_neighbours": {}, "linear_spring_dashpot": {}, "dem_integrator": {}},
                     end=gap / v + 1.3 * tc, dt=tc / 400)
    sim = simulation(case)
    x = lambda s: 2 * R - (s.state.grains["position"][1, 0] - s.state.grains["position"][0, 0])
    t, d = _run(sim, x)
    up, down = _zero_crossings(t, d)
    vel = sim.state.grains["velocity"]
    e_num = (vel[1, 0] - vel[0, 0]) / v
    e_ref = math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2))
    print(f"pair: e_num={e_num:.6f} (ref {e_ref:.6f}), t_c={down[0] - up[0]:.6e} (ref {tc:.6e})")
    assert abs(e_num / e_ref - 1) < 0.01
    assert abs((down[0] - up[0]) / tc - 1) < 0.01
    # momentum is conserved to round-off by the pair list (one force per pair, gathered twice)
    assert abs(vel[0, 0] + vel[1, 0]) < 1e-12


def test_hertz_head_on_max_overlap():
    E, nu = 1e8, 0.3
    v = 1.0
    case = make_case({"materials": [material(young_modulus=E, poisson_ratio=nu, restitution=1.0)],
                      "spheres": [{"position": [0.0, 0.0, 0.0], "radius": R, "material": "m",
                                   "velocity": [0.5 * v, 0.0, 0.0]},
                                  {"position": [2 * R + 1e-5, 0.0, 0.0], "radius": R, "material": "m",
                                   "velocity": [-0.5 * v, 0.0, 0.0]}]},
                     {"grain_neighbours": {}, "hertz_mindlin": {}, "dem_integrator": {}}, end=1.0)
    e_star = E / (2 * (1 - nu ** 2))
    m_star, r_star = M / 2, R / 2
    d_ref = (15 * m_star * v ** 2 / (16 * e_star * math.sqrt(r_star))) ** 0.4
    t_hz = 2.87 * (m_star ** 2 / (r_star * e_star ** 2 * v)) ** 0.2
    case["time"]["end"] = 1e-5 / v + 1.2 * t_hz
    case["time"]["dt"] = t_hz / 500
    sim = simulation(case)
    x = lambda s: 2 * R - (s.state.grains["position"][1, 0] - s.state.grains["position"][0, 0])
    t, d = _run(sim, x)
    err = d.max() / d_ref - 1
    vel = sim.state.grains["velocity"]
    print(f"Hertz: delta_max={d.max():.6e} (ref {d_ref:.6e}, err {err:+.2e}); e={(vel[1, 0] - vel[0, 0]) / v:.6f}")
    assert abs(err) < 0.02
    # undamped: the spheres leave with the approach speed
    assert abs((vel[1, 0] - vel[0, 0]) / v - 1) < 1e-3


def test_fixed_time_step_above_limit_is_refused():
    from scene.schema import CaseError

    case = make_case({"materials": [material()],
                      "spheres": [{"position": [0.0, 0.0, 0.0], "radius": R, "material": "m"}]},
                     {"grain_neighbours": {}, "linear_spring_dashpot": {}, "dem_integrator": {}},
                     end=1e-3, dt=1e-2)
    with pytest.raises(CaseError, match=r"time.dt: 0.01 s exceeds the stability limit .* linear_spring_dashpot"):
        simulation(case)  # refused at set-up, before a step
    # the default step is cfl * sqrt(m/k)
    case["time"]["dt"] = None
    sim = simulation(case)
    assert sim.time_step() == pytest.approx(0.25 * math.sqrt(M / K))
