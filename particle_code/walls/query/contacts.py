"""Sphere-wall contacts, one per touched mesh feature (the DEM query).

The thesis steps per triangle (plane distance, inside-triangle test, then edge,
then vertex), reported once per mesh FEATURE (see ``walls.mesh`` for the
feature ids) and without the shadow contacts that a sphere on a floor of many
small triangles would otherwise feel at the neighbouring triangles' edges and
vertices.  Gather form over the cells of the sphere centre's bin (``bins``,
built with a cutoff of at least the largest radius).

A caller that queries the same spheres every step can instead list once, with
``candidates.wall_candidates``, the cells within radius + skin of each sphere and then
query only those (``candidate_contacts``; Verlet's idea for the wall: valid
while sphere and wall motion together stay below the skin).  Both go through
the one kernel, cells in the same increasing order, so they give the same
contacts to the bit.  Units: m, m/s.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from ..mesh import WallMesh
from .bins import WallBins, check_bins
from .candidates import WallCandidates, _outside_bounding_sphere, cells_near_all, checked_points
from .cells import closest_point_on_cell, feature_of, feature_pseudonormal, point_velocity


class SphereContacts(NamedTuple):
    """Result of ``sphere_contacts`` (K contacts)."""

    sphere: np.ndarray         # (K,) int64 sphere index
    cell: np.ndarray           # (K,) int64 a cell holding the contact feature (the lowest index)
    feature: np.ndarray        # (K,) int64 global feature id (WallMesh doc): face c, C + edge, C + E + vertex
    kind: np.ndarray           # (K,) int8 0 face, 1 edge, 2 vertex
    point: np.ndarray          # (K, dim) m, contact point on the wall
    normal: np.ndarray         # (K, dim) unit, from the wall towards the sphere centre
    overlap: np.ndarray        # (K,) m, radius minus the (signed) centre-wall distance, > 0
    wall_velocity: np.ndarray  # (K, dim) m/s, wall velocity at the contact point


# Columns of the scratch rows of ``sphere_contacts_kernel``, one row a raw contact: f (float), e (int).
_QX, _QY, _QZ, _NX, _NY, _NZ, _OV, _SD2 = range(8)
_FID, _CEL, _KIND, _ORD = range(4)


@njit(cache=True)
def _is_shadowed(j, a, m, keep, f, tol):
    """True if the point q of raw contact j lies on or behind the tangent plane of a kept contact."""
    for k in range(a, a + m):
        if keep[k] and k != j:
            if ((f[j, _QX] - f[k, _QX]) * f[k, _NX] + (f[j, _QY] - f[k, _QY]) * f[k, _NY]
                    + (f[j, _QZ] - f[k, _QZ]) * f[k, _NZ]) <= tol:
                return True
    return False


@njit(cache=True)
def _keep_one_per_feature(a, m, nearest2, tol, f, e, keep):
    """keep[a:a + m]: which of one sphere's raw contacts (scratch rows a .. a + m - 1) are real.

    The rules are those of ``sphere_contacts_kernel``; the cell of a kept shared feature
    becomes the lowest cell index that found it.
    """
    # A centre behind the wall (negative pseudonormal sign) is trusted only from the
    # nearest feature, the one for which the sign is exact (Baerentzen & Aanaes 2005);
    # a farther cell's feature may see a wrong sign and would give a huge false overlap.
    bound = nearest2 * (1.0 + 1e-9) + 1e-300
    # Deepest first: a stable insertion sort of the few rows by decreasing overlap (the order
    # a mergesort of -overlap gives), without a per-sphere allocation.
    for jj in range(m):
        j = a + jj
        keep[j] = False
        q = jj - 1
        while q >= 0 and f[e[a + q, _ORD], _OV] < f[j, _OV]:
            e[a + q + 1, _ORD] = e[a + q, _ORD]
            q -= 1
        e[a + q + 1, _ORD] = j
    # Faces, deepest first; a coinciding face (parallel, q on its plane) is a duplicate.
    for jj in range(m):
        j = e[a + jj, _ORD]
        if e[j, _KIND] != 0 or (f[j, _SD2] < 0.0 and -f[j, _SD2] > bound):
            continue
        dup = False
        for k in range(a, a + m):
            if keep[k] and e[k, _KIND] == 0:
                if (f[j, _NX] * f[k, _NX] + f[j, _NY] * f[k, _NY] + f[j, _NZ] * f[k, _NZ] > 1.0 - 1e-9 and
                        abs((f[j, _QX] - f[k, _QX]) * f[k, _NX] + (f[j, _QY] - f[k, _QY]) * f[k, _NY]
                            + (f[j, _QZ] - f[k, _QZ]) * f[k, _NZ]) <= tol):
                    dup = True
                    break
        keep[j] = not dup
    # Edges and vertices, deepest first (edges before vertices at equal depth).
    for pass_kind in range(1, 3):
        for jj in range(m):
            j = e[a + jj, _ORD]
            if e[j, _KIND] != pass_kind or (f[j, _SD2] < 0.0 and -f[j, _SD2] > bound):
                continue
            seen = False
            for k in range(a, a + m):
                if keep[k] and e[k, _FID] == e[j, _FID]:
                    seen = True
                    # the lowest cell index names a shared feature, whichever cell found it first
                    if e[j, _CEL] < e[k, _CEL]:
                        e[k, _CEL] = e[j, _CEL]
                    break
            if seen:
                continue
            if not _is_shadowed(j, a, m, keep, f, tol):
                keep[j] = True


@njit(cache=True, parallel=True)
def sphere_contacts_kernel(spheres, centers, radii, rows, list_start, list_cells, offsets, vertices, cells,
                           cell_edges, cell_normal, edge_normal, vertex_normal, cell_center, cell_radius,
                           n_cells, n_edges, coplanar_tol, f, e, keep, count):
    """Sphere-wall contacts, one per touched feature (thesis steps 1-4; see ``sphere_contacts``).

    Query s: sphere i = spheres[s] (centre p, radius r) against the cells
    list_cells[list_start[row]:list_start[row + 1]], row = rows[s] (its bin, or
    its own candidate row; < 0: none), in that order.  Per cell, Ericson's
    closest point q gives the plane-distance / inside-triangle / edge / vertex
    cases at once.  With |p - q| < r, s = sign((p - q).n_f) by the feature's
    pseudonormal n_f: normal s (p - q)/|p - q| (n_c for a face: the plane
    normal), overlap r - s |p - q| (r - plane distance for a face).  A centre
    behind the wall (s < 0) counts only from the nearest feature, where the
    sign is exact.  Then (why: a sphere on a floor of small triangles touches
    the neighbouring triangles' edges and vertices too, shadows of the one real
    contact):
    - face contacts that coincide (same plane, same point: the foot on a shared
      edge seen as interior by both cells) are kept once;
    - edge/vertex contacts are kept once per feature id, deepest first, and
      dropped when q lies on or behind (tolerance ``coplanar_tol`` r) the
      tangent plane of a kept face contact or of a deeper kept edge/vertex
      contact: the plane of that contact already gives it.
    Query s owns the scratch rows offsets[s] .. offsets[s + 1] - 1 (as many as
    its cells closer than r, or more) of f (K, 8) and e (K, 4) (one raw contact a
    row) and keep (K,); it leaves count[s] contacts, their rows in
    e[offsets[s] + t, _ORD], t < count[s], by increasing feature id
    (``_gather_contacts`` writes them out).
    """
    dim = centers.shape[1]
    for s in prange(spheres.shape[0]):
        a = offsets[s]
        cap = offsets[s + 1] - a
        row = rows[s]
        count[s] = 0
        if cap == 0 or row < 0:
            continue
        i = spheres[s]
        px = centers[i, 0]
        py = centers[i, 1]
        pz = centers[i, 2] if dim == 3 else 0.0
        r = radii[i]
        r2 = r * r
        m = 0
        nearest2 = np.inf
        for k in range(list_start[row], list_start[row + 1]):
            c = list_cells[k]
            if m == cap or _outside_bounding_sphere(px, py, pz, r, c, cell_center, cell_radius):
                continue
            qx, qy, qz, u, v, w, code = closest_point_on_cell(px, py, pz, c, vertices, cells, dim)
            dx, dy, dz = px - qx, py - qy, pz - qz
            d2 = dx * dx + dy * dy + dz * dz
            if d2 >= r2:
                continue
            nearest2 = min(nearest2, d2)
            kd, idx = feature_of(c, code, dim, cells, cell_edges)
            nx, ny, nz = feature_pseudonormal(kd, idx, cell_normal, edge_normal, vertex_normal)
            dist = math.sqrt(d2)
            sign = 1.0 if dx * nx + dy * ny + dz * nz >= 0.0 else -1.0
            if dist > 0.0:
                nx, ny, nz = sign * dx / dist, sign * dy / dist, sign * dz / dist
            j = a + m
            e[j, _FID] = idx if kd == 0 else (n_cells + idx if kd == 1 else n_cells + n_edges + idx)
            e[j, _CEL] = c
            e[j, _KIND] = kd
            f[j, _QX] = qx
            f[j, _QY] = qy
            f[j, _QZ] = qz
            f[j, _NX] = nx
            f[j, _NY] = ny
            f[j, _NZ] = nz
            f[j, _OV] = r - sign * dist
            f[j, _SD2] = sign * d2
            m += 1
        _keep_one_per_feature(a, m, nearest2, coplanar_tol * r, f, e, keep)
        # the kept rows by increasing feature id (insertion sort; the depth order is done with)
        t = 0
        for j in range(a, a + m):
            if not keep[j]:
                continue
            q = t - 1
            while q >= 0 and e[e[a + q, _ORD], _FID] > e[j, _FID]:
                e[a + q + 1, _ORD] = e[a + q, _ORD]
                q -= 1
            e[a + q + 1, _ORD] = j
            t += 1
        count[s] = t


@njit(cache=True, parallel=True)
def _gather_contacts(spheres, offsets, count, start, f, e, vertices, cells, vertex_velocity,
                     o_sphere, o_cell, o_feat, o_kind, o_point, o_normal, o_overlap, o_vel):
    """Contact start[s] + t is the t-th of query s (``sphere_contacts_kernel``); its wall velocity
    is interpolated with the barycentrics of the point in the reporting cell."""
    dim = o_point.shape[1]
    for s in prange(count.shape[0]):
        for t in range(count[s]):
            j = e[offsets[s] + t, _ORD]
            o = start[s] + t
            c = e[j, _CEL]
            o_sphere[o] = spheres[s]
            o_cell[o] = c
            o_feat[o] = e[j, _FID]
            o_kind[o] = e[j, _KIND]
            for d in range(dim):
                o_point[o, d] = f[j, _QX + d]
                o_normal[o, d] = f[j, _NX + d]
            o_overlap[o] = f[j, _OV]
            # a shared feature's point is the same from every cell; recompute its
            # barycentrics in the reporting cell for the velocity
            qx, qy, qz, u, v, w, code = closest_point_on_cell(f[j, _QX], f[j, _QY], f[j, _QZ], c, vertices,
                                                              cells, dim)
            for d in range(dim):
                o_vel[o, d] = point_velocity((u, v, w), c, cells, vertex_velocity, d)


def _contacts(spheres, c, r, rows, list_start, list_cells, offsets, mesh, bins, coplanar_tol):
    """``sphere_contacts_kernel`` over the queries, then ``_gather_contacts`` into exact-size arrays."""
    m = int(offsets[-1])
    dim = mesh.dim
    f = np.empty((m, 8))
    e = np.empty((m, 4), dtype=np.int64)
    count = np.empty(len(spheres), dtype=np.int64)
    sphere_contacts_kernel(spheres, c, r, rows, list_start, list_cells, offsets, mesh.vertices, mesh.cells,
                           mesh.cell_edges, mesh.cell_normal, mesh.edge_normal, mesh.vertex_normal,
                           bins.cell_center, bins.cell_radius, mesh.n_cells, mesh.n_edges, float(coplanar_tol),
                           f, e, np.empty(m, dtype=np.bool_), count)
    start = np.zeros(len(spheres) + 1, dtype=np.int64)
    np.cumsum(count, out=start[1:])
    k = int(start[-1])
    out = SphereContacts(np.empty(k, dtype=np.int64), np.empty(k, dtype=np.int64), np.empty(k, dtype=np.int64),
                         np.empty(k, dtype=np.int8), np.empty((k, dim)), np.empty((k, dim)), np.empty(k),
                         np.empty((k, dim)))
    _gather_contacts(spheres, offsets, count, start, f, e, mesh.vertices, mesh.cells, mesh.vertex_velocity, *out)
    return out


def sphere_contacts(centers: np.ndarray, radii: np.ndarray, mesh: WallMesh, bins: WallBins,
                    coplanar_tol: float = 1e-6) -> SphereContacts:
    """Contacts of spheres (centres (N, dim) m, radii (N,) m) with the wall, one per feature.

    Thesis steps per triangle: distance to the plane, inside-triangle test, then
    edge, then vertex contact; see ``sphere_contacts_kernel`` for the rules that
    keep a sphere rolling across many small coplanar triangles at ONE contact
    with the same normal and overlap as on one large triangle.  The bins must
    have been built with a cutoff >= the largest radius.  Contacts are ordered
    by sphere, then feature id.  ``coplanar_tol`` is relative to the radius.
    """
    c, r = checked_points(centers, radii, mesh, "sphere_contacts")
    check_bins(bins, mesh, float(r.max(initial=0.0)), "sphere_contacts")
    n = c.shape[0]
    rows, offsets, _ = cells_near_all(c, r, mesh, bins, False)
    return _contacts(np.arange(n, dtype=np.int64), c, r, rows, bins.bin_start, bins.bin_cells, offsets, mesh,
                     bins, coplanar_tol)


def candidate_contacts(centers: np.ndarray, radii: np.ndarray, mesh: WallMesh, bins: WallBins,
                       candidates: WallCandidates, coplanar_tol: float = 1e-6) -> SphereContacts:
    """``sphere_contacts`` over each sphere's candidate cells only (``wall_candidates``).

    The same contacts, to the bit, as the full search as long as every cell
    closer than r_i to sphere i is among its candidates: the caller's part
    (candidates made with reach r_i + skin stay complete while each sphere's
    displacement plus the largest wall-vertex displacement since they were made
    is at most the skin; the distance to a triangle changes by at most the
    largest displacement of its vertices).  ``bins`` (valid for the mesh as it
    is now) give only the cells' bounding spheres that skip far cells early.
    """
    c, r = checked_points(centers, radii, mesh, "candidate_contacts")
    if candidates.n_cells != mesh.n_cells or bins.n_cells != mesh.n_cells:
        raise ValueError(f"candidate_contacts: candidates for {candidates.n_cells} cells, bins for "
                         f"{bins.n_cells}, mesh has {mesh.n_cells}")
    rows = np.arange(len(candidates.sphere), dtype=np.int64)
    return _contacts(candidates.sphere, c, r, rows, candidates.start, candidates.cell, candidates.start, mesh,
                     bins, coplanar_tol)
