"""Wall-weight boundary of the SPH fluid against triangle-patch walls (Harada et al. 2007 type).

Three effects, so that a case turns each wall term on by name:

- ``wall_weight`` (phase "density"): finds, for every fluid particle, the wall
  *sheets* within the kernel support (the nearest wall point from
  ``walls.query.nearest_wall``; plus, near a concave crease such as a tank's
  floor-wall edge or a box corner, the nearest point of each other face group
  whose normal differs by more than ``crease_angle`` and that faces the first),
  their signed distance d, normal n, wall velocity v_w and the walls' Meyer mean
  curvature kappa there, and adds the wall term of the continuity equation to
  the ``density_rate``.
- ``wall_pressure`` (phase "forces"): the wall's share of the symmetric pressure
  gradient into ``acceleration``.
- ``wall_viscosity`` (phase "forces"): the Morris no-slip viscous term with the
  wall velocity into ``acceleration``.

The wall region behind each sheet is filled, in the continuous sense, with
"mirror" fluid of the particle's own density rho_a, pressure p_a and the wall
velocity (Harada et al. 2007 sec. 3; Mitsume et al. 2015, Comput. Part. Mech.
2:73, for polygon walls).  With the tabulated integrals of ``wall_tables``
(Z, G = |grad Z| = int_wall W dA, N = int_Omega -W'(r)/r dV, functions of
d/h and kappa h) the sums over that mirror fluid become, per sheet k,

    drho_a/dt += -rho_a G_k (v_a - v_w,k) . n_k                    kg/(m^3 s)
    dv_a/dt   += 2 (p_a / rho_a) G_k n_k                           m/s^2
    dv_a/dt   += -2 nu_w N_k (v_a - v_w,k)                         m/s^2

The first is the time derivative of the wall density rho_a Z(d) along the
particle's motion relative to the wall (Koschier & Bender 2017 / Bender et al.
2019 "volume maps": d/dt int_Omega W = (v_a - v_w) . grad Z), i.e. the
continuity form of Harada's wall density, consistent with ``continuity_density``
of the SPH core (which integrates the density; there is no summation density to
add rho Z to, so Z itself is kept only in the field ``wall_weight`` for
diagnostics and probes).  The second is the ghost sum
-sum m_j (p_a/rho_a^2 + p_j/rho_j^2) grad W with p_j = p_a, rho_j = rho_a: it
cancels, for a uniform pressure, exactly the part of the fluid's own sum lost
by truncation at the wall, so a fluid at uniform pressure feels no wall force.
The third is Morris et al. (1997, eq. 8) against mirror fluid moving with the
wall (no-slip; moving and deforming walls through v_w), with
nu_w = nu + alpha c0 h / (2 (dim + 2)) (the laminar viscosity of ``[fluid]``
plus an optional artificial part, Monaghan 2005, Rep. Prog. Phys. 68:1703,
eq. 4.8/4.9 with alpha of the artificial viscosity).

Near a concave crease the region behind two sheets is the union of two
half-spaces; adding both sheets counts the wedge behind both twice (at a 90 deg
edge of a box that wedge is a quadrant, a quarter of the kernel at the edge).
``corner_overlap = true`` (default) subtracts, for sheet pairs that meet at
about a right angle, the quadrant integrals of ``wall_tables.quadrant_tables``
(as lattice sums, ``lattice_quadrant_tables``, with the lattice tables) from the
weights and from the hydrostatic moments of ``wall_pressure``.

Action and reaction: every wall force on a particle (pressure, viscous,
repulsion) is also scattered with the opposite sign to the vertices of the
wall cell holding the sheet's wall point, with the barycentric coordinates of
that point, into ``state.wall_loads.force`` (V, dim) N -- the interface load the
coupling sends to the FEM program.  Its sum equals minus the total wall force
on the fluid to round-off (``tests/sph/test_wall_weight.py``).
"""
from __future__ import annotations

import math
import warnings

import numpy as np
from numba import njit, prange

from scene.effects import Effect, register
from scene.schema import Bool, Choice, Float

from ..walls.geometry import closest_point_on_segment_xy, closest_point_on_triangle_xyz, smoothing_group_normals
from . import wall_tables as wt
from .neighbour_search import context

MAX_SHEETS = 3   # a box corner in 3D has three walls


# ----------------------------------------------------------------- wall loads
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


# ----------------------------------------------------------------- geometry kernels
@njit(cache=True)
def _closest(px, py, pz, c, vertices, cells, dim):
    """Closest point on cell c and its barycentric coordinates (u, v, w)."""
    if dim == 3:
        i, j, k = cells[c, 0], cells[c, 1], cells[c, 2]
        qx, qy, qz, u, v, w, code = closest_point_on_triangle_xyz(
            px, py, pz, vertices[i, 0], vertices[i, 1], vertices[i, 2],
            vertices[j, 0], vertices[j, 1], vertices[j, 2], vertices[k, 0], vertices[k, 1], vertices[k, 2])
        return qx, qy, qz, u, v, w
    i, j = cells[c, 0], cells[c, 1]
    qx, qy, t, code = closest_point_on_segment_xy(px, py, vertices[i, 0], vertices[i, 1],
                                                  vertices[j, 0], vertices[j, 1])
    return qx, qy, 0.0, 1.0 - t, t, 0.0


@njit(cache=True, parallel=True)
def find_sheets(pos, vertices, cells, cell_normal, vertex_velocity, lo, bin_size, nb, bin_start, bin_cells,
                cutoff, crease_cos, gap, d1, n1, q1, c1, vw1,
                dist, normal, cell, bary, wvel, count):
    """Wall sheets of each particle (up to S): the nearest wall point, then concave creases.

    Sheet 0 is the nearest wall point (d1, n1, q1, c1, vw1 from
    ``walls.query.nearest_wall``).  A further sheet is the nearest point of the
    cells within ``cutoff`` whose face normal makes an angle above the crease
    angle with every sheet's normal (n_c . n_k < ``crease_cos``) and which faces
    every sheet and is faced by it ((q_c - q_k) . n_k > gap and
    (q_k - q_c) . n_c > gap): a concave edge or corner (a tank's floor and side
    wall).  Convex creases (the edge of an obstacle) do not qualify: there the
    region behind the wall is smaller than behind one sheet and the nearest
    point alone is used.  Writes dist (N, S) m signed, normal (N, S, dim),
    cell (N, S), bary (N, S, 3), wvel (N, S, dim) m/s, count (N,).
    """
    n, dim = pos.shape
    S = dist.shape[1]
    cut2 = cutoff * cutoff
    nvc = cells.shape[1]
    for i in prange(n):
        count[i] = 0
        if c1[i] < 0:
            continue
        px = pos[i, 0]
        py = pos[i, 1]
        pz = pos[i, 2] if dim == 3 else 0.0
        # sheet 0
        dist[i, 0] = d1[i]
        qs = np.zeros((S, 3))
        ns = np.zeros((S, 3))
        for d in range(dim):
            normal[i, 0, d] = n1[i, d]
            wvel[i, 0, d] = vw1[i, d]
            qs[0, d] = q1[i, d]
            ns[0, d] = n1[i, d]
        cell[i, 0] = c1[i]
        qx, qy, qz, u, v, w = _closest(qs[0, 0], qs[0, 1], qs[0, 2], c1[i], vertices, cells, dim)
        bary[i, 0, 0] = u
        bary[i, 0, 1] = v
        bary[i, 0, 2] = w
        m = 1
        b = -1
        ix = int(math.floor((px - lo[0]) / bin_size))
        iy = int(math.floor((py - lo[1]) / bin_size))
        iz = int(math.floor((pz - lo[2]) / bin_size))
        if 0 <= ix < nb[0] and 0 <= iy < nb[1] and 0 <= iz < nb[2]:
            b = (ix * nb[1] + iy) * nb[2] + iz
        while b >= 0 and m < S:
            best = cut2
            bc = -1
            bq = np.zeros(3)
            bb = np.zeros(3)
            for kk in range(bin_start[b], bin_start[b + 1]):
                c = bin_cells[kk]
                ok = True
                for s in range(m):
                    dot = 0.0
                    for d in range(dim):
                        dot += cell_normal[c, d] * ns[s, d]
                    if dot >= crease_cos:
                        ok = False
                        break
                if not ok:
                    continue
                qx, qy, qz, u, v, w = _closest(px, py, pz, c, vertices, cells, dim)
                d2 = (px - qx) ** 2 + (py - qy) ** 2 + (pz - qz) ** 2
                if d2 >= best:
                    continue
                q = (qx, qy, qz)
                for s in range(m):
                    a1 = 0.0
                    a2 = 0.0
                    for d in range(dim):
                        a1 += (q[d] - qs[s, d]) * ns[s, d]
                        a2 += (qs[s, d] - q[d]) * cell_normal[c, d]
                    if a1 <= gap or a2 <= gap:
                        ok = False
                        break
                if not ok:
                    continue
                best = d2
                bc = c
                bq[0], bq[1], bq[2] = qx, qy, qz
                bb[0], bb[1], bb[2] = u, v, w
            if bc < 0:
                break
            sgn = 0.0
            for d in range(dim):
                sgn += ((px, py, pz)[d] - bq[d]) * cell_normal[bc, d]
            dist[i, m] = math.sqrt(best) if sgn >= 0.0 else -math.sqrt(best)
            for d in range(dim):
                normal[i, m, d] = cell_normal[bc, d]
                ns[m, d] = cell_normal[bc, d]
                qs[m, d] = bq[d]
                vel = 0.0
                for a in range(nvc):
                    vel += bb[a] * vertex_velocity[cells[bc, a], d]
                wvel[i, m, d] = vel
            for a in range(3):
                bary[i, m, a] = bb[a]
            cell[i, m] = bc
            m += 1
        count[i] = m


@njit(cache=True, parallel=True)
def smooth_sheet_normals(count, cell, bary, corner_normal, normal):
    """normal[i, k] = the barycentric interpolation of the cell's corner normals at the wall point, unit.

    ``corner_normal`` (C, nv, dim): the normal of the cell's smoothing group at each
    corner (``corner_normals``; the vertex pseudonormal at a smooth vertex).  On a faceted
    approximation of a smooth wall (a cylinder of 63 facets, the FEM wet surface)
    the facet normal jumps by the facet angle at every edge (5.7 deg there); the
    mirror-pressure force 2 (p/rho) G n, of order g, then has a tangential part that
    jumps by g sin(5.7 deg) and traps the first particle row in wells at the facet
    centres (measured: a growing ring motion, 4e-2 sqrt(gH) at 0.15 s).  The
    interpolated (Phong) normal is continuous across smooth edges and equals the
    face normal on flat patches; next to a crease it is the normal of the cell's
    own side (the side wall's radial normal along a tank's floor edge, where the
    facet normals had trapped the corner ring azimuthally at 2e-3 sqrt(gH)).
    """
    n, S = cell.shape
    dim = normal.shape[2]
    nv = corner_normal.shape[1]
    for i in prange(n):
        for k in range(count[i]):
            c = cell[i, k]
            if c < 0:
                continue
            s = 0.0
            tmp = np.zeros(3)
            for d in range(dim):
                acc = 0.0
                for a in range(nv):
                    acc += bary[i, k, a] * corner_normal[c, a, d]
                tmp[d] = acc
                s += acc * acc
            if s > 0.0:
                s = 1.0 / math.sqrt(s)
                for d in range(dim):
                    normal[i, k, d] = tmp[d] * s


def corner_normals(mesh) -> np.ndarray:
    """(C, nv, dim) unit normals at the corners of each cell: the normal of its smoothing group there."""
    return smoothing_group_normals(mesh.vertices, mesh.cells, mesh.cell_normal, mesh.crease_angle)


# ----------------------------------------------------------------- weight kernels
@njit(cache=True, parallel=True)
def sheet_weights(h, count, dist, kappa, normal, overlap,
                  q0, dq, z, g, n, dqc, k0, dk, dz, dg, dn, Q,
                  oq0, odq, oz, og, on, Zs, Gs, Ns, Zsum):
    """Per sheet: Z, G (1/m) and N (1/m^2) from the tables; Zsum the total wall weight.

    Near a right-angle concave crease (|n_k . n_l| < 0.1, ``overlap``) the
    quadrant behind both sheets is counted once: Z -= Zq, and its gradient and
    viscous integral are shared out between the two sheets (each sheet's G, N
    lose the quadrant's part along their own normal; Koschier & Bender 2017
    make the same point for meshes with creases).
    """
    nn, S = dist.shape
    dim = normal.shape[2]
    for i in prange(nn):
        tot = 0.0
        for k in range(count[i]):
            kh = kappa[i, k] * h
            Zk, Gk, Nk = wt.lookup(dist[i, k] / h, kh, q0, dq, z, g, n, dqc, k0, dk, dz, dg, dn, Q)
            Zs[i, k] = Zk
            Gs[i, k] = Gk / h
            Ns[i, k] = Nk / (h * h)
            tot += Zk
        if overlap:
            for k in range(count[i]):
                for l in range(k + 1, count[i]):
                    dot = 0.0
                    for d in range(dim):
                        dot += normal[i, k, d] * normal[i, l, d]
                    if abs(dot) > 0.1:
                        continue
                    qk = dist[i, k] / h
                    ql = dist[i, l] / h
                    zq, gk, gl, nq = wt.quadrant_lookup(qk, ql, oq0, odq, oz, og, on, Q)
                    tot -= zq
                    Gs[i, k] -= gk / h
                    Gs[i, l] -= gl / h
                    # the quadrant's viscous integral was counted in both sheets: remove half from each
                    Ns[i, k] -= 0.5 * nq / (h * h)
                    Ns[i, l] -= 0.5 * nq / (h * h)
        Zsum[i] = tot


@njit(cache=True, parallel=True)
def wall_density_rate(rho, v, count, normal, wvel, Gs, drho):
    """drho_a/dt += -rho_a sum_k G_k (v_a - v_w,k) . n_k   (kg/(m^3 s))."""
    n, dim = v.shape
    for i in prange(n):
        acc = 0.0
        for k in range(count[i]):
            vn = 0.0
            for d in range(dim):
                vn += (v[i, d] - wvel[i, k, d]) * normal[i, k, d]
            acc -= Gs[i, k] * vn
        drho[i] += rho[i] * acc


@njit(cache=True, parallel=True)
def wall_pressure_acceleration(h, p, rho, mass, count, dist, normal, Gs, Zs, body, q0, dq, ztab, mnn, mtt, Q,
                               curved_tangent, overlap, oq0, odq, om11, om12, omtt, acc, force):
    """Mirror-fluid pressure per sheet k (m/s^2); force[a, k] = m_a times sheet k's part (N).

        dv_a/dt += 2 (p_a/rho_a) G_k n_k + M_nn (b.n_k) n_k + M_tt (b - (b.n_k) n_k)

    The first term is the mirror at the particle's own pressure; the second and
    third the hydrostatic rise of the mirror pressure with depth behind the wall,
    p_j = p_a + rho_a b.(x_j - x_a) for the body acceleration b (gravity minus the
    base acceleration; Adami et al. 2012 eq. 27 use the same idea for wall
    particles): -(1/rho_a) int_Omega (p_j - p_a) grad W dV = M b with the moment
    tensor M = int_Omega (W'/r) s s dV (s = x_j - x_a) of the flat tables.  With
    ``body`` = 0 only the first term is left.  Near a right-angle concave crease
    (``overlap``, as in ``sheet_weights``) the quadrant behind both sheets lies in
    both half-spaces: its moment (``wall_tables.quadrant_moments``) is taken off
    once, half from each sheet.

    M is the flat wall's unless ``curved_tangent``: then the tangential moment
    follows the wall's curvature, M_tt = M_tt,flat - (Z_k - Z_flat(d_k)).  By parts
    along a tangent t, M_tt = -Z + (a surface term that vanishes where the wall's
    normal stays normal to t), so M_tt = -Z(d, kappa) exactly along a straight
    generator of the wall (the axis of an upright cylinder: the direction of g on its
    side wall); across a curved direction the same correction is the first-order
    estimate.  The flat value stays the table's (lattice sums with ``table =
    "lattice"``), the curvature difference is the continuous one of Z.
    """
    n, dim = acc.shape
    for i in prange(n):
        s = 2.0 * p[i] / rho[i]
        for k in range(count[i]):
            mn, mt = wt.moment_lookup(dist[i, k] / h, q0, dq, mnn, mtt, Q)
            if curved_tangent and dist[i, k] < Q * h:
                mt -= Zs[i, k] - wt.flat_weight(dist[i, k] / h, q0, dq, ztab)
            bn = 0.0
            for d in range(dim):
                bn += body[d] * normal[i, k, d]
            for d in range(dim):
                nd = normal[i, k, d]
                a = s * Gs[i, k] * nd + mn * bn * nd + mt * (body[d] - bn * nd)
                acc[i, d] += a
                force[i, k, d] += mass[i] * a
        if not overlap:
            continue
        for k in range(count[i]):
            for l in range(k + 1, count[i]):
                dot = 0.0
                b1 = 0.0
                b2 = 0.0
                for d in range(dim):
                    dot += normal[i, k, d] * normal[i, l, d]
                    b1 += body[d] * normal[i, k, d]
                    b2 += body[d] * normal[i, l, d]
                if abs(dot) > 0.1:
                    continue
                m11, m22, m12, mtq = wt.quadrant_moments(dist[i, k] / h, dist[i, l] / h, oq0, odq, om11, om12,
                                                         omtt, Q)
                for d in range(dim):
                    n1 = normal[i, k, d]
                    n2 = normal[i, l, d]
                    a = -((m11 * b1 + m12 * b2) * n1 + (m12 * b1 + m22 * b2) * n2
                          + mtq * (body[d] - b1 * n1 - b2 * n2))
                    acc[i, d] += a
                    force[i, k, d] += 0.5 * mass[i] * a
                    force[i, l, d] += 0.5 * mass[i] * a


@njit(cache=True, parallel=True)
def wall_viscous_acceleration(nu, v, mass, count, wvel, Ns, acc, force):
    """dv_a/dt += -2 nu sum_k N_k (v_a - v_w,k) (m/s^2); force[a, k] = m_a times sheet k's part (N)."""
    n, dim = acc.shape
    for i in prange(n):
        for k in range(count[i]):
            for d in range(dim):
                a = -2.0 * nu * Ns[i, k] * (v[i, d] - wvel[i, k, d])
                acc[i, d] += a
                force[i, k, d] += mass[i] * a


# ----------------------------------------------------------------- shared wiring
class WallContext:
    """Per-step wall sheets of the fluid particles (on ``state.wall_sph``)."""

    def __init__(self, n: int, dim: int):
        self.resize(n, dim)
        self.step = -1
        self.bins = None
        self.corner_normal = None
        self.corner_key = None
        self.curvature_warned = False

    def resize(self, n, dim):
        S = MAX_SHEETS
        self.n = n
        self.count = np.zeros(n, dtype=np.int64)
        self.cell = np.full((n, S), -1, dtype=np.int64)
        self.bary = np.zeros((n, S, 3))
        self.force = np.zeros((n, S, dim))   # wall force on the particle, per sheet (N)
        self.Z = np.zeros((n, S))
        self.G = np.zeros((n, S))
        self.N = np.zeros((n, S))


def _views(f, dim):
    n = f.count
    S = MAX_SHEETS
    return (f["wall_distance"].reshape(n, S), f["wall_normal"].reshape(n, S, dim),
            f["wall_velocity"].reshape(n, S, dim), f["wall_curvature"].reshape(n, S))


def sheet_fields(dim: int) -> dict:
    S = MAX_SHEETS
    return {"wall_distance": S, "wall_normal": S * dim, "wall_velocity": S * dim, "wall_curvature": S,
            "wall_weight": 1}


def update_sheets(state, cutoff: float, crease_angle: float, curvature: bool, tables, overlap: bool):
    """Find the wall sheets of every fluid particle and their table weights (once per step)."""
    from ..walls.query import build_wall_bins, nearest_wall, refresh_wall_bins

    mesh = state.walls
    f = state.fluid
    dim = f.dim
    wc = getattr(state, "wall_sph", None)
    if wc is None:
        wc = WallContext(f.count, dim)
        state.wall_sph = wc
    if wc.n != f.count:
        wc.resize(f.count, dim)
    if wc.bins is None:
        fl = context(state).fl
        wc.bins = build_wall_bins(mesh, cutoff, skin=0.5 * fl.dp)
    else:
        wc.bins = refresh_wall_bins(wc.bins, mesh)
    bins = wc.bins
    x = f["position"]
    hits = nearest_wall(x, mesh, bins, cutoff)
    dist, normal, wvel, kap = _views(f, dim)
    find_sheets(x, mesh.vertices, mesh.cells, mesh.cell_normal, mesh.vertex_velocity, bins.lo, bins.bin_size,
                bins.n_bins, bins.bin_start, bins.bin_cells, cutoff, math.cos(crease_angle), 1e-9 * cutoff,
                hits.distance, hits.normal, hits.wall_point, hits.cell, hits.wall_velocity,
                dist, normal, wc.cell, wc.bary, wvel, wc.count)
    if wc.corner_key is not mesh.vertices:      # move_to replaces the vertex array
        wc.corner_normal = corner_normals(mesh)
        wc.corner_key = mesh.vertices
    smooth_sheet_normals(wc.count, wc.cell, wc.bary, wc.corner_normal, normal)
    if curvature:
        # the curvature at each sheet's wall point: the barycentric interpolation of the cell's
        # corner curvatures (walls.curvature.corner_curvature) with the wall point's own
        # barycentric coordinates (the same interpolation as walls.curvature.curvature_at, without
        # reconstructing the point from x - d n, which the smoothed normal no longer lands on)
        nv = mesh.cells.shape[1]
        cells = wc.cell
        cc = mesh.corner_curvature[np.maximum(cells, 0)]            # (N, S, nv)
        k = np.where(cells >= 0, (wc.bary[:, :, :nv] * cc).sum(axis=2), 0.0)
        h = context(state).fl.h
        kmax = tables.k_max / h
        if not wc.curvature_warned and k.size and np.abs(k).max() > kmax:
            # the curvature tables end at |kappa h| = k_max: beyond it the weights use k_max
            warnings.warn(f"wall curvature |kappa| h reaches {np.abs(k).max() * h:.3f}, beyond the "
                          f"curvature tables' {tables.k_max:.3f}: those sheets use {tables.k_max:.3f} (refine "
                          f"the wall mesh or use a smaller h)", RuntimeWarning, stacklevel=2)
            wc.curvature_warned = True
        kap[:] = np.clip(k, -kmax, kmax)
    else:
        kap[:] = 0.0
    fl = context(state).fl
    oz = state.wall_quadrant_tables
    sheet_weights(fl.h, wc.count, dist, kap, normal, overlap, *tables.arrays(), *oz.arrays(),
                  wc.Z, wc.G, wc.N, f["wall_weight"])
    wc.force.fill(0.0)
    wc.step = state.steps
    return wc


def weight_tables(state, kind: str):
    """The tables the wall effects of this run use (``wall_weight.table``)."""
    fl = context(state).fl
    if kind == "lattice":
        tables = wt.lattice_wall_tables(fl.kernel.name, fl.dim, round(fl.h / fl.dp, 12))
        state.wall_quadrant_tables = wt.lattice_quadrant_tables(fl.kernel.name, fl.dim, round(fl.h / fl.dp, 12))
    else:
        tables = wt.wall_tables(fl.kernel.name, fl.dim)
        state.wall_quadrant_tables = wt.quadrant_tables(fl.kernel.name, fl.dim)
    state.wall_tables = tables
    return tables


def sheets(state):
    """The wall sheets of the current step (``wall_weight`` computed them in phase "density")."""
    wc = getattr(state, "wall_sph", None)
    if wc is None or wc.step != state.steps:
        raise RuntimeError("wall sheets are stale: effect wall_weight must run before the wall forces")
    return wc


# ----------------------------------------------------------------- effects
@register
class WallWeight(Effect):
    """Harada-type wall weights against the triangle-patch walls: sheets, weights, density rate."""

    name = "wall_weight"
    phase = "density"
    needs = ("fluid",)
    requires = ("fluid_neighbours",)
    parameters = {
        "curvature": Bool(default=True, doc="correct the weights for the walls' Meyer mean curvature"),
        "crease_angle": Float(default=45.0, positive=True, max=90.0, unit="deg",
                              doc="normal jump above which two walls count as separate sheets (a crease)"),
        "corner_overlap": Bool(default=True,
                               doc="count the quadrant behind two walls meeting at ~90 deg once, not twice"),
        "table": Choice(default="lattice", choices=("lattice", "continuous"),
                        doc="wall weights as sums over a wall-particle lattice at spacing dp (Harada "
                            "et al. 2007; consistent with the fluid's own discrete sums) or as exact "
                            "kernel integrals (independent of dp)"),
        "density_rate": Bool(default=True,
                             doc="add the wall term to the continuity equation (off: weights only)"),
    }

    def __init__(self, params, case):
        super().__init__(params, case)
        dim = case["case"]["dimension"]
        self.fields = {"fluid": {"position": "dim", "velocity": "dim", "density": 1, "density_rate": 1,
                                 **sheet_fields(dim)}}

    def setup(self, state):
        # The walls may be attached after setup (tests, or the FEM interface at the handshake);
        # run() refuses a state without them.
        self.tables = weight_tables(state, self.params["table"])

    def run(self, state, t, dt):
        if state.walls is None:
            raise RuntimeError("effect wall_weight needs walls ([[walls]]), the case has none")
        fl = context(state).fl
        wc = update_sheets(state, fl.support, math.radians(self.params["crease_angle"]),
                           self.params["curvature"], self.tables, self.params["corner_overlap"])
        if self.params["density_rate"]:
            f = state.fluid
            _, normal, wvel, _ = _views(f, f.dim)
            wall_density_rate(f["density"], f["velocity"], wc.count, normal, wvel, wc.G, f["density_rate"])


def _scatter(state, wc, mass_force):
    mesh = state.walls
    if state.decomposition is not None:  # a ghost's reaction belongs to the rank that owns it
        mass_force = state.decomposition.owned_only(state.fluid, mass_force)
    scatter_reaction(mass_force, wc.count, wc.cell, wc.bary, mesh.cells, wall_loads(state).force)


def base_motion(case):
    """The case's base excitation (``scene.excitation.GroundMotion``), or None."""
    base = case["effects"].get("base_excitation")
    if base is None:
        return None
    from scene.excitation import GroundMotion
    return GroundMotion(base, case["case"]["dimension"], case.get("_file"))


def body_acceleration(fl, motion, t) -> np.ndarray:
    """b = g - a_g(t) (m/s^2): what the hydrostatic mirror pressure rises with."""
    b = np.array(fl.gravity, dtype=float)
    if motion is not None:
        b = b - motion(t)
    return b


def _mirror_kernel(state, p, body, curved_tangent, acc):
    """``wall_pressure_acceleration`` on this step's sheets; returns the per-sheet forces (N)."""
    wc = sheets(state)
    f = state.fluid
    fl = context(state).fl
    T = state.wall_tables
    dist, normal, _, _ = _views(f, f.dim)
    force = np.zeros_like(wc.force)
    wall_pressure_acceleration(fl.h, p, f["density"], f["mass"], wc.count, dist, normal, wc.G, wc.Z, body,
                               T.q0, T.dq, T.z, T.mnn, T.mtt, T.support_ratio, curved_tangent,
                               state.case["effects"]["wall_weight"]["corner_overlap"],
                               *state.wall_quadrant_tables.moments(), acc, force)
    return force


def mirror_pressure(state, body, curved_tangent, acc) -> None:
    """The mirror fluid's pressure force into ``acc`` (m/s^2) and its reaction into the wall loads."""
    wc = sheets(state)
    force = _mirror_kernel(state, state.fluid["pressure"], body, curved_tangent, acc)
    wc.force += force
    _scatter(state, wc, force)


def mirror_moment(state, curved_tangent) -> np.ndarray:
    """(n, dim, dim) the hydrostatic mirror's moment tensor M_w per particle (dimensionless): its
    acceleration is M_w b, linear in b, so column d is that acceleration for b = e_d and p = 0."""
    f = state.fluid
    dim = f.dim
    out = np.zeros((f.count, dim, dim))
    p0 = np.zeros(f.count)
    for d in range(dim):
        e = np.zeros(dim)
        e[d] = 1.0
        col = np.zeros((f.count, dim))
        _mirror_kernel(state, p0, e, curved_tangent, col)
        out[:, :, d] = col
    return out


@register
class WallPressure(Effect):
    """Pressure of the mirror fluid behind the wall: 2 (p/rho) G n per sheet, and its reaction on the wall."""

    name = "wall_pressure"
    phase = "forces"
    needs = ("fluid",)
    requires = ("wall_weight",)
    parameters = {"mirror": Choice(default="hydrostatic", choices=("hydrostatic", "particle"),
                                   doc="pressure of the mirror fluid behind the wall: the particle's own "
                                       "plus the hydrostatic rise with depth (gravity and base "
                                       "excitation), or the particle's own only (Harada et al. 2007)"),
                  "curved_tangent": Bool(default=False,
                                         doc="the mirror's tangential moment follows the wall curvature "
                                             "(M_tt = -Z(d, kappa) along a cylinder's axis); off: the flat "
                                             "wall's")}
    fields = {"fluid": {"acceleration": "dim", "pressure": 1, "density": 1, "mass": 1}}

    def __init__(self, params, case):
        super().__init__(params, case)
        self.motion = base_motion(case) if params["mirror"] == "hydrostatic" else None

    def run(self, state, t, dt):
        fl = context(state).fl
        body = np.zeros(fl.dim) if self.params["mirror"] == "particle" else body_acceleration(fl, self.motion, t)
        mirror_pressure(state, body, self.params["curved_tangent"], state.fluid["acceleration"])


@register
class WallViscosity(Effect):
    """Morris no-slip viscous term against the wall moving with its vertex velocities."""

    name = "wall_viscosity"
    phase = "forces"
    needs = ("fluid",)
    requires = ("wall_weight",)
    parameters = {"alpha": Float(default=0.0, min=0.0,
                                 doc="artificial part: adds alpha c0 h / (2 (dim + 2)) to the fluid's nu")}
    fields = {"fluid": {"acceleration": "dim", "velocity": "dim", "mass": 1}}

    def nu(self, state) -> float:
        fl = context(state).fl
        return fl.nu + self.params["alpha"] * fl.c0 * fl.h / (2.0 * (fl.dim + 2))

    def run(self, state, t, dt):
        wc = sheets(state)
        f = state.fluid
        _, _, wvel, _ = _views(f, f.dim)
        force = np.zeros_like(wc.force)
        wall_viscous_acceleration(self.nu(state), f["velocity"], f["mass"], wc.count, wvel, wc.N,
                                  f["acceleration"], force)
        wc.force += force
        _scatter(state, wc, force)

    def max_time_step(self, state):
        # Morris et al. 1997 eq. 10 with the same raw-limit convention as laminar_viscosity
        # (0.5 h^2/nu raw, times time.cfl = 0.25 gives 0.125 h^2/nu)
        nu = self.nu(state)
        h = context(state).fl.h
        return 0.5 * h * h / nu if nu > 0 else float("inf")
