"""Ground acceleration a_g(t) for base excitation, shared by both programs.

Seismic excitation is applied in the frame of the tank base: the fluid and grains
get the body force -a_g(t) per unit mass, the structure the effective load
-M 1 a_g(t) (DESIGN.md).  Both read the parameters of ``[effects.base_excitation]``
and evaluate the same ``GroundMotion`` so that they agree to round-off.
"""
from __future__ import annotations

import math

import numpy as np

from .schema import Choice, File, Float, Vector

PARAMETERS = {
    "kind": Choice(default="sine", choices=("sine", "record"),
                   doc="sine: amplitude*sin(2 pi (t - start)/period); record: a file of t, a_x, a_y[, a_z]"),
    "amplitude": Vector(default=None, length="dim", unit="m/s^2",
                        doc="peak ground acceleration per axis (sine)"),
    "period": Float(default=None, positive=True, unit="s", doc="period of the sine"),
    "start": Float(default=0.0, min=0.0, unit="s", doc="time at which the motion starts"),
    "cycles": Float(default=None, positive=True, doc="number of sine cycles; default: until the end"),
    "record": File(default=None, doc="whitespace table: time (s) and one acceleration column (m/s^2) per axis"),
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
            self.duration = math.inf if params["cycles"] is None else params["cycles"] * self.period
        else:
            if params["record"] is None:
                raise CaseError(file, "effects.base_excitation.record", "missing; kind = \"record\" needs a file")
            try:
                table = np.loadtxt(params["record"], ndmin=2)
            except ValueError as err:
                raise CaseError(file, "effects.base_excitation.record", f"unreadable: {err}") from None
            if table.shape[1] != dim + 1 or table.shape[0] < 2 or np.any(np.diff(table[:, 0]) <= 0):
                raise CaseError(file, "effects.base_excitation.record",
                                f"expected increasing times and {dim} acceleration columns, "
                                f"got a table of shape {table.shape}")
            self.times, self.values = table[:, 0], table[:, 1:]

    def __call__(self, t: float) -> np.ndarray:
        s = t - self.start
        if s < 0:
            return np.zeros(self.dim)
        if self.kind == "sine":
            if s > self.duration:
                return np.zeros(self.dim)
            return self.amplitude * math.sin(2 * math.pi * s / self.period)
        if s > self.times[-1]:
            return np.zeros(self.dim)
        return np.array([np.interp(s, self.times, self.values[:, k]) for k in range(self.dim)])
