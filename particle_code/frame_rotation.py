"""Prescribed rotation of the whole tank (effect ``tank_rotation``), solved in the tank's frame.

A sloshing rig rolls or pitches a tank about a fixed axis.  The particles are
solved in the frame of the tank, so its walls stay where the case puts them, and
each particle feels the inertial accelerations of that frame (m/s^2)

    a = (R^T g - g) - dOmega/dt x r - Omega x (Omega x r) - 2 Omega x v,

with r the position from the axis' ``point``, v the velocity in the tank's frame,
Omega = theta'(t) n the angular velocity about the unit ``axis`` n and R the rotation
by theta about n: the first term turns the gravity that the gravity effect adds (g,
fixed in the laboratory) into the laboratory's gravity as the tilted tank sees it.
Translation of the tank is ``base_excitation`` (the same frame; both may be on).
In 2D the axis is the one normal to the plane (z) and ``axis`` is not used.

The angle theta(t) (from ``start``; 0 before):

- ``sine``: theta = A s(t) sin(2 pi t/T), A = ``amplitude`` (deg), the taper s rising
  as (1 - cos(pi t/ramp))/2 over ``ramp`` s (a roll table's start);
- ``spin_up``: Omega = ``rate`` (rad/s) x the same taper, theta its integral;
- ``table``: a file of time (s) and angle (deg) columns, theta and its derivatives
  from a cubic spline through them (scipy.interpolate.CubicSpline, natural ends).

The hydrostatic wall mirror (``wall_pressure``) adds the same accelerations to the
body acceleration b of each particle (``body_accelerations``), so the mirror fluid
behind a wall rises with the centrifugal and Coriolis terms as with gravity.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from scene.effects import Effect, register
from scene.schema import CaseError, Choice, File, Float, Vector


def _taper(s: float, ramp: float) -> tuple[float, float, float]:
    """(taper, its first and second derivatives in s) of (1 - cos(pi s/ramp))/2, 1 after ``ramp``."""
    if ramp <= 0 or s >= ramp:
        return 1.0, 0.0, 0.0
    k = math.pi / ramp
    return 0.5 * (1 - math.cos(k * s)), 0.5 * k * math.sin(k * s), 0.5 * k * k * math.cos(k * s)


class TankRotation:
    """theta(t) (rad) about a fixed axis and what follows from it: Omega, dOmega/dt, R."""

    def __init__(self, params: dict, dim: int, file: str | None = None):
        self.dim = dim
        self.kind, self.start, self.ramp = params["kind"], params["start"], params["ramp"]
        key = "effects.tank_rotation"
        if dim == 3:
            if params["axis"] is None:
                raise CaseError(file, f"{key}.axis", "missing; the unit vector the tank turns about (3D)")
            n = np.asarray(params["axis"], float)
            if not np.linalg.norm(n) > 0:
                raise CaseError(file, f"{key}.axis", "must not be the zero vector")
            self.axis = n / np.linalg.norm(n)
        else:
            if params["axis"] is not None:
                raise CaseError(file, f"{key}.axis", "not used in 2D (the axis is normal to the plane); remove it")
            self.axis = np.array([0.0, 0.0, 1.0])
        self.point = np.zeros(3)
        self.point[:dim] = params["point"]
        need = {"sine": ("amplitude", "period"), "spin_up": ("rate",), "table": ("table",)}[self.kind]
        for name in need:
            if params[name] is None:
                raise CaseError(file, f"{key}.{name}", f'missing; kind = "{self.kind}" needs it')
        self.amplitude = math.radians(params["amplitude"]) if params["amplitude"] is not None else 0.0
        self.period, self.rate = params["period"], params["rate"]
        if self.kind == "table":
            from scipy.interpolate import CubicSpline

            from scene.ground_records import RecordError, read_table

            try:
                record = read_table(params["table"])
            except RecordError as err:
                raise CaseError(file, f"{key}.table", str(err)) from None
            if record.acceleration.shape[1] != 1:
                raise CaseError(file, f"{key}.table", f"expected two columns, time (s) and angle (deg); got "
                                                      f"{record.acceleration.shape[1] + 1}")
            self.table_end = float(record.times[-1])
            self.spline = CubicSpline(record.times, np.radians(record.acceleration[:, 0]), bc_type="natural")

    def angle(self, t: float) -> tuple[float, float, float]:
        """(theta rad, theta' rad/s, theta'' rad/s^2) at time t (s)."""
        s = t - self.start
        if s < 0:
            return 0.0, 0.0, 0.0
        if self.kind == "sine":
            w = 2 * math.pi / self.period
            f, f1, f2 = _taper(s, self.ramp)
            sn, cs = math.sin(w * s), math.cos(w * s)
            a = self.amplitude
            return a * f * sn, a * (f1 * sn + f * w * cs), a * (f2 * sn + 2 * f1 * w * cs - f * w * w * sn)
        if self.kind == "spin_up":
            f, f1, _ = _taper(s, self.ramp)
            if self.ramp > 0 and s < self.ramp:
                k = math.pi / self.ramp
                integral = 0.5 * (s - math.sin(k * s) / k)
            else:
                integral = 0.5 * self.ramp + (s - self.ramp if self.ramp > 0 else s)
            return self.rate * integral, self.rate * f, self.rate * f1
        s = min(s, self.table_end)
        return float(self.spline(s)), float(self.spline(s, 1)), float(self.spline(s, 2))

    def rotation_matrix(self, theta: float) -> np.ndarray:
        """R (3 x 3): the rotation by theta (rad) about the axis (Rodrigues)."""
        n = self.axis
        K = np.array([[0, -n[2], n[1]], [n[2], 0, -n[0]], [-n[1], n[0], 0]])
        return np.eye(3) + math.sin(theta) * K + (1 - math.cos(theta)) * (K @ K)

    def gravity_change(self, g: np.ndarray, t: float) -> np.ndarray:
        """R^T g - g (m/s^2, length dim): what turns the laboratory's gravity into the tank frame's."""
        g3 = np.zeros(3)
        g3[:self.dim] = g
        theta, _, _ = self.angle(t)
        return (self.rotation_matrix(theta).T @ g3 - g3)[:self.dim]


@njit(cache=True, parallel=True)
def add_frame_accelerations(x, v, point, omega, alpha, uniform, out):
    """out[i] += uniform - alpha x r - omega x (omega x r) - 2 omega x v, r = x - point (m/s^2)."""
    n, dim = x.shape
    for i in prange(n):
        rx = x[i, 0] - point[0]
        ry = x[i, 1] - point[1]
        rz = x[i, 2] - point[2] if dim == 3 else 0.0
        vx = v[i, 0]
        vy = v[i, 1]
        vz = v[i, 2] if dim == 3 else 0.0
        # omega x r, then omega x (omega x r)
        wrx = omega[1] * rz - omega[2] * ry
        wry = omega[2] * rx - omega[0] * rz
        wrz = omega[0] * ry - omega[1] * rx
        cx = omega[1] * wrz - omega[2] * wry
        cy = omega[2] * wrx - omega[0] * wrz
        cz = omega[0] * wry - omega[1] * wrx
        ex = alpha[1] * rz - alpha[2] * ry
        ey = alpha[2] * rx - alpha[0] * rz
        ez = alpha[0] * ry - alpha[1] * rx
        kx = omega[1] * vz - omega[2] * vy
        ky = omega[2] * vx - omega[0] * vz
        kz = omega[0] * vy - omega[1] * vx
        out[i, 0] += uniform[0] - ex - cx - 2.0 * kx
        out[i, 1] += uniform[1] - ey - cy - 2.0 * ky
        if dim == 3:
            out[i, 2] += uniform[2] - ez - cz - 2.0 * kz


def frame_accelerations(rotation: TankRotation, g: np.ndarray, x: np.ndarray, v: np.ndarray, t: float,
                        out: np.ndarray) -> None:
    """Add the tank frame's inertial accelerations (and the turn of gravity) at x, v into ``out``."""
    _, rate, accel = rotation.angle(t)
    add_frame_accelerations(x, v, rotation.point, rate * rotation.axis, accel * rotation.axis,
                            np.ascontiguousarray(rotation.gravity_change(g, t)), out)


def tank_rotation(case) -> TankRotation | None:
    """The case's tank rotation, or None."""
    params = case["effects"].get("tank_rotation")
    return None if params is None else TankRotation(params, case["case"]["dimension"], case.get("_file"))


@register
class TankRotationEffect(Effect):
    """Inertial accelerations of a tank turning about a fixed axis (solved in the tank's frame)."""

    name = "tank_rotation"
    phase = "forces"
    requires = ("gravity",)
    excludes = ("consistent_pressure_gradient",)
    parameters = {
        "kind": Choice(default="sine", choices=("sine", "spin_up", "table"),
                       doc="sine: theta = A sin(2 pi t/T); spin_up: a steady rate reached over the ramp; "
                           "table: angle against time from a file"),
        "axis": Vector(default=None, length=3, doc="3D: direction of the axis the tank turns about "
                                                   "(right-handed); 2D: not used (normal to the plane)"),
        "point": Vector(length="dim", unit="m", doc="a point of the axis"),
        "amplitude": Float(default=None, positive=True, unit="deg", doc="sine: angle amplitude"),
        "period": Float(default=None, positive=True, unit="s", doc="sine: period"),
        "rate": Float(default=None, unit="rad/s", doc="spin_up: the steady angular velocity"),
        "ramp": Float(default=0.0, min=0.0, unit="s",
                      doc="sine, spin_up: the amplitude or rate rises as (1 - cos(pi t/ramp))/2 over this time"),
        "start": Float(default=0.0, min=0.0, unit="s", doc="time at which the motion starts"),
        "table": File(default=None, doc="table: time (s) and angle (deg) columns"),
    }
    fields = {"fluid": {"acceleration": "dim", "position": "dim", "velocity": "dim"},
              "grains": {"force": "dim", "position": "dim", "velocity": "dim", "mass": 1}}

    def run(self, state, t, dt):
        g = state.gravity
        rotation = state.tank_rotation      # read from these parameters once, with the state
        if state.fluid is not None:
            f = state.fluid
            frame_accelerations(rotation, g, f["position"], f["velocity"], t, f["acceleration"])
        if state.grains is not None:
            gr = state.grains
            acc = np.zeros_like(gr["force"])
            frame_accelerations(rotation, g, gr["position"], gr["velocity"], t, acc)
            gr["force"] += gr["mass"][:, None] * acc
