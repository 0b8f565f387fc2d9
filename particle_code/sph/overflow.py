"""Fluid that leaves an open tank over its rim (effect ``overflow``): counted, located, removed.

The tank's inside is the box [``min``, ``max``] (m; its top ``max[-1]`` is the rim).
After every step a fluid particle whose horizontal coordinates have left the box's
plan has left the tank -- over the rim, the only way out of a closed plan -- and is
taken out of the fluid set.  Each one is counted, with the face of the plan it
crossed ("x0" is x = min[0], "x1" x = max[0], "y0", "y1" in 3D) and its volume
m / rho0; one that is below the rim when it crosses is counted as ``leaked``
instead (through a wall: a boundary failure, reported rather than hidden).  So

    fluid particles now + overflowed + leaked = the initial count, exactly,

which the ``overflow`` probe records as time series (``count``, ``volume_m3`` (m^2 per metre in 2D),
``leaked``, ``inside`` and one count per face).  Runs on one particle rank and
without the energy budget (whose books assume the fluid keeps its mass).
"""
from __future__ import annotations

import numpy as np

from scene.effects import Effect, register
from scene.schema import Vector

FACES = {2: ("x0", "x1"), 3: ("x0", "x1", "y0", "y1")}


class OverflowLedger:
    """What has left the tank so far: counts per face, volume (m^3), leaks."""

    def __init__(self, dim: int, initial: int):
        self.initial = initial
        self.by_face = dict.fromkeys(FACES[dim], 0)
        self.volume = 0.0
        self.leaked = 0

    @property
    def count(self) -> int:
        return sum(self.by_face.values())


def leaving(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(mask of the particles out of the plan [lo, hi] of the horizontal axes, the face index each
    crossed: 2 axis + (0 below lo, 1 above hi), the farthest out when several)."""
    horizontal = x[:, :-1]
    below = lo[:-1] - horizontal
    above = horizontal - hi[:-1]
    out = np.maximum(below, above)
    gone = np.any(out > 0.0, axis=1)
    axis = np.argmax(out, axis=1)
    side = (above[np.arange(len(x)), axis] > 0).astype(int)
    return gone, 2 * axis + side


@register
class Overflow(Effect):
    """Removes the fluid that has left the tank's plan over the rim, and books it."""

    name = "overflow"
    phase = "after_step"
    needs = ("fluid",)
    parameters = {
        "min": Vector(length="dim", unit="m", doc="lower corner of the tank's inside"),
        "max": Vector(length="dim", unit="m", doc="upper corner of the tank's inside; its last component is "
                                                  "the rim's height"),
    }
    fields = {"fluid": {"position": "dim", "mass": 1}}

    def setup(self, state):
        if state.decomposition is not None:
            raise ValueError("effect overflow runs on one particle rank (--particle-ranks 1)")
        self.lo = np.asarray(self.params["min"], float)
        self.hi = np.asarray(self.params["max"], float)
        state.overflow = OverflowLedger(state.dim, state.fluid.count)

    def run(self, state, t, dt):
        f = state.fluid
        gone, face = leaving(f["position"], self.lo, self.hi)
        if not np.any(gone):
            return
        ledger = state.overflow
        rim = self.hi[-1] - 0.5 * state.fluid_constants.dp   # the top layer's centres sit dp/2 below a rim-full
        over = gone & (f["position"][:, -1] >= rim)
        names = FACES[state.dim]
        for k in np.flatnonzero(over):
            ledger.by_face[names[face[k]]] += 1
        ledger.volume += float(np.sum(f["mass"][over])) / state.fluid_constants.rho0
        ledger.leaked += int(np.count_nonzero(gone & ~over))
        f.permute(np.flatnonzero(~gone))
        f.count = int(np.count_nonzero(~gone))
        if state.sph is not None:
            state.sph.ff = None       # new lists for the smaller set


class OverflowProbe:
    """Fluid that has left the tank (effect ``overflow``): counts, volume, where it left."""

    unit = "1"
    units: dict = {}
    doc = "fluid that has left the tank over its rim (count, volume m^3, per face) and through its walls (leaked)"
    shape = ()

    def __init__(self, spec: dict, case: dict):
        dim = case["case"]["dimension"]
        self.units = {"volume_m3": "m^3" if dim == 3 else "m^2 (per metre of breadth)"}
        self.components = ["count", "volume_m3", "leaked", "inside"] + list(FACES[case["case"]["dimension"]])

    def sample(self, state, t) -> dict:
        ledger = state.overflow
        return {"count": ledger.count, "volume_m3": ledger.volume, "leaked": ledger.leaked,
                "inside": state.fluid.count, **ledger.by_face}
