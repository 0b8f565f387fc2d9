"""Polyhedral blocks against the convex edges and corners of the triangle-patch walls.

A block touches wall faces through its rounded corners (``polyhedra``); what those
miss is a convex wall edge or corner -- a ridge, a step's lip, the top of a box
obstacle -- meeting a block face or edge between the block's corners.  Each convex
wall edge [a, b] near a block is clipped against the block, the intersection of the
half-spaces n_f . x <= c_f of its faces (Cyrus & Beck 1978; blocks are convex, the
case check refuses others).  Where a part [t0, t1] of the edge lies inside:

- the contact normal is that of the face f* nearest to the part's deepest point,
  among the faces the wall can push the block away from (-n_f in the half-space of
  the edge's pseudonormal n_A + n_B): the least translation that clears that point;
- the part is carried by point contacts at its two ends, each as deep as it lies
  below f*: delta = c_f* - n_f* . x (>= 0 inside).  An end at a wall vertex (a corner
  inside the block) is one contact for all the edges that meet there (the shallowest);
  an end where the edge leaves the block is keyed by the edge and its side.

So a level edge under a block face carries a line load by its two ends (stiff
against rotation about both axes, as a line contact is), an edge crossing a block
edge by its deeper end, a wall corner poking into a face by the corner itself.
Each point contact is the shared contact law (``laws``) with m* = the block's mass,
R* = its corner radius, the block's surface velocity V + omega x (p - X) relative to
the wall's u(p) at p = q - (delta/2) n (q the edge point, n towards the block), where
the force acts on the block and its reaction on the wall (scattered to the vertices
of a cell of the edge, force- and moment-exact: ``walls.loads.scatter_contact_reactions``).

Convex edge: shared by two cells whose normals (into the domain) differ by more than
``MIN_ANGLE`` with the second cell's far vertex behind the first cell's plane, or an
open wall's rim (one cell).  Flat and concave edges are left to the corners (on a
flat floor an edge contact would carry the face a second time).  Block-block
edge-edge contact is not detected (a limitation stated in ``polyhedra``).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from .laws import H_DELTA, HISTORY_WIDTH, contact_law, contact_release, contact_response

MIN_ANGLE = np.radians(1.0)      # normals closer than this: a flat edge (rad)
_SEARCH = 60                     # ternary-search iterations for the deepest point (2/3^60 of the part)


class EdgeHits(NamedTuple):
    """This step's point contacts of one block with the wall edges (K rows, sorted by ``key``)."""

    key: np.ndarray          # (K,) int64: wall vertex v, or n_vertices + 2 edge + side
    edge: np.ndarray         # (K,) int64 wall edge
    t: np.ndarray            # (K,) position along the edge, 0 at edges[e, 0]
    point: np.ndarray        # (K, 3) m, the wall point q on the edge
    normal: np.ndarray       # (K, 3) unit, wall -> block
    overlap: np.ndarray      # (K,) m
    cell: np.ndarray         # (K,) int64, a wall cell of the edge (where the reaction goes)


def convex_edges(mesh, skip_cell=None, min_angle: float = MIN_ANGLE):
    """(edges (S,) int64, one cell of each (S,) int64) of the mesh's convex edges and rims, leaving
    out every edge of a cell where ``skip_cell`` (C,) bool is set."""
    ce = mesh.cell_edges
    n_cells = ce.shape[0]
    flat = ce.ravel()
    cell_of = np.repeat(np.arange(n_cells), 3)
    order = np.argsort(flat, kind="stable")
    edge_sorted = flat[order]
    first = np.searchsorted(edge_sorted, np.arange(mesh.n_edges))
    count = mesh.edge_cell_count
    cA = cell_of[order[first]]
    keep = np.zeros(mesh.n_edges, bool)
    rim = count == 1
    keep[rim] = True
    two = np.flatnonzero(count == 2)
    if two.size:
        cB = cell_of[order[first[two] + 1]]
        a = mesh.vertices[mesh.edges[two, 0]]
        far = np.array([[v for v in mesh.cells[c] if v not in mesh.edges[e]][0] for c, e in zip(cB, two)],
                       dtype=np.int64)
        nA, nB = mesh.cell_normal[cA[two]], mesh.cell_normal[cB]
        ridge = np.einsum("ij,ij->i", nA, mesh.vertices[far] - a) < 0.0
        bent = np.einsum("ij,ij->i", nA, nB) < np.cos(min_angle)
        keep[two] = ridge & bent
        if skip_cell is not None:
            keep[two] &= ~(skip_cell[cA[two]] | skip_cell[cB])
    if skip_cell is not None:
        keep[rim] &= ~skip_cell[cA[rim]]
    e = np.flatnonzero(keep)
    return e.astype(np.int64), cA[e].astype(np.int64)


@njit(cache=True, inline="always")
def _depth(face_n, face_c, f, x0, x1, x2):
    return face_c[f] - (face_n[f, 0] * x0 + face_n[f, 1] * x1 + face_n[f, 2] * x2)


@njit(cache=True)
def _least_admissible_depth(face_n, face_c, admissible, x0, x1, x2):
    best = np.inf
    arg = -1
    for f in range(face_n.shape[0]):
        if admissible[f]:
            d = _depth(face_n, face_c, f, x0, x1, x2)
            if d < best:
                best = d
                arg = f
    return best, arg


@njit(cache=True)
def edge_points(vertices, edges, edge_list, edge_normal, face_n, face_c, centre, reach, n_vertices,
                out_key, out_edge, out_t, out_point, out_normal, out_depth) -> int:
    """Point contacts of the convex wall edges ``edge_list`` with one convex block (faces n_f . x <= c_f,
    ``face_n`` outward unit normals, ``face_c`` offsets, m), within ``reach`` (m) of its ``centre``.

    Writes up to two rows per edge into the out arrays (see ``EdgeHits``); returns how many."""
    nf = face_n.shape[0]
    admissible = np.empty(nf, np.bool_)
    k = 0
    for s in range(edge_list.shape[0]):
        e = edge_list[s]
        ia, ib = edges[e, 0], edges[e, 1]
        a0, a1, a2 = vertices[ia, 0], vertices[ia, 1], vertices[ia, 2]
        d0, d1, d2 = vertices[ib, 0] - a0, vertices[ib, 1] - a1, vertices[ib, 2] - a2
        ll = d0 * d0 + d1 * d1 + d2 * d2
        u = ((centre[0] - a0) * d0 + (centre[1] - a1) * d1 + (centre[2] - a2) * d2) / ll
        u = min(max(u, 0.0), 1.0)
        r0, r1, r2 = a0 + u * d0 - centre[0], a1 + u * d1 - centre[1], a2 + u * d2 - centre[2]
        if r0 * r0 + r1 * r1 + r2 * r2 > reach * reach:
            continue
        t0, t1 = 0.0, 1.0
        inside = True
        for f in range(nf):
            den = face_n[f, 0] * d0 + face_n[f, 1] * d1 + face_n[f, 2] * d2
            num = _depth(face_n, face_c, f, a0, a1, a2)
            if den == 0.0:
                if num < 0.0:
                    inside = False
                    break
            elif den > 0.0:
                t1 = min(t1, num / den)
            else:
                t0 = max(t0, num / den)
            if t0 >= t1:
                inside = False
                break
        if not inside:
            continue
        m0, m1, m2 = edge_normal[e, 0], edge_normal[e, 1], edge_normal[e, 2]
        any_admissible = False
        for f in range(nf):
            admissible[f] = -(face_n[f, 0] * m0 + face_n[f, 1] * m1 + face_n[f, 2] * m2) >= -1e-9
            any_admissible = any_admissible or admissible[f]
        if not any_admissible:
            continue
        # the deepest point of the part: the least admissible depth is concave along it
        lo, hi = t0, t1
        for _ in range(_SEARCH):
            ta = lo + (hi - lo) / 3.0
            tb = hi - (hi - lo) / 3.0
            da, _f = _least_admissible_depth(face_n, face_c, admissible, a0 + ta * d0, a1 + ta * d1, a2 + ta * d2)
            db, _f = _least_admissible_depth(face_n, face_c, admissible, a0 + tb * d0, a1 + tb * d1, a2 + tb * d2)
            if da < db:
                lo = ta
            else:
                hi = tb
        tm = 0.5 * (lo + hi)
        dmax, fs = _least_admissible_depth(face_n, face_c, admissible, a0 + tm * d0, a1 + tm * d1, a2 + tm * d2)
        if dmax <= 0.0:
            continue
        for side in range(2):
            t = t0 if side == 0 else t1
            x0, x1, x2 = a0 + t * d0, a1 + t * d1, a2 + t * d2
            depth = _depth(face_n, face_c, fs, x0, x1, x2)
            if depth <= 0.0:
                continue
            if side == 0 and t0 == 0.0:
                out_key[k] = ia
            elif side == 1 and t1 == 1.0:
                out_key[k] = ib
            else:
                out_key[k] = n_vertices + 2 * e + side
            out_edge[k] = e
            out_t[k] = t
            out_point[k, 0], out_point[k, 1], out_point[k, 2] = x0, x1, x2
            out_normal[k, 0], out_normal[k, 1], out_normal[k, 2] = -face_n[fs, 0], -face_n[fs, 1], -face_n[fs, 2]
            out_depth[k] = depth
            k += 1
    return k


def block_edge_hits(mesh, edge_list, edge_cell, block_faces, centre, reach) -> EdgeHits:
    """This step's contacts of a block (``block_faces``: its faces as a ``WallMesh`` moved with it, normals
    outward) with the convex edges ``edge_list`` of the wall ``mesh``."""
    n = block_faces.cell_normal
    off = np.einsum("ij,ij->i", n, block_faces.vertices[block_faces.cells[:, 0]])
    cap = 2 * len(edge_list)
    key, edge = np.empty(cap, np.int64), np.empty(cap, np.int64)
    t, depth = np.empty(cap), np.empty(cap)
    point, normal = np.empty((cap, 3)), np.empty((cap, 3))
    k = edge_points(mesh.vertices, mesh.edges, edge_list, mesh.edge_normal, n, off, np.asarray(centre, float),
                    float(reach), mesh.n_vertices, key, edge, t, point, normal, depth)
    order = np.lexsort((depth[:k], key[:k]))     # by key; a shared corner's shallowest first
    key = key[:k][order]
    first = np.ones(k, bool)
    first[1:] = key[1:] != key[:-1]
    sel = order[first]
    cell = edge_cell[np.searchsorted(edge_list, edge[sel])]
    return EdgeHits(key[first], edge[sel], t[sel], point[sel], normal[sel], depth[sel], cell)


@njit(cache=True)
def carry_point_history(new_keys, new_overlap, new_vn, old_keys, old_hist, old_vel, old_normal, new_hist, dt):
    """History rows of the new contacts from the old ones by key (sorted ascending, both); a new contact
    starts with the previous overlap delta + v_n dt.  Returns the energy released by the ended contacts
    (``laws.contact_release``, with their surface's velocity ``old_vel`` relative to the wall now)."""
    no = old_keys.shape[0]
    claimed = np.zeros(no, np.bool_)
    a = 0
    for k in range(new_keys.shape[0]):
        while a < no and old_keys[a] < new_keys[k]:
            a += 1
        if a < no and old_keys[a] == new_keys[k]:
            claimed[a] = True
            for q in range(HISTORY_WIDTH):
                new_hist[k, q] = old_hist[a, q]
        else:
            for q in range(HISTORY_WIDTH):
                new_hist[k, q] = 0.0
            new_hist[k, H_DELTA] = new_overlap[k] + new_vn[k] * dt
    released = 0.0
    for b in range(no):
        if not claimed[b]:
            nx, ny, nz = old_normal[b, 0], old_normal[b, 1], old_normal[b, 2]
            vx, vy, vz = old_vel[b, 0], old_vel[b, 1], old_vel[b, 2]
            vn = vx * nx + vy * ny + vz * nz
            row = old_hist[b:b + 1].copy()
            released += contact_release(row, 0, old_hist[b, H_DELTA] - vn * dt, vx - vn * nx, vy - vn * ny,
                                        vz - vn * nz, dt)
    return released


@njit(cache=True)
def point_contact_forces(law_code, table, block_material, wall_material, mass, corner_radius, centre, velocity,
                         omega, point, normal, overlap, wall_vel, hist, out_force, out_energy, out_diss, dt,
                         no_tension):
    """Forces (N) on the block of its point contacts with the wall; returns (force (3,), torque about the
    centre (3,)).  p = q - (delta/2) n is where the pair acts."""
    F = np.zeros(3)
    T = np.zeros(3)
    mj = block_material if wall_material < 0 else wall_material
    for k in range(point.shape[0]):
        nx, ny, nz = normal[k, 0], normal[k, 1], normal[k, 2]
        delta = overlap[k]
        r0 = point[k, 0] - 0.5 * delta * nx - centre[0]
        r1 = point[k, 1] - 0.5 * delta * ny - centre[1]
        r2 = point[k, 2] - 0.5 * delta * nz - centre[2]
        vx = velocity[0] + omega[1] * r2 - omega[2] * r1 - wall_vel[k, 0]
        vy = velocity[1] + omega[2] * r0 - omega[0] * r2 - wall_vel[k, 1]
        vz = velocity[2] + omega[0] * r1 - omega[1] * r0 - wall_vel[k, 2]
        fel, cn, kt, ct, mu, un = contact_law(law_code, delta, mass, corner_radius, block_material, mj, table)
        fx, fy, fz, fn, dis, et = contact_response(nx, ny, nz, vx, vy, vz, delta, fel, cn, kt, ct, mu, un,
                                                   hist, k, dt, no_tension)
        out_force[k, 0], out_force[k, 1], out_force[k, 2] = fx, fy, fz
        out_energy[k] = et
        out_diss[k] = dis
        F[0] += fx
        F[1] += fy
        F[2] += fz
        T[0] += r1 * fz - r2 * fy
        T[1] += r2 * fx - r0 * fz
        T[2] += r0 * fy - r1 * fx
    return F, T


class EdgeContactList:
    """Persistent point contacts of one block with the wall edges, their springs and last forces.

    ``hits.sphere`` (the block's body index per contact) and ``force`` (on the block, N) let the
    grains' wall-force probe (``wall_contact.wall_loads``) read them as it reads sphere contacts."""

    class _Hits(NamedTuple):
        sphere: np.ndarray
        cell: np.ndarray
        point: np.ndarray

    def __init__(self):
        self.keys = np.zeros(0, np.int64)
        self.xi = np.zeros((0, HISTORY_WIDTH))
        self.normal = np.zeros((0, 3))
        self.point = np.zeros((0, 3))
        self.wall_velocity = np.zeros((0, 3))
        self.force = np.zeros((0, 3))
        self.hits = None

    def surface_velocity(self, points, velocity, omega, centre, wall_velocity):
        """The block's surface velocity at ``points`` relative to the wall (m/s)."""
        return velocity + np.cross(omega, points - centre) - wall_velocity

    def update(self, hits: EdgeHits, wall_velocity, body, velocity, omega, centre, dt) -> float:
        """Take this step's contacts, carrying the springs by key; returns the energy the ended ones released."""
        vn = np.einsum("ij,ij->i", self.surface_velocity(hits.point, velocity, omega, centre, wall_velocity),
                       hits.normal)
        old_vel = self.surface_velocity(self.point, velocity, omega, centre, self.wall_velocity)
        xi = np.zeros((len(hits.key), HISTORY_WIDTH))
        released = carry_point_history(hits.key, hits.overlap, vn, self.keys, self.xi, old_vel, self.normal, xi, dt)
        self.keys, self.xi, self.normal, self.point, self.wall_velocity = (hits.key, xi, hits.normal, hits.point,
                                                                           wall_velocity)
        self.hits = self._Hits(np.full(len(hits.key), body, np.int64), hits.cell, hits.point)
        self.force = np.zeros((len(hits.key), 3))
        return float(released)
