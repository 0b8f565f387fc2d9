"""Probes that see every particle set, and the table of all probe kinds.

``wall_force``: the total force (N, a vector of the case's dimension) that the
particles put on a wall region: the fluid on wall particles and on triangle
walls (``particle_code.sph.probes.fluid_wall_force``) plus the grains' contact
forces (``particle_code.dem.wall_contact.wall_loads``; blocks' corners and their
contacts with the walls' edges, ``dem.block_wall_edges``, too), restricted to the
[[walls]] entry ``wall`` (default all walls) and to the box [box_min, box_max]
(default everywhere).
"""
from __future__ import annotations

import numpy as np

from scene.schema import Bool, Float, Text, Vector

PROBES = {
    "wall_pressure": {
        "wall": Text(default=None, doc="name of a [[walls]] entry; default all walls"),
        "point": Vector(length=3, unit="m", doc="centre of the transducer, on the wall surface"),
        "radius": Float(positive=True, unit="m",
                        doc="radius of the transducer's smooth sensitivity over the wall vertices that face "
                            "as the surface at the point faces; 3 particle spacings or more"),
        "average": Bool(default=True, doc="each sample is the mean over the steps since the previous "
                                          "sample (else the last step's value)"),
    },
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

            blocks = state.grains.dem.blocks
            for c in [contacts.contacts] + (blocks.edge_lists if blocks is not None else []):
                out += wall_loads(c, state.walls, self.wall, self.lo, self.hi)[: state.dim]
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


class WallPressure(WallPressureMap):
    """Pressure (Pa) a transducer at ``point`` on a wall reads: the fluid's normal force on the
    wall vertices within ``radius`` that face as the vertex nearest the point does (unit normals
    within 25 degrees: a disc on one face does not take in the next face across an edge),
    weighted by a smooth sensitivity w = (1 - (d/r)^2)^2 of the distance d, over their
    weighted tributary area,

        p = -sum_v w_v F_v . n_v / sum_v w_v A_v.

    The particles load the vertices of the cell under their wall point, so a lattice loads
    some vertices twice and others not at all; the smooth weight over a radius of 3 particle
    spacings or more averages that out (in the 3D box at rest, dp = 0.01 m: 0.04 % off
    rho0 g d at mid-depth of a side wall and 0.03 % on the floor with r = 3 dp; 10 % and 16 %
    with an unweighted disc of 2 dp).  ``averaging_area_m2`` (the dataset's attribute) is
    sum_v w_v A_v.  With ``average`` (the default) a sample is the mean of the steps' values
    since the previous sample (weighted by their dt), as a transducer sampled at the probe
    interval reports it; without, the last step's value alone."""

    doc = "pressure on a wall transducer: smooth-weighted mean over the wall vertices of a disc"
    shape = ()
    FACING_COS = np.cos(np.radians(25.0))

    def __init__(self, spec: dict, case: dict):
        self.wall, self.lo, self.hi = spec["wall"], np.full(3, -np.inf), np.full(3, np.inf)
        self.point, self.radius = np.asarray(spec["point"], float), spec["radius"]
        self.average = spec["average"]
        self.vertices = None
        self.impulse = self.elapsed = 0.0      # Pa s and s since the last sample

    def attach(self, step, state) -> None:
        super().attach(step, state)
        walls = state.walls
        area, normal = vertex_areas_normals(walls.vertices, walls.cells)
        mine = self.vertices
        distance = np.linalg.norm(walls.vertices[mine] - self.point, axis=1)
        nearest = mine[np.argmin(distance)]
        keep = (distance < self.radius) & (normal[mine] @ normal[nearest] >= self.FACING_COS)
        if not np.any(keep):
            raise ValueError(f"probe kind \"wall_pressure\": no wall vertex within radius {self.radius:g} m of "
                             f"{self.point.tolist()} (the nearest is {distance.min():.4g} m away); raise the radius "
                             "or refine the wall's spacing")
        self.vertices = mine[keep]
        self.weight = (1.0 - (distance[keep] / self.radius) ** 2) ** 2
        # each step needs the areas and normals of the disc's vertices only: the cells around the
        # disc, renumbered over their own vertices (every step and probe, not the whole mesh)
        cells = walls.cells[np.any(np.isin(walls.cells, self.vertices), axis=1)]
        self.local_vertices = np.unique(cells)
        self.local_cells = np.searchsorted(self.local_vertices, cells)
        self.local_index = np.searchsorted(self.local_vertices, self.vertices)
        self.shape = ()
        self.attrs = {"vertex_position_m": walls.vertices[self.vertices], "vertex_weight": self.weight,
                      "averaging_area_m2": float(np.sum(self.weight * area[self.vertices]))}

    def pressure(self, state, split) -> float:
        """This step's pressure (Pa); 0 off rank 0, which holds the summed loads."""
        loads = getattr(state, "wall_loads", None)
        if loads is None or (split is not None and split.rank != 0):
            return 0.0
        area, normal = vertex_areas_normals(state.walls.vertices[self.local_vertices], self.local_cells)
        k, w = self.local_index, self.weight
        force = loads.force[self.vertices]
        return float(-np.sum(w * np.einsum("ij,ij->i", force, normal[k])) / np.sum(w * area[k]))

    def accumulate(self, state, dt: float) -> None:
        if self.average:
            self.impulse += self.pressure(state, state.decomposition) * dt
            self.elapsed += dt

    def sample_local(self, state, split) -> float:
        if self.elapsed == 0.0:
            return self.pressure(state, split)
        mean = self.impulse / self.elapsed
        self.impulse = self.elapsed = 0.0
        return mean


def probe_classes() -> dict:
    from .dem.probes import PROBE_KINDS as dem_probes
    from .sph.probes import PROBE_KINDS as sph_probes

    return {**sph_probes, **dem_probes, "wall_force": WallForce, "wall_pressure_map": WallPressureMap,
            "wall_pressure": WallPressure}
