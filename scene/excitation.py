"""Ground acceleration a_g(t) for base excitation, shared by both programs.

Seismic excitation is applied in the frame of the tank base: the fluid and grains
get the body force -a_g(t) per unit mass, the structure the effective load
-M 1 a_g(t) (DESIGN.md).  Both read the parameters of ``[effects.base_excitation]``
and evaluate the same ``GroundMotion`` so that they agree to round-off.
"""
from __future__ import annotations

import math

import numpy as np

from .schema import Choice, File, Float, FloatOrName, Vector

# Periods the code derives from the case instead of taking a number.
DERIVED_PERIODS = ("sloshing_1",)

PARAMETERS = {
    "kind": Choice(default="sine", choices=("sine", "record"),
                   doc="sine: amplitude*sin(2 pi (t - start)/period); record: a file of t, a_x, a_y[, a_z]"),
    "amplitude": Vector(default=None, length="dim", unit="m/s^2",
                        doc="peak ground acceleration per axis (sine)"),
    "period": FloatOrName(default=None, positive=True, unit="s", names=DERIVED_PERIODS,
                          doc="period of the sine; \"sloshing_1\": the first sloshing period of the fluid's "
                              "cylinder region, omega^2 = (g xi/R) tanh(xi h/R), xi = 1.8412 (scene/sloshing.py)"),
    "start": Float(default=0.0, min=0.0, unit="s", doc="time at which the motion starts"),
    "cycles": Float(default=None, positive=True, doc="number of sine cycles; default: until the end"),
    "ramp_cycles": Float(default=0.0, min=0.0,
                         doc="sine: periods over which the amplitude rises smoothly, "
                             "A (1 - cos(pi s / (n T))) / 2; 0: full amplitude at once"),
    "record": File(default=None, doc="whitespace table: time (s) and one acceleration column per axis, or "
                                     "time and one column applied along direction"),
    "direction": Vector(default=None, length="dim", doc="record of one component: the axis it acts along"),
    "scale": Float(default=1.0, doc="record: factor to m/s^2 (0.01 for a record in gal, 9.81 in g)"),
}


class GroundMotion:
    """a_g(t) in m/s^2, a vector of length ``dim``; zero before ``start``."""

    def __init__(self, params: dict, dim: int, file: str | None = None):
        from .schema import CaseError

        self.dim = dim
        self.kind = params["kind"]
        self.start = params["start"]
        if self.kind == "sine":
            for key in ("amplitude", "period"):
                if params[key] is None:
                    raise CaseError(file, f"effects.base_excitation.{key}", "missing; a sine needs it")
            self.amplitude = np.asarray(params["amplitude"], dtype=float)
            self.period = params["period"]
            if isinstance(self.period, str):
                raise CaseError(file, "effects.base_excitation.period",
                                f"{self.period!r} was not resolved (scene.excitation.resolve_period)")
            self.duration = math.inf if params["cycles"] is None else params["cycles"] * self.period
            self.ramp = params["ramp_cycles"] * self.period
        else:
            if params["record"] is None:
                raise CaseError(file, "effects.base_excitation.record", "missing; kind = \"record\" needs a file")
            try:
                table = np.loadtxt(params["record"], ndmin=2)
            except ValueError as err:
                raise CaseError(file, "effects.base_excitation.record", f"unreadable: {err}") from None
            key = "effects.base_excitation.record"
            if table.shape[1] not in (2, dim + 1) or table.shape[0] < 2:
                raise CaseError(file, key, f"expected a time column and 1 or {dim} acceleration columns, "
                                f"got a table of shape {table.shape}")
            if np.any(np.diff(table[:, 0]) <= 0) or not np.all(np.isfinite(table)):
                bad = int(np.argmax(~np.isfinite(table).all(axis=1) | np.r_[False, np.diff(table[:, 0]) <= 0]))
                raise CaseError(file, key, f"times must increase and values be finite; data row {bad + 1} is not")
            values = table[:, 1:] * params["scale"]
            if table.shape[1] == 2:
                if params["direction"] is None:
                    raise CaseError(file, "effects.base_excitation.direction",
                                    "missing; a record of one acceleration column needs the axis it acts along")
                d = np.asarray(params["direction"], float)
                if not np.linalg.norm(d) > 0:
                    raise CaseError(file, "effects.base_excitation.direction", "must not be the zero vector")
                values = values * (d / np.linalg.norm(d))[None, :]
            self.times, self.values = table[:, 0], values

    def __call__(self, t: float) -> np.ndarray:
        s = t - self.start
        if s < 0:
            return np.zeros(self.dim)
        if self.kind == "sine":
            if s > self.duration:
                return np.zeros(self.dim)
            taper = 0.5 * (1 - math.cos(math.pi * s / self.ramp)) if s < self.ramp else 1.0
            return taper * self.amplitude * math.sin(2 * math.pi * s / self.period)
        if s > self.times[-1]:
            return np.zeros(self.dim)
        return np.array([np.interp(s, self.times, self.values[:, k]) for k in range(self.dim)])


def resolve_period(case: dict, file: str | None) -> None:
    """Replace a derived ``period`` of ``[effects.base_excitation]`` by its value (s) and note
    where it came from in ``case["_excitation"]`` (written to summary.json).  A record does not
    use it; there it names the period of the design wave height (``scene.report``)."""
    from .schema import CaseError
    from .sloshing import first_period

    params = case["effects"].get("base_excitation")
    if params is None or not isinstance(params["period"], str):
        return
    key = "effects.base_excitation.period"
    regions = [r for r in (case.get("fluid") or {}).get("regions", []) if r["shape"] == "cylinder"]
    if len(regions) != 1:
        raise CaseError(file, key, f"{params['period']!r} needs exactly one cylinder in [[fluid.regions]] "
                        f"(the fill: radius R, height h); found {len(regions)}")
    radius, depth = regions[0]["radius"], regions[0]["height"]
    gravity = case["effects"].get("gravity", {}).get("acceleration")
    g = 9.81 if gravity is None else float(np.linalg.norm(gravity))
    period = first_period(radius, depth, g)
    case["_excitation"] = {"period_s": period, "period_from": params["period"], "radius_m": radius,
                           "fill_depth_m": depth, "gravity_m_s2": g}
    params["period"] = period


def spectral_acceleration(times: np.ndarray, accel: np.ndarray, period: float, damping: float = 0.005) -> float:
    """Pseudo-spectral acceleration S_a = omega^2 max|x| (m/s^2) of a damped oscillator of ``period``
    (s) and ``damping`` ratio under the ground acceleration samples (m/s^2): x'' + 2 zeta omega x'
    + omega^2 x = -a_g(t) from rest (scipy.signal.lsim, exact for piecewise-linear a_g).  API 650
    sizes the sloshing wave with the 0.5 %-damped S_a at the first sloshing period."""
    from .sloshing import response

    w = 2 * math.pi / period
    t = np.asarray(times, float)
    # the free ringing after the record can hold the peak
    tt = np.concatenate([t, t[-1] + np.linspace(0.0, 5 * period, 200)[1:]])
    aa = np.concatenate([np.asarray(accel, float), np.zeros(199)])
    return float(w * w * np.abs(response([-1.0], [1.0, 2 * damping * w, w * w], aa, tt)).max())
