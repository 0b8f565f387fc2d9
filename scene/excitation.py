"""Ground acceleration a_g(t) for base excitation, shared by both programs.

Seismic excitation is applied in the frame of the tank base: the fluid and grains
get the body force -a_g(t) per unit mass, the structure the effective load
-M 1 a_g(t) (DESIGN.md).  Both read the parameters of ``[effects.base_excitation]``
and evaluate the same ``GroundMotion`` so that they agree to round-off.
"""
from __future__ import annotations

import math

import numpy as np

from . import ground_records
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
    "record": File(default=None, doc="one record file (scene/ground_records.py): a table of time (s) and "
                                     "one acceleration column per axis, or one component (a table's single "
                                     "column, a K-NET or PEER .AT2 file) applied along direction"),
    "format": Choice(default="auto", choices=ground_records.FORMATS,
                     doc="record files' format: table, knet (K-NET / KiK-net ASCII), at2 (PEER NGA); auto: "
                         "from the file's first lines"),
    "record_ew": File(default=None, doc="the east-west component (with record_ns, record_ud: one file each)"),
    "record_ns": File(default=None, doc="the north-south component"),
    "record_ud": File(default=None, doc="the vertical (up-down) component, on the last axis"),
    "rotation": Float(default=0.0, unit="deg",
                      doc="angle of the east-west axis from the model's x axis, counterclockwise seen from "
                          "above (north-south is 90 deg further)"),
    "direction": Vector(default=None, length="dim",
                        doc="record of one component: the axis it acts along (a K-NET file's own "
                            "direction, with rotation, when not given)"),
    "scale": Float(default=1.0, doc="record: factor to m/s^2 for a table (0.01 for gal, 9.81 for g); K-NET "
                                    "(gal) and AT2 (g) are converted from their stated unit, scale multiplies "
                                    "on top"),
    "baseline": Choice(default="none", choices=("none", "mean", "linear"),
                       doc="record: remove its mean or its least-squares line before use"),
    "band_pass": Vector(default=None, length=2, unit="Hz",
                        doc="record: [f_low, f_high] of a zero-phase 4th-order Butterworth band-pass"),
}

COMPONENT_KEYS = {"EW": "record_ew", "NS": "record_ns", "UD": "record_ud"}


def record_motion(params: dict, dim: int, file: str | None) -> tuple[np.ndarray, np.ndarray]:
    """(times s, accelerations (n, dim) m/s^2) of the case's record file(s), read, processed and
    put on the model's axes; a bad file or combination raises CaseError naming the key."""
    from .schema import CaseError

    base = "effects.base_excitation"
    components = {c: params[k] for c, k in COMPONENT_KEYS.items() if params[k] is not None}
    if params["record"] is not None and components:
        raise CaseError(file, f"{base}.record", "give one record file or the component files "
                                                "(record_ew, record_ns, record_ud), not both")
    if params["record"] is None and not components:
        raise CaseError(file, f"{base}.record", "missing; kind = \"record\" needs a file (record, or record_ew / "
                                                "record_ns / record_ud)")
    axes = ground_records.horizontal_axes(params["rotation"], dim)

    def read(key, path):
        try:
            record = ground_records.read_record(path, params["format"], params["scale"])
            return record, ground_records.process(record, params["baseline"], params["band_pass"])
        except ground_records.RecordError as err:
            raise CaseError(file, f"{base}.{key}", str(err)) from None
        except ValueError as err:
            raise CaseError(file, f"{base}.band_pass", str(err)) from None

    if params["record"] is not None:
        record, a = read("record", params["record"])
        if a.ndim == 2 and a.shape[1] == dim:
            return record.times, a
        if a.ndim == 2 and a.shape[1] != 1:
            raise CaseError(file, f"{base}.record", f"expected a time column and 1 or {dim} acceleration columns, "
                                                    f"got {a.shape[1]}")
        a = a.reshape(-1)
        if params["direction"] is not None:
            d = np.asarray(params["direction"], float)
            if not np.linalg.norm(d) > 0:
                raise CaseError(file, f"{base}.direction", "must not be the zero vector")
            axis = d / np.linalg.norm(d)
        elif record.component is not None:
            axis = axes[record.component]
        else:
            raise CaseError(file, f"{base}.direction",
                            "missing; a record of one acceleration column needs the axis it acts along")
        return record.times, a[:, None] * axis[None, :]
    parts = []
    for component, path in components.items():
        key = COMPONENT_KEYS[component]
        record, a = read(key, path)
        if a.ndim == 2:
            if a.shape[1] != 1:
                raise CaseError(file, f"{base}.{key}", f"a component file holds one acceleration column, "
                                                       f"got {a.shape[1]}")
            a = a.reshape(-1)
        if record.component is not None and record.component != component:
            raise CaseError(file, f"{base}.{key}", f"{path} is the {record.component} component "
                                                   f"(its header says so), not {component}")
        parts.append((key, record, a, axes[component]))
    key0, first = parts[0][0], parts[0][1]
    for key, record, _, _ in parts[1:]:
        if abs(record.dt - first.dt) > 1e-9 * first.dt:
            raise CaseError(file, f"{base}.{key}", f"sampled every {record.dt:g} s, {key0} every {first.dt:g} s; "
                                                   "the components must share their sampling")
    n = min(len(a) for _, _, a, _ in parts)
    values = sum(a[:n, None] * axis[None, :] for _, _, a, axis in parts)
    return first.times[:n], values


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
            self.times, self.values = record_motion(params, dim, file)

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


def ground_motion(case: dict, file: str | None = None) -> GroundMotion | None:
    """The case's base excitation ([effects.base_excitation]), or None (``file``: for the messages,
    default the case's own)."""
    params = case["effects"].get("base_excitation")
    if params is None:
        return None
    return GroundMotion(params, case["case"]["dimension"], file if file is not None else case.get("_file"))


def check_motion(case: dict, file: str | None) -> None:
    """Read the case's base excitation once, so that a bad record is refused before a run starts."""
    ground_motion(case, file)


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
