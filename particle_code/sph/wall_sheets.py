"""Wall sheets of the SPH fluid: the walls within the kernel support of each particle.

A *sheet* is one wall seen by a fluid particle: the nearest wall point (from
``walls.query.nearest.nearest_wall``) and, near a concave crease such as a
tank's floor-wall edge or a box corner, the nearest point of each other face
group (a smooth stretch of wall: ``walls.geometry.face_groups``) whose normal
differs by more than the crease angle and that faces the first
(``find_sheets``; at most ``MAX_SHEETS``).  Per sheet the particle has
its signed distance d (m), the normal n, the wall velocity v_w (m/s, the
barycentric interpolation of the vertex velocities at the wall point) and the
walls' Meyer mean curvature kappa (1/m, ``walls.curvature``) there, in the
fluid fields ``wall_distance``, ``wall_normal``, ``wall_velocity`` and
``wall_curvature`` (``sheet_fields``); the wall cell and the barycentric
coordinates of the wall point, which carry the reaction back to the wall
vertices, are kept on ``state.wall_sph`` (``WallContext``).

On a faceted approximation of a smooth wall the normal is the barycentric
interpolation of the cell's corner normals (Phong; ``smooth_sheet_normals``),
continuous across smooth edges.  The weights of the sheets are the business of
``wall_terms`` and ``wall_weight``.
"""
from __future__ import annotations

import math
import warnings

import numpy as np
from numba import njit, prange

from ..pass_record import ROWS, kept_rows
from ..walls.geometry import face_groups, smoothing_group_normals
from ..walls.query.bins import build_wall_bins, refresh_wall_bins
from ..walls.query.candidates import WallCandidateList
from ..walls.query.cells import closest_point_on_cell, feature_of, feature_pseudonormal, point_velocity
from ..walls.query.nearest import nearest_wall, query_rows
from .neighbour_search import context

MAX_SHEETS = 3   # a box corner in 3D has three walls


@njit(cache=True, parallel=True)
def find_sheets(pos, vertices, cells, cell_normal, face_group, vertex_velocity, rows, list_start, list_cells,
                cutoff, crease_cos, gap, d1, n1, q1, c1, vw1, dist, normal, cell, bary, wvel, count):
    """Wall sheets of each particle (up to S): the nearest wall point, then concave creases.

    Sheet 0 is the nearest wall point (d1, n1, q1, c1, vw1 from
    ``walls.query.nearest_wall``).  A further sheet is the nearest point of the
    cells within ``cutoff`` of another face group than every sheet's
    (``face_group``, ``walls.geometry.face_groups``), whose face normal makes an angle
    above the crease angle with every sheet's normal (n_c . n_k < ``crease_cos``) and which faces
    every sheet and is faced by it ((q_c - q_k) . n_k > gap and
    (q_k - q_c) . n_c > gap): a concave edge or corner (a tank's floor and side
    wall).  Convex creases (the edge of an obstacle) do not qualify: there the
    region behind the wall is smaller than behind one sheet and the nearest
    point alone is used.  Particle i scans list_cells[list_start[b]:list_start[b + 1]],
    b = rows[i] (``walls.query.nearest.query_rows``: its bin or its candidate row).
    Writes dist (N, S) m signed, normal (N, S, dim), cell (N, S), bary (N, S, 3),
    wvel (N, S, dim) m/s, count (N,).
    """
    n, dim = pos.shape
    S = dist.shape[1]
    cut2 = cutoff * cutoff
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
        qx, qy, qz, u, v, w, code = closest_point_on_cell(qs[0, 0], qs[0, 1], qs[0, 2], c1[i], vertices, cells,
                                                          dim)
        bary[i, 0, 0] = u
        bary[i, 0, 1] = v
        bary[i, 0, 2] = w
        m = 1
        b = rows[i]
        while b >= 0 and m < S:
            best = cut2
            bc = -1
            bq = np.zeros(3)
            bb = np.zeros(3)
            for kk in range(list_start[b], list_start[b + 1]):
                c = list_cells[kk]
                ok = True
                for s in range(m):
                    if face_group[c] == face_group[cell[i, s]]:
                        # the same smooth wall further round (a cylinder's far side): its
                        # curvature is the curvature tables' business, not a sheet's
                        ok = False
                        break
                    dot = 0.0
                    for d in range(dim):
                        dot += cell_normal[c, d] * ns[s, d]
                    if dot >= crease_cos:
                        ok = False
                        break
                if not ok:
                    continue
                qx, qy, qz, u, v, w, code = closest_point_on_cell(px, py, pz, c, vertices, cells, dim)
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
                wvel[i, m, d] = point_velocity(bb, bc, cells, vertex_velocity, d)
            for a in range(3):
                bary[i, m, a] = bb[a]
            cell[i, m] = bc
            m += 1
        count[i] = m


@njit(cache=True, parallel=True)
def refit_sheets(pos, vertices, cells, cell_edges, cell_normal, edge_normal, vertex_normal, vertex_velocity,
                 count, cell, dist, normal, bary, wvel):
    """The sheets of given cells (``count``, ``cell`` from an earlier ``find_sheets``) at the particles'
    present positions: the closest point on each sheet's cell, its signed distance, normal,
    barycentric coordinates and wall velocity, as ``find_sheets`` computes them for that cell
    (sheet 0 signed by the pseudonormal of the closest feature, as ``nearest_wall``; the
    others by the cell normal).  Writes dist, normal, bary, wvel.
    """
    n, dim = pos.shape
    for i in prange(n):
        px = pos[i, 0]
        py = pos[i, 1]
        pz = pos[i, 2] if dim == 3 else 0.0
        for k in range(count[i]):
            c = cell[i, k]
            qx, qy, qz, u, v, w, code = closest_point_on_cell(px, py, pz, c, vertices, cells, dim)
            dx, dy, dz = px - qx, py - qy, pz - qz
            if k == 0:
                kind, index = feature_of(c, code, dim, cells, cell_edges)
                sx, sy, sz = feature_pseudonormal(kind, index, cell_normal, edge_normal, vertex_normal)
            else:
                sx = cell_normal[c, 0]
                sy = cell_normal[c, 1]
                sz = cell_normal[c, 2] if dim == 3 else 0.0
            r = math.sqrt(dx * dx + dy * dy + dz * dz)
            sign = 1.0 if dx * sx + dy * sy + dz * sz >= 0.0 else -1.0
            dist[i, k] = sign * r
            d3 = (dx, dy, dz)
            s3 = (sx, sy, sz)
            b3 = (u, v, w)
            for d in range(dim):
                if k == 0 and r > 0.0:
                    normal[i, k, d] = sign * d3[d] / r
                elif k == 0:
                    normal[i, k, d] = s3[d]
                else:
                    normal[i, k, d] = cell_normal[c, d]
                wvel[i, k, d] = point_velocity(b3, c, cells, vertex_velocity, d)
            for a in range(3):
                bary[i, k, a] = b3[a]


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


class WallContext:
    """Per-step wall sheets of the fluid particles (on ``state.wall_sph``).

    Per particle and sheet: the wall cell and the barycentric coordinates of the
    wall point, the weights Z, G (1/m) and N (1/m^2) (``wall_weight.update_sheets``)
    and the wall force on the particle (N); kept between steps: the wall bins and
    the cells' corner normals.
    """

    def __init__(self, n: int, dim: int):
        self.resize(n, dim)
        self.step = -1
        self.bins = None
        self.corner_normal = None
        self.corner_key = None
        self.face_group = None      # (C,) walls.geometry.face_groups at the crease angle
        self.face_group_key = None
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
    """(distance (N, S) m, normal (N, S, dim), wall velocity (N, S, dim) m/s, curvature (N, S) 1/m): views."""
    n = f.count
    S = MAX_SHEETS
    return (f["wall_distance"].reshape(n, S), f["wall_normal"].reshape(n, S, dim),
            f["wall_velocity"].reshape(n, S, dim), f["wall_curvature"].reshape(n, S))


def sheet_fields(dim: int) -> dict:
    """The fluid fields the sheets and the total wall weight live in (name -> width)."""
    S = MAX_SHEETS
    return {"wall_distance": S, "wall_normal": S * dim, "wall_velocity": S * dim, "wall_curvature": S,
            "wall_weight": 1}


def locate_sheets(state, cutoff: float, skin: float, crease_angle: float, curvature: bool,
                  k_max: float) -> WallContext:
    """Find the wall sheets of every fluid particle (``state.wall_sph``; the fields of ``_views``).

    ``cutoff`` m the reach of the search, ``skin`` m that of the wall candidates beyond it
    (each particle scans only the cells within cutoff + skin, listed again when its
    motion plus the wall's since could exceed the skin), ``crease_angle`` rad, ``curvature`` whether
    to interpolate the walls' curvature at the wall points (else 0), clipped at
    |kappa h| <= ``k_max`` (the end of the curvature tables).
    """
    mesh = state.walls
    f = state.fluid
    dim = f.dim
    wc = getattr(state, "wall_sph", None)
    if wc is None:
        wc = WallContext(f.count, dim)
        state.wall_sph = wc
    if wc.n != f.count:
        wc.resize(f.count, dim)
    if mesh is None:        # no wall mesh: only the sheets others add (``fluid_solid.wet_spheres``)
        wc.count[:] = 0
        return wc
    ctx = context(state)
    if wc.bins is None:
        wc.candidates = WallCandidateList(skin)
        wc.bins = build_wall_bins(mesh, cutoff + skin, skin=0.5 * ctx.fl.dp)
    else:
        wc.bins = refresh_wall_bins(wc.bins, mesh)
    bins = wc.bins
    x = f["position"]
    dist, normal, wvel, kap = _views(f, dim)
    kept = state.pass_record.replay("wall sheets")
    rows = None if kept is None else kept_rows(f, kept[0])
    if rows is not None:
        # a repeated pass of an implicit coupling step: each particle's cells of the first pass
        wc.count[:], wc.cell[:] = kept[1][rows], kept[2][rows]
        refit_sheets(x, mesh.vertices, mesh.cells, mesh.cell_edges, mesh.cell_normal, mesh.edge_normal,
                     mesh.vertex_normal, mesh.vertex_velocity, wc.count, wc.cell, dist, normal, wc.bary, wvel)
    else:
        cand = wc.candidates
        if cand.stale(x, mesh, pset=f):
            cand.build(x, np.full(f.count, cutoff), mesh, bins, pset=f)
        lists = cand.current(f)
        hits = nearest_wall(x, mesh, bins, cutoff, lists)
        rows, list_start, list_cells = query_rows(x, mesh, bins, lists, "wall sheets")
        if wc.face_group_key != (mesh.n_cells, crease_angle):
            # from the walls' first shape: a deforming wall keeps its creases
            wc.face_group = face_groups(mesh.cell_edges if dim == 3 else mesh.cells, mesh.cell_normal,
                                        crease_angle)
            wc.face_group_key = (mesh.n_cells, crease_angle)
        find_sheets(x, mesh.vertices, mesh.cells, mesh.cell_normal, wc.face_group, mesh.vertex_velocity, rows,
                    list_start, list_cells, cutoff, math.cos(crease_angle), 1e-9 * cutoff,
                    hits.distance, hits.normal, hits.wall_point, hits.cell, hits.wall_velocity,
                    dist, normal, wc.cell, wc.bary, wvel, wc.count)
        if state.pass_record.recording and ROWS in f.origins:
            state.pass_record.keep("wall sheets", (f.origins[ROWS].copy(), wc.count.copy(), wc.cell.copy()))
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
        kmax = k_max / h
        if not wc.curvature_warned and k.size and np.abs(k).max() > kmax:
            # the curvature tables end at |kappa h| = k_max: beyond it the weights use k_max
            warnings.warn(f"wall curvature |kappa| h reaches {np.abs(k).max() * h:.3f}, beyond the "
                          f"curvature tables' {k_max:.3f}: those sheets use {k_max:.3f} (refine "
                          f"the wall mesh or use a smaller h)", RuntimeWarning, stacklevel=3)
            wc.curvature_warned = True
        kap[:] = np.clip(k, -kmax, kmax)
    else:
        kap[:] = 0.0
    return wc


def sheets(state):
    """The wall sheets of the current step (``wall_weight`` computed them in phase "density")."""
    wc = getattr(state, "wall_sph", None)
    if wc is None or wc.step != state.steps:
        raise RuntimeError("wall sheets are stale: effect wall_weight must run before the wall forces")
    return wc

