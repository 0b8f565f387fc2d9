"""Sphere on triangle-patch floors: many small triangles vs one large one; incline sliding and rolling.

References (VALIDATION.md, DEM):
- across a floor of many small triangles: the same motion as on one large
  triangle, one contact at all times (no force jump at edges and vertices), height
  constant to 1e-6 of the radius;
- on an incline of angle theta with friction mu: sliding a = g (sin theta - mu cos theta);
  rolling a = 5/7 g sin theta when mu >= 2/7 tan theta; within 1 %.
The incline is the floor with gravity tilted by theta (the same mechanics).
"""
import math

import numpy as np
import pytest

from tests.dem.harness import make_case, material, simulation
from particle_code.walls.shapes import plane_patch

R = 0.01
RHO = 2500.0
K = 1e5
M = RHO * 4 / 3 * math.pi * R ** 3
G = 9.81


def _sphere_on_floor(spacing, velocity, omega, gravity, mu, end, dt, start=(0.0, 0.0), size=0.1, mu_roll=0.0):
    d0 = M * abs(gravity[2]) / K   # equilibrium overlap: starts at rest in the normal direction
    extra = {"rolling_resistance": {}} if mu_roll > 0 else {}
    case = make_case({"materials": [material(normal_stiffness=K, friction=mu, restitution=0.5,
                                             rolling_friction=mu_roll)],
                      "spheres": [{"position": [start[0], start[1], R - d0], "radius": R, "material": "m",
                                   "velocity": velocity, "angular_velocity": omega}]},
                     {"grain_neighbours": {}, "linear_spring_dashpot": {}, "sphere_wall_contact": {},
                      "gravity": {"acceleration": gravity}, "dem_integrator": {}, **extra}, end=end, dt=dt,
                     walls=True)
    floor = plane_patch([-size / 2, -size / 2, 0.0], [size, 0, 0], [0, size, 0], spacing)
    sim = simulation(case, floor)
    rec = {"t": [], "x": [], "n": [], "fn": []}

    def on_step(s):
        w = s.state.grains.dem.walls.contacts
        rec["t"].append(s.state.t)
        rec["x"].append(s.state.grains["position"][0].copy())
        rec["n"].append(len(w.keys))
        rec["fn"].append(w.force[:, 2].sum())
    sim.run(on_step=on_step)
    return {k: np.array(v) for k, v in rec.items()}, sim, floor


def test_many_small_triangles_same_as_one_large():
    omega0 = math.sqrt(K / M)
    dt = 0.05 / omega0
    # sliding at 30 degrees to the mesh lines with backspin, so the sphere crosses faces, edges and
    # vertices while sliding, then rolls
    v = [0.6 * math.cos(0.52), 0.6 * math.sin(0.52), 0.0]
    w = [0.0, 0.0, 5.0]
    g = [0.0, 0.0, -G]
    args = (v, w, g, 0.2, 0.06, dt, (-0.03, -0.02))
    many, sim_m, floor_m = _sphere_on_floor(0.1 * R, *args)
    one, _, _ = _sphere_on_floor(10.0, *args)
    assert floor_m.n_cells > 10000
    h = many["x"][:, 2]
    dx = np.abs(many["x"] - one["x"]).max()
    dfn = np.abs(many["fn"] - one["fn"]).max() / (M * G)
    travel = np.linalg.norm(many["x"][-1, :2] - many["x"][0, :2])
    print(f"triangles {floor_m.n_cells}: travel {travel / R:.1f} R, contacts/step {many['n'].min()}-{many['n'].max()}, "
          f"height range {np.ptp(h) / R:.2e} R, max |x_many - x_one| {dx / R:.2e} R, "
          f"max normal-force difference {dfn:.2e} mg")
    assert travel > 2.5 * R
    assert np.all(many["n"] == 1)
    assert np.ptp(h) < 1e-6 * R
    assert dx < 1e-6 * R
    assert dfn < 1e-6


def _fit_acceleration(t, x):
    """Acceleration of a quadratic fit over the second half (after the start transient)."""
    k = len(t) // 2
    c = np.polyfit(t[k:] - t[k], x[k:], 2)
    return 2 * c[0]


@pytest.mark.parametrize("theta_deg, mu, mode", [(45.0, 0.2, "slide"), (30.0, 0.1, "slide"),
                                                 (30.0, 0.5, "roll"), (15.0, 0.3, "roll")])
def test_incline_slide_and_roll(theta_deg, mu, mode):
    th = math.radians(theta_deg)
    g = [G * math.sin(th), 0.0, -G * math.cos(th)]
    omega0 = math.sqrt(K / M)
    rec, sim, _ = _sphere_on_floor(0.5, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], g, mu, 0.1, 0.05 / omega0)
    a = _fit_acceleration(rec["t"], rec["x"][:, 0])
    if mode == "slide":
        assert mu < 2 / 7 * math.tan(th)
        ref = G * (math.sin(th) - mu * math.cos(th))
    else:
        assert mu >= 2 / 7 * math.tan(th)
        ref = 5 / 7 * G * math.sin(th)
    print(f"{mode} theta={theta_deg} mu={mu}: a={a:.6f} ref={ref:.6f} err={a / ref - 1:+.2e}")
    assert abs(a / ref - 1) < 0.01


@pytest.mark.parametrize("mu_roll", [0.05, 0.2])
def test_rolling_resistance_threshold(mu_roll):
    """EPSD rolling resistance: a sphere on an incline rolls only when tan(theta) > mu_r."""
    crit = math.degrees(math.atan(mu_roll))
    omega0 = math.sqrt(K / M)
    out = {}
    for d in (-1.0, 1.0):
        th = math.radians(crit + d)
        g = [G * math.sin(th), 0.0, -G * math.cos(th)]
        rec, sim, _ = _sphere_on_floor(0.5, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], g, 0.8, 0.1, 0.05 / omega0,
                                       mu_roll=mu_roll)
        out[d] = sim.state.grains["velocity"][0, 0]
    print(f"mu_r={mu_roll}: threshold {crit:.2f} deg: v(-1 deg)={out[-1.0]:.2e}, v(+1 deg)={out[1.0]:.2e} m/s")
    assert abs(out[-1.0]) < 1e-4
    assert out[1.0] > 1e-2
