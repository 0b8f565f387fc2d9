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
    "wall_pressure_map": {
        "wall": Text(default=None, doc="name of a [[walls]] entry; default all walls"),
        "box_min": Vector(default=None, length="dim", unit="m", doc="lower corner of the region; default everywhere"),
        "box_max": Vector(default=None, length="dim", unit="m", doc="upper corner of the region"),
    },
    "wall_force": {
        "wall": Text(default=None, doc="name of a [[walls]] entry; default all walls (and wall particles)"),
        "box_min": Vector(default=None, length="dim", unit="m", doc="lower corner of the region; default everywhere"),
        "box_max": Vector(default=None, length="dim", unit="m", doc="upper corner of the region"),
    },
}


def wall_region(spec: dict, case: dict) -> tuple[str | None, np.ndarray, np.ndarray]:
    """(wall name or None, box_min, box_max) of a probe on a wall region; the box is everywhere
    where the probe gives none (m)."""
    dim = case["case"]["dimension"]
    lo = np.full(dim, -np.inf) if spec["box_min"] is None else np.asarray(spec["box_min"], float)
    hi = np.full(dim, np.inf) if spec["box_max"] is None else np.asarray(spec["box_max"], float)
    return spec["wall"], lo, hi


class WallForce:
    unit = "N"
    doc = "force of the particles (fluid and grains) on a wall region"

    def __init__(self, spec: dict, case: dict):
        self.shape = (case["case"]["dimension"],)
        self.wall, self.lo, self.hi = wall_region(spec, case)

    def sample(self, state, t) -> np.ndarray:
        return self.sample_local(state, None)

    def sample_local(self, state, split) -> np.ndarray:
        """This rank's share when the fluid is split among ranks (``split``); the whole force without."""
        out = np.zeros(state.dim)
        if state.fluid is not None:
            from .sph.probes import fluid_wall_force

            out += fluid_wall_force(state, self.lo, self.hi, self.wall, split)
        contacts = state.grains.dem.walls if state.grains is not None else None
        if contacts is not None and state.walls is not None:
            from .dem.wall_contact import wall_loads

            out += wall_loads(contacts.contacts, state.walls, self.wall, self.lo, self.hi)[: state.dim]
        return out


def vertex_areas_normals(vertices: np.ndarray, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tributary area (m^2, a third of each adjacent triangle's) and area-weighted unit normal
    (pointing into the fluid) of every vertex of a triangle mesh."""
    a, b, c = (vertices[cells[:, k]] for k in range(3))
    cross = 0.5 * np.cross(b - a, c - a)
    area = np.linalg.norm(cross, axis=1)
    vertex_area = np.zeros(len(vertices))
    normal = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(vertex_area, cells[:, k], area / 3)
        np.add.at(normal, cells[:, k], cross)
    length = np.linalg.norm(normal, axis=1)
    return vertex_area, normal / np.where(length > 0, length, 1.0)[:, None]


class WallPressureMap:
    """Pressure (Pa) on each wall vertex of a region: p_v = -F_v . n_v / A_v, F_v the force the
    fluid's wall terms put on the vertex, n_v its normal (into the fluid), A_v its tributary
    area; one value per vertex and sample (triangle walls, 3D).  The dataset's attributes hold
    the vertices' initial positions (m) and areas (m^2), for impact areas and maps."""

    unit = "Pa"
    doc = "pressure on the wall vertices of a region"

    def __init__(self, spec: dict, case: dict):
        self.wall, self.lo, self.hi = wall_region(spec, case)
        self.vertices = None

    def attach(self, step, state) -> None:
        if state.walls is None or state.dim != 3:
            raise ValueError("probe kind \"wall_pressure_map\" needs triangle walls ([[walls]]) in 3D")
        from .sph.probes import wall_vertices_in

        self.vertices = np.nonzero(wall_vertices_in(state.walls, self.wall, self.lo, self.hi))[0]
        if len(self.vertices) == 0:
            raise ValueError("probe kind \"wall_pressure_map\": no wall vertex in its region")
        self.shape = (len(self.vertices),)
        area, _ = vertex_areas_normals(state.walls.vertices, state.walls.cells)
        self.attrs = {"vertex_position_m": state.walls.vertices[self.vertices], "vertex_area_m2": area[self.vertices]}

    def sample(self, state, t) -> np.ndarray:
        return self.sample_local(state, None)

    def sample_local(self, state, split) -> np.ndarray:
        loads = getattr(state, "wall_loads", None)
        if loads is None or (split is not None and split.rank != 0):  # rank 0 holds the summed loads
            return np.zeros(len(self.vertices))
        walls = state.walls
        area, normal = vertex_areas_normals(walls.vertices, walls.cells)
        k = self.vertices
        return -np.einsum("ij,ij->i", loads.force[k], normal[k]) / area[k]


def probe_classes() -> dict:
    from .dem.probes import PROBE_KINDS as dem_probes
    from .sph.probes import PROBE_KINDS as sph_probes

    return {**sph_probes, **dem_probes, "wall_force": WallForce, "wall_pressure_map": WallPressureMap}
