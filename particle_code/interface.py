"""The coupling interface as seen by the particle program: the structure's wet patches.

The structure program sends the patch triangles at the handshake (vertex
coordinates, m, and connectivity, ordered counter-clockwise seen from the fluid
so that (b - a) x (c - a) points into the fluid).  Every coupling step it sends
vertex displacements and velocities; the patches move with them.

Loads come in two forms.  A prescribed field adds the force on each of the
three vertices of each triangle this rank owns into ``triangle_load``
(T_own, 3, 3) N, an accumulator zeroed every step; the vertex forces are
assembled from all triangles in triangle order (``vertex_forces``), so that
they do not depend on how many particle ranks computed them.  Particles that
touch the interface as a wall (the ``fem_interface`` entry of ``[[walls]]``)
put their reaction on the wall mesh's vertices (``state.wall_loads``,
``walls.loads``: the SPH wall terms and the DEM wall contacts, force- and
moment-exact); ``wall_vertex_loads`` reads the interface's part.
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def vertex_forces(triangles, triangle_load, n_vertices):
    """Vertex forces (V, 3) N from per-triangle vertex loads (T, 3, 3), summed in triangle order."""
    out = np.zeros((n_vertices, 3))
    for t in range(triangles.shape[0]):
        for a in range(3):
            v = triangles[t, a]
            for c in range(3):
                out[v, c] += triangle_load[t, a, c]
    return out


class InterfacePatches:
    def __init__(self, vertices: np.ndarray, triangles: np.ndarray, owned: slice | None = None):
        self.reference = np.ascontiguousarray(vertices, dtype=float)      # (V, 3) m, undeformed
        self.triangles = np.ascontiguousarray(triangles, dtype=np.int64)  # (T, 3)
        if self.triangles.size and (self.triangles.min() < 0 or self.triangles.max() >= len(self.reference)):
            raise ValueError("interface triangles refer to vertices that do not exist")
        self.owned = owned if owned is not None else slice(0, len(self.triangles))
        self.owned_triangles = self.triangles[self.owned]
        self.displacement = np.zeros_like(self.reference)                # (V, 3) m
        self.velocity = np.zeros_like(self.reference)                    # (V, 3) m/s
        self.triangle_load = np.zeros((len(self.owned_triangles), 3, 3))  # (T_own, 3, 3) N, accumulator

        self.wall_vertices = None  # indices of the interface vertices in the wall mesh

    def attach_walls(self, walls, case: dict) -> None:
        """Find the interface's vertices in the merged wall mesh (the fem_interface region)."""
        entry = next((w for w in case.get("walls") or [] if w["shape"] == "fem_interface"), None)
        if entry is None:
            return
        idx = walls.region_vertices(entry["name"])
        if len(idx) != len(self.reference) or not np.array_equal(idx, np.arange(idx[0], idx[0] + len(idx))):
            raise ValueError("the fem_interface wall does not hold the interface vertices in order")
        self.wall_vertices = idx
        self.walls = walls

    def wall_vertex_loads(self, state) -> np.ndarray | None:
        """Forces (V, 3) N the particles put on the interface as a wall this step, if any."""
        loads = getattr(state, "wall_loads", None)
        if self.wall_vertices is None or loads is None:
            return None
        return loads.force[self.wall_vertices]

    @property
    def vertices(self) -> np.ndarray:
        """Current vertex positions (m)."""
        return self.reference + self.displacement

    def move(self, displacement: np.ndarray, velocity: np.ndarray) -> None:
        """Put the patches (and the wall they are) where the structure says."""
        self.displacement[...] = displacement
        self.velocity[...] = velocity
        if self.wall_vertices is not None:
            x = self.walls.vertices.copy()
            v = self.walls.vertex_velocity.copy()
            x[self.wall_vertices] = self.vertices
            v[self.wall_vertices] = self.velocity
            self.walls.move_to(x, v)


def rigid_structure(case: dict) -> InterfacePatches | None:
    """The wet surface of ``[structure]`` held fixed, for ``structure.response = "rigid"``: the
    triangles the FEM program would send at the handshake (same mesh, same order), so that a
    rigid run differs from the coupled one only by the structure's motion.  None otherwise."""
    s = case.get("structure")
    if s is None or s["response"] != "rigid":
        return None
    from fem_code.interface import Interface
    from fem_code.model import build_mesh

    surface = Interface(build_mesh(s), s["mesh"]["element_order"], s["interface"]["region"],
                        s["interface"]["transfer"])
    return InterfacePatches(surface.vertices, surface.triangles)
