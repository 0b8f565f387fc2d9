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



@njit(cache=True)
def _barycentric(p, vertices, cell, out):
    """Barycentric coordinates of point p in the plane of a triangle (or on the line of a segment)."""
    a = vertices[cell[0]]
    if cell.shape[0] == 2:
        e = vertices[cell[1]] - a
        s = ((p - a) @ e) / (e @ e)
        out[0], out[1] = 1.0 - s, s
        return
    v0, v1, v2 = vertices[cell[1]] - a, vertices[cell[2]] - a, p - a
    d00, d01, d11 = v0 @ v0, v0 @ v1, v1 @ v1
    d20, d21 = v2 @ v0, v2 @ v1
    det = d00 * d11 - d01 * d01
    out[1] = (d11 * d20 - d01 * d21) / det
    out[2] = (d00 * d21 - d01 * d20) / det
    out[0] = 1.0 - out[1] - out[2]


@njit(cache=True)
def scatter_contact_reactions(cells, point, normal, overlap, force, vertices, mesh_cells, out):
    """out[v] -= the reaction of each grain-wall contact force, force- and moment-exact (N).

    Contact k pushes its sphere with ``force`` F at p = q - (delta/2) n (q the wall point
    ``point``, n the unit ``normal`` towards the sphere, delta the ``overlap``): the sphere's
    torque -a n x F, a = r - delta/2, is exactly that lever.  The wall receives -F at p.
    Shared among the cell's vertices by barycentric coordinates (linear: sum b_a x_a = x),
    the tangential part F_t at q, the normal part f n (f = F.n) at q + w with
    w = (delta/2) F_t / f, which has the moment of p: (q + w) x f n + q x F_t = p x F.
    So the vertex forces sum to -F and their moment about any point is that of -F at p.
    """
    dim = point.shape[1]
    nv = mesh_cells.shape[1]
    bq = np.empty(nv)
    bw = np.empty(nv)
    x = np.empty(dim)
    for k in range(cells.shape[0]):
        c = mesh_cells[cells[k]]
        f = 0.0
        for d in range(dim):
            f += force[k, d] * normal[k, d]
        _barycentric(point[k], vertices, c, bq)
        if f != 0.0:
            for d in range(dim):
                x[d] = point[k, d] + 0.5 * overlap[k] * (force[k, d] - f * normal[k, d]) / f
            _barycentric(x, vertices, c, bw)
        else:
            bw[:] = bq
        for a in range(nv):
            for d in range(dim):
                tangential = force[k, d] - f * normal[k, d]
                out[c[a], d] -= bq[a] * tangential + bw[a] * f * normal[k, d]


@njit(cache=True)
def scatter_contact_couples(cells, normal, couple, vertices, mesh_cells, out):
    """out[v] += normal vertex forces that carry minus each contact's couple (N).

    A rolling-resistance couple M on the sphere (perpendicular to the contact normal n)
    has the reaction -M on the wall, a couple with no net force: on a triangle, forces
    f_a n at its vertices with f_a = grad(phi_a) . (M x n) (phi_a the linear hat
    functions) sum to zero (sum grad phi_a = 0) and have the moment
    (sum f_a x_a) x n = (M x n) x n = -M about any point (sum x_a grad phi_a = the
    in-plane identity).  A component of M along n (none for rolling) is not carried.
    """
    for k in range(cells.shape[0]):
        c = mesh_cells[cells[k]]
        a, b, d = vertices[c[0]], vertices[c[1]], vertices[c[2]]
        e1, e2 = b - a, d - a
        g11, g12, g22 = e1 @ e1, e1 @ e2, e2 @ e2
        det = g11 * g22 - g12 * g12
        grad_b = (g22 * e1 - g12 * e2) / det
        grad_d = (g11 * e2 - g12 * e1) / det
        n = normal[k]
        m = couple[k]
        g = np.array([m[1] * n[2] - m[2] * n[1], m[2] * n[0] - m[0] * n[2], m[0] * n[1] - m[1] * n[0]])
        fb, fd = grad_b @ g, grad_d @ g
        fa = -fb - fd
        for q in range(3):
            out[c[0], q] += fa * n[q]
            out[c[1], q] += fb * n[q]
            out[c[2], q] += fd * n[q]
