"""Probes that see every particle set, and the table of all probe kinds.

``wall_force``: the total force (N, a vector of the case's dimension) that the
particles put on a wall region: the fluid on wall particles and on triangle
walls (``particle_code.sph.probes.fluid_wall_force``) plus the grains' contact
forces (``particle_code.dem.wall_contact.wall_loads``), restricted to the
[[walls]] entry ``wall`` (default all walls) and to the box [box_min, box_max]
(default everywhere).
"""
from __future__ import annotations

import numpy as np

from scene.schema import Text, Vector

PROBES = {
    "wall_force": {
        "wall": Text(default=None, doc="name of a [[walls]] entry; default all walls (and wall particles)"),
        "box_min": Vector(default=None, length="dim", unit="m", doc="lower corner of the region; default everywhere"),
        "box_max": Vector(default=None, length="dim", unit="m", doc="upper corner of the region"),
    },
}


class WallForce:
    unit = "N"
    doc = "force of the particles (fluid and grains) on a wall region"

    def __init__(self, spec: dict, case: dict):
        dim = case["case"]["dimension"]
        self.shape = (dim,)
        self.wall = spec["wall"]
        self.lo = np.full(dim, -np.inf) if spec["box_min"] is None else np.asarray(spec["box_min"], float)
        self.hi = np.full(dim, np.inf) if spec["box_max"] is None else np.asarray(spec["box_max"], float)

    def sample(self, state, t) -> np.ndarray:
        return self.sample_local(state, None)

    def sample_local(self, state, split) -> np.ndarray:
        """This rank's share when the fluid is split among ranks (``split``); the whole force without."""
        out = np.zeros(state.dim)
        if state.fluid is not None:
            from .sph.probes import fluid_wall_force

            out += fluid_wall_force(state, self.lo, self.hi, self.wall, split)
        contacts = getattr(state.grains, "dem", {}).get("walls") if state.grains is not None else None
        if contacts is not None and state.walls is not None:
            from .dem.wall_contact import wall_loads

            out += wall_loads(contacts.contacts, state.walls, self.wall, self.lo, self.hi)[: state.dim]
        return out


def probe_classes() -> dict:
    from .dem.probes import PROBE_KINDS as dem_probes
    from .sph.probes import PROBE_KINDS as sph_probes

    return {**sph_probes, **dem_probes, "wall_force": WallForce}
