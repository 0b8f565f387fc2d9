"""The particles' reaction on the wall mesh: per-vertex forces of one step (N).

Action and reaction: every wall force on a fluid particle (the SPH wall terms'
pressure, viscous and repulsion forces) is also scattered with the opposite sign
to the vertices of the wall cell holding its wall point, with the barycentric
coordinates of that point, into ``state.wall_loads.force`` (V, dim) N -- the
interface load the coupling sends to the FEM program
(``particle_code.interface``) and what the wall force and pressure probes read.
Its sum equals minus the total wall force on the particles to round-off
(``tests/sph/test_wall_weight.py``).  With the fluid split among ranks the
ranks' buffers are summed once per step (``particle_code.decomposition``).
"""
from __future__ import annotations

import numpy as np
from numba import njit


class WallLoads:
    """Per-vertex forces (N) that the fluid puts on the wall mesh during one step."""

    def __init__(self, n_vertices: int, dim: int):
        self.force = np.zeros((n_vertices, dim))
        self.step = -1

    def total(self) -> np.ndarray:
        return self.force.sum(axis=0)


def wall_loads(state) -> WallLoads:
    """The vertex-load buffer of ``state`` for the current step (zeroed once per step)."""
    mesh = state.walls
    loads = getattr(state, "wall_loads", None)
    if loads is None or loads.force.shape != mesh.vertices.shape:
        loads = WallLoads(mesh.n_vertices, mesh.dim)
        state.wall_loads = loads
    if loads.step != state.steps:
        loads.force.fill(0.0)
        loads.step = state.steps
    return loads


@njit(cache=True)
def scatter_reaction(force, count, cells, bary, mesh_cells, out):
    """out[v] -= sum over particles and sheets of bary_v * force (N).

    ``force`` (N, S, dim) N the force of sheet k on particle i; the reaction is
    shared among the cell's vertices by the barycentric coordinates of the wall
    point.  Serial on purpose: a scatter (several particles touch one vertex)
    would race in parallel, and it is O(N).
    """
    n, S, dim = force.shape
    nv = mesh_cells.shape[1]
    for i in range(n):
        for k in range(count[i]):
            c = cells[i, k]
            if c < 0:
                continue
            for a in range(nv):
                v = mesh_cells[c, a]
                b = bary[i, k, a]
                for d in range(dim):
                    out[v, d] -= b * force[i, k, d]

