"""The wall tables as sums over a wall-particle lattice at spacing dp (Harada et al. 2007's own form).

``lattice_wall_tables`` and its crease partner ``lattice_quadrant_tables``
replace the continuous integrals of ``build`` by sums over wall particles at
depth (j + 1/2) dp behind the wall, consistent with the fluid's own discrete
sums (a fluid at rest at uniform pressure feels no net wall force to
round-off); the curvature differences stay the continuous ones.
``lattice_sum`` is the discrete full-kernel sum dp^dim sum_j W_ij of a perfect
lattice, which a summation density of the fluid reaches in the bulk.  All are
cached per (kernel, dim, h/dp); dimensionless, h = 1 inside the sums.
"""
from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
from numba import njit

from ..kernels import KERNELS
from .build import QUADRANT_VERSION, QuadrantTables, WallTables, _kernel_funcs, quadrant_tables, wall_tables
from .cache import disk_cached
from .integrals import _fac


@functools.lru_cache(maxsize=None)
def lattice_sum(kernel: str, dim: int, h_over_dp: float) -> float:
    """dp^dim sum_j W(|x_j|, h) over a full square/cubic lattice of spacing dp (self included).

    The bulk value of a summation density sum_j m_j W_ij / (rho0 dp^dim); the
    continuous integral is 1.  Dimensionless.
    """
    kern = KERNELS[kernel]
    h = float(h_over_dp)
    n = int(math.ceil(kern.support_ratio * h)) + 1
    ax = np.arange(-n, n + 1, dtype=float)
    grid = np.stack(np.meshgrid(*([ax] * dim), indexing="ij"), axis=-1).reshape(-1, dim)
    r = np.linalg.norm(grid, axis=1)
    w = kern.w[dim]
    return float(sum(w(float(x), h) for x in r))


@njit
def _fill_lattice(w, dwdr, dim, qs, Q, a, z, g, n, mnn, mtt):
    """Sums over wall particles at depth (j + 1/2) a behind the wall, tangentially aligned with x.

    h = 1, a = dp/h.  Per d: Z = a^dim sum W, G = -a^dim sum (W'/r) e_n,
    N = a^dim sum -W'/r, M_nn = a^dim sum (W'/r) e_n^2,
    M_tt = a^dim sum (W'/r) e_t^2 (mean over the tangent axes).
    """
    nl = int(math.ceil(Q / a)) + 2
    vol = a ** dim
    for p in range(qs.shape[0]):
        d = qs[p]
        sz = sg = sn = smn = smt = 0.0
        for j in range(nl + int(math.ceil(1.0 / a)) + 1):
            en = d + (j + 0.5) * a
            if en >= Q:
                break
            if en <= -Q:
                continue
            for kx in range(-nl, nl + 1):
                for ky in range(-nl if dim == 3 else 0, (nl if dim == 3 else 0) + 1):
                    tx = kx * a
                    ty = ky * a
                    r2 = en * en + tx * tx + ty * ty
                    if r2 >= Q * Q:
                        continue
                    r = math.sqrt(r2)
                    wv = w(r, 1.0)
                    f = _fac(dwdr, r)
                    sz += wv
                    sg -= f * en
                    sn -= f
                    smn += f * en * en
                    smt += f * (tx * tx + ty * ty) / (dim - 1)
        z[p] = sz * vol
        g[p] = sg * vol
        n[p] = sn * vol
        mnn[p] = smn * vol
        mtt[p] = smt * vol


@njit
def _fill_lattice_quadrant(w, dwdr, dim, qs, Q, a, z, g, n, m11, m12, mtt):
    """The quadrant tables as sums over the two walls' particle lattices (h = 1, a = dp/h).

    Wall particles at depths s1 = q1 + (i + 1/2) a, s2 = q2 + (j + 1/2) a behind
    both walls, along the crease at k a: the part of ``_fill_lattice``'s two
    half-space sums that both count.
    """
    nq = qs.shape[0]
    nl = int(math.ceil(Q / a)) + int(math.ceil(1.0 / a)) + 2
    nt = int(math.ceil(Q / a)) + 1 if dim == 3 else 0
    vol = a ** dim
    for p in range(nq * nq):
        pa = p // nq
        pb = p % nq
        sz = sg = sn = s11 = s12 = stt = 0.0
        for i in range(nl):
            s1 = qs[pa] + (i + 0.5) * a
            if s1 >= Q:
                break
            if s1 <= -Q:
                continue
            for j in range(nl):
                s2 = qs[pb] + (j + 0.5) * a
                if s2 >= Q:
                    break
                if s2 <= -Q:
                    continue
                for k in range(-nt, nt + 1):
                    t = k * a
                    r2 = s1 * s1 + s2 * s2 + t * t
                    if r2 >= Q * Q:
                        continue
                    r = math.sqrt(r2)
                    f = _fac(dwdr, r)
                    sz += w(r, 1.0)
                    sg -= f * s1
                    sn -= f
                    s11 += f * s1 * s1
                    s12 += f * s1 * s2
                    stt += f * t * t
        z[pa, pb] = sz * vol
        g[pa, pb] = sg * vol
        n[pa, pb] = sn * vol
        m11[pa, pb] = s11 * vol
        m12[pa, pb] = s12 * vol
        mtt[pa, pb] = stt * vol


@functools.lru_cache(maxsize=None)
def lattice_quadrant_tables(kernel: str, dim: int, h_over_dp: float) -> QuadrantTables:
    """``quadrant_tables`` as wall-particle lattice sums at spacing dp, the crease partner of ``lattice_wall_tables``.

    With the lattice half-space tables the quadrant behind two walls must be
    taken off as the same lattice's sum, or the corner keeps the difference
    between the lattice and the continuous quadrant (measured: 0.2 g on the
    second particle row of a box corner).  Kept per (kernel, dim, h/dp) in memory
    and under ``NUMBA_CACHE_DIR`` like ``quadrant_tables``.
    """
    cont = quadrant_tables(kernel, dim)

    def compute():
        w, dwdr, Q = _kernel_funcs(kernel, dim)
        qs = cont.q0 + cont.dq * np.arange(cont.z.shape[0])
        arrs = {k: np.empty_like(cont.z) for k in ("z", "g", "n", "m11", "m12", "mtt")}
        _fill_lattice_quadrant(w, dwdr, dim, qs, Q, 1.0 / float(h_over_dp), *arrs.values())
        return arrs

    tag = f"{kernel}_{dim}d_quadrant_lattice_{h_over_dp:.12g}_v{QUADRANT_VERSION}.npz"
    return dataclasses.replace(cont, **disk_cached(tag, compute))


@functools.lru_cache(maxsize=None)
def lattice_wall_tables(kernel: str, dim: int, h_over_dp: float) -> WallTables:
    """Harada et al. (2007)'s own definition: the wall as a lattice of particles at spacing dp.

    The wall particles sit at depth (j + 1/2) dp behind the wall (where the first
    fluid layer's mirror images are) and tangentially aligned with the particle,
    so that for fluid on its initial lattice the wall sums are exactly the part
    of a full-lattice sum the fluid's own sums lack: a fluid at rest at uniform
    pressure then feels no net force to round-off, which the continuous
    integrals only reach to the lattice discretisation error (2-4 % of G for
    Wendland C2 at h/dp = 1.3, measured in the tests).  The curvature
    differences are those of the continuous tables.  Cached per (kernel, dim, h/dp).
    """
    cont = wall_tables(kernel, dim)
    w, dwdr, Q = _kernel_funcs(kernel, dim)
    qs = cont.q0 + cont.dq * np.arange(cont.z.size)
    arrs = [np.empty(qs.size) for _ in range(5)]
    _fill_lattice(w, dwdr, dim, qs, Q, 1.0 / float(h_over_dp), *arrs)
    z, g, n, mnn, mtt = arrs
    return dataclasses.replace(cont, z=z, g=g, n=n, mnn=mnn, mtt=mtt)
