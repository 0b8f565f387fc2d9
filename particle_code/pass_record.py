"""The discrete choices of an implicit coupling step's first pass, replayed by its repeated passes.

An implicit step runs the particles over the same interval once per iteration,
each time with the interface a little closer to where the structure puts it
(``rollback``).  The iterations converge only if the particles' interface force
is a continuous function of that motion.  A discrete choice that flips between
passes breaks it: a fluid particle at the same distance from two facets of a
faceted tank wall takes one facet or the other as its wall sheet
(``sph.wall_sheets``), and with it the facet's normal and the vertices its
reaction goes to.  Measured on the coupled tank at dp = 0.05 m: two assignments
alternating from one iteration to the next, the interface force jumping by
1e-3 of itself, and the step never converging.  So the first pass keeps its
choices here, one entry per sub-step under a name, and the repeated passes take
them back in the same order; what follows from a choice (distances, normals,
weights) is still computed from the pass's own positions.

The record is not part of the rolled-back state (``Simulation._shared``): it is
what survives the roll-back.  Outside implicit coupling nothing is kept.  Per-particle
choices are kept with the particles' rows at the start of the pass (``ROWS``, followed
through the neighbour sort's reorderings: ``fields.ParticleSet.follow_rows``), so that a
repeated pass whose sort came out in another order still gives each particle its own.
"""
from __future__ import annotations

import numpy as np

ROWS = "pass record"   # the rows every particle set follows from the start of a pass


class PassRecord:
    """Choices per name and sub-step of the first pass (``keep``), handed back in a repeated pass (``replay``)."""

    def __init__(self):
        self.recording = False   # a first pass of an implicit step: keep the choices
        self.repeating = False   # a repeated pass: hand them back
        self.entries: dict[str, list] = {}
        self.cursor: dict[str, int] = {}

    def begin(self, repeat: bool) -> None:
        """A pass of an implicit coupling step starts: a repeated one (``repeat``) or the first."""
        self.recording, self.repeating = not repeat, repeat
        if not repeat:
            self.entries = {}
        self.cursor = {}

    def keep(self, name: str, choice) -> None:
        """The first pass made ``choice`` (arrays it will not change again) at its next sub-step."""
        if self.recording:
            self.entries.setdefault(name, []).append(choice)

    def replay(self, name: str):
        """In a repeated pass, the first pass's choice at this sub-step; else None (choose afresh).

        A repeated pass with more sub-steps than the first (its time step came out smaller)
        chooses afresh beyond the first pass's last."""
        if not self.repeating:
            return None
        k = self.cursor.get(name, 0)
        kept = self.entries.get(name, ())
        if k >= len(kept):
            return None
        self.cursor[name] = k + 1
        return kept[k]


def kept_rows(pset, origin_then):
    """The rows of the first pass's per-particle records (kept with ``pset.origins[ROWS]`` as
    ``origin_then``) that the particles of ``pset`` hold now; None when the particles are not the
    same ones (removed, or moved to another rank)."""
    now = pset.origins.get(ROWS)
    if now is None or origin_then is None or len(now) != len(origin_then):
        return None
    where = np.full(max(now.max(initial=-1), origin_then.max(initial=-1)) + 1, -1, dtype=np.int64)
    where[origin_then] = np.arange(len(origin_then))
    rows = where[now]
    return None if (rows < 0).any() else rows
