"""A tank turning about a fixed axis, solved in its frame (particle_code/frame_rotation.py).

- The angle's rate and acceleration are the derivatives of the angle (central differences,
  1e-6), for the sine with its ramp, the spin-up and a table.
- A free particle at rest in the laboratory, integrated in the tank's frame under the
  Euler, centrifugal and Coriolis accelerations (RK4) while the tank spins up, is where
  the laboratory point is seen from the tank, R(theta)^T x0, to 1e-9 of its radius.
- The gravity of a rolled tank is the laboratory's turned back, R^T g (exact).
- Solid-body rotation: water in the upright cylinder of wall weights (R = 0.1 m, 0.1 m
  deep, dp = 0.01 m) spun up to 12 rad/s over 1 s by the walls' viscosity reaches the
  paraboloid z = omega^2 r^2 / (2 g) + c (c from the volume) within 2 dp by 2 s (measured
  0.9 dp at 2 s, 0.6 dp at 3 s, with the fluid's swirl relative to the tank 5 % and 1 % of omega).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from particle_code.frame_rotation import TankRotation, add_frame_accelerations
from tests.sph import harness
from tests.sph import wall_cases as wcs


def _rotation(tmp_path=None, **kw):
    p = {"kind": "sine", "axis": [0.0, 0.0, 1.0], "point": [0.0, 0.0, 0.0], "amplitude": None, "period": None,
         "rate": None, "ramp": 0.0, "start": 0.0, "table": None}
    p.update(kw)
    return TankRotation(p, 3)


def _table(tmp_path):
    path = tmp_path / "roll.txt"
    t = np.linspace(0.0, 4.0, 81)
    np.savetxt(path, np.column_stack([t, 8.0 * np.sin(2 * np.pi * t / 1.3) * t / 4.0]),
               header="time (s)  roll angle (deg)")
    return str(path)


@pytest.mark.parametrize("kind", ["sine", "spin_up", "table"])
def test_rate_and_acceleration_are_the_angle_derivatives(tmp_path, kind):
    kw = {"sine": dict(amplitude=10.0, period=0.8, ramp=1.2, start=0.3),
          "spin_up": dict(kind="spin_up", rate=5.0, ramp=0.7, start=0.2),
          "table": dict(kind="table", table=_table(tmp_path) if kind == "table" else None)}[kind]
    rot = _rotation(**kw) if kind != "table" else _rotation(kind="table", table=kw["table"])
    e = 1e-5
    for t in np.linspace(0.35, 3.0, 23):
        th, w, a = rot.angle(t)
        assert w == pytest.approx((rot.angle(t + e)[0] - rot.angle(t - e)[0]) / (2 * e), rel=1e-6, abs=1e-6)
        assert a == pytest.approx((rot.angle(t + e)[1] - rot.angle(t - e)[1]) / (2 * e), rel=1e-6, abs=1e-5)


def test_a_particle_at_rest_in_the_laboratory_circles_in_the_tank_frame():
    rot = _rotation(kind="spin_up", rate=6.0, ramp=0.5, point=[0.1, -0.2, 0.0], axis=[0.3, 0.2, 1.0])
    x0 = np.array([[0.4, 0.1, 0.3]])

    def rate(t, y):
        out = np.zeros((1, 3))
        _, w, a = rot.angle(t)
        # the kernel's Python body: 60,000 calls on one particle, where starting numba's threads would dominate
        add_frame_accelerations.py_func(y[:, :3], y[:, 3:], rot.point, w * rot.axis, a * rot.axis, np.zeros(3), out)
        return np.hstack([y[:, 3:], out])

    y, t, dt = np.hstack([x0, np.zeros((1, 3))]), 0.0, 1e-4
    while t < 1.5 - 1e-12:
        k1 = rate(t, y)
        k2 = rate(t + dt / 2, y + dt / 2 * k1)
        k3 = rate(t + dt / 2, y + dt / 2 * k2)
        k4 = rate(t + dt, y + dt * k3)
        y, t = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4), t + dt
    theta = rot.angle(t)[0]
    expected = rot.point + rot.rotation_matrix(theta).T @ (x0[0] - rot.point)
    radius = np.linalg.norm(np.cross(x0[0] - rot.point, rot.axis))
    print(f"theta = {theta:.4f} rad; |x - R^T x0| = {np.linalg.norm(y[0, :3] - expected):.2e} m of r = {radius:.3f} m")
    assert np.linalg.norm(y[0, :3] - expected) < 1e-9 * radius


def test_a_rolled_tank_sees_the_gravity_turned_back():
    rot = _rotation(amplitude=10.0, period=2.0, axis=[1.0, 0.0, 0.0])
    g = np.array([0.0, 0.0, -9.81])
    theta = rot.angle(0.5)[0]                   # a quarter period: the full 10 degrees
    assert theta == pytest.approx(math.radians(10.0), rel=1e-12)
    turned = g + rot.gravity_change(g, 0.5)
    assert turned == pytest.approx([0.0, -9.81 * math.sin(theta), -9.81 * math.cos(theta)], abs=1e-12)


CYLINDER = harness.CASES / "sph_ww_hydrostatic_cylinder.toml"
OMEGA, R, H, G, DP = 12.0, 0.1, 0.1, 9.81, 0.01


@pytest.mark.slow  # 100-220 s on a shared 2-core machine: with the long validation runs
def test_solid_body_rotation_reaches_the_paraboloid(tmp_path):
    path = tmp_path / "spin.toml"
    path.write_text(CYLINDER.read_text() + f"""
[effects.tank_rotation]
kind = "spin_up"
axis = [0.0, 0.0, 1.0]
point = [0.0, 0.0, 0.0]
rate = {OMEGA}
ramp = 1.0
start = 0.15
""")
    sim = wcs.simulation(path, ["time.end=2.0"])
    harness.run_until(sim, 2.0)
    f = sim.state.fluid
    x, v = f["position"], f["velocity"]
    r = np.hypot(x[:, 0], x[:, 1])
    edges = np.arange(0.0, R + 1e-9, 2 * DP)
    centre = 0.5 * (edges[:-1] + edges[1:])
    surface = np.array([x[(r >= a) & (r < b), 2].max() + DP / 2 for a, b in zip(edges[:-1], edges[1:])])
    # c from the volume: the paraboloid holds the fill's volume pi R^2 H
    expected = OMEGA ** 2 * centre ** 2 / (2 * G) + H - OMEGA ** 2 * R ** 2 / (4 * G)
    swirl = np.abs(x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0]).max() / (OMEGA * R * R)
    print(f"surface {np.round(surface, 4)} m, paraboloid {np.round(expected, 4)} m; largest error "
          f"{np.abs(surface - expected).max() / DP:.2f} dp; swirl relative to the tank {swirl:.3f}")
    assert np.abs(surface - expected).max() < 2 * DP
