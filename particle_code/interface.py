"""The coupling interface as seen by the particle program: the structure's wet patches.

The structure program sends the patch triangles at the handshake (vertex
coordinates, m, and connectivity, ordered counter-clockwise seen from the fluid
so that (b - a) x (c - a) points into the fluid).  Every coupling step it sends
vertex displacements and velocities; the patches move with them.  Effects that
load the structure add the force the particles (or a prescribed field) put on
each patch vertex into ``vertex_force`` (N), an accumulator zeroed every step.
"""
from __future__ import annotations

import numpy as np


class InterfacePatches:
    def __init__(self, vertices: np.ndarray, triangles: np.ndarray):
        self.reference = np.ascontiguousarray(vertices, dtype=float)      # (V, 3) m, undeformed
        self.triangles = np.ascontiguousarray(triangles, dtype=np.int64)  # (T, 3)
        if self.triangles.size and (self.triangles.min() < 0 or self.triangles.max() >= len(self.reference)):
            raise ValueError("interface triangles refer to vertices that do not exist")
        self.displacement = np.zeros_like(self.reference)                # (V, 3) m
        self.velocity = np.zeros_like(self.reference)                    # (V, 3) m/s
        self.vertex_force = np.zeros_like(self.reference)                # (V, 3) N, accumulator

    @property
    def vertices(self) -> np.ndarray:
        """Current vertex positions (m)."""
        return self.reference + self.displacement

    def move(self, displacement: np.ndarray, velocity: np.ndarray) -> None:
        self.displacement[...] = displacement
        self.velocity[...] = velocity
