"""The coupling interface as seen by the particle program: the structure's wet patches.

The structure program sends the patch triangles at the handshake (vertex
coordinates, m, and connectivity, ordered counter-clockwise seen from the fluid
so that (b - a) x (c - a) points into the fluid).  Every coupling step it sends
vertex displacements and velocities; the patches move with them.

Loads are kept per triangle: effects add the force on each of the three
vertices of each triangle this rank owns into ``triangle_load`` (T_own, 3, 3) N,
an accumulator zeroed every step.  The vertex forces are assembled from all
triangles in triangle order (``vertex_forces``), so that the forces sent to the
structure do not depend on how many particle ranks computed them.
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

    @property
    def vertices(self) -> np.ndarray:
        """Current vertex positions (m)."""
        return self.reference + self.displacement

    def move(self, displacement: np.ndarray, velocity: np.ndarray) -> None:
        self.displacement[...] = displacement
        self.velocity[...] = velocity
