"""The continuous wall tables of one kernel in one dimension: flat, curved and crease.

Curvature (item 2 of issue 5).  Near a curved wall Omega is not a half-space.
The tables are also computed behind a sphere (3D) or circle (2D) of radius
1/|kappa| with the fluid on the concave side (kappa > 0, inside a tank) or on
the convex side (kappa < 0, outside a ball), on a grid of k = kappa h, and
stored as differences from the flat table (which are small and smooth, so a
bilinear interpolation of them is accurate).  kappa is the walls engineer's
signed mean curvature (``particle_code.walls.curvature``: H > 0 where the wall
bends around the fluid; a cylinder of radius R has H = 1/(2R)): in 3D the
sphere of radius 1/H has the same mean curvature, so its integrals are right
to first order in kappa h for any surface; the second-order error (Gaussian
curvature, zero on a cylinder but H^2 on the sphere) is measured in the tests.

Besides Z, G, N the flat tables carry the moments M_nn, M_tt of the
hydrostatic mirror pressure (``wall_terms.wall_pressure_acceleration``), and
the crease tables (``quadrant_tables``) the integrals over the quadrant behind
two orthogonal walls, which two sheets would otherwise count twice.

Tables are computed once per (kernel, dim) on first use (a few tenths of a
second) and kept in memory (``functools.lru_cache``) and on disk
(``cache.disk_cached``); nothing is computed at import time.
"""
from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..kernels import KERNELS
from .cache import disk_cached
from .integrals import _projected, _quadrant_strip, gauss, volume_integral, wall_gradient
from .interpolation import lookup_many

# Table ranges in q = d/h: from Q_MIN (penetrated particles, one h behind the
# wall) to the support; beyond Q_MIN the values are held (a particle that deep is
# a leak, which the repulsion effect exists to prevent).
Q_MIN = -1.0
# Curvature grid: |kappa h| <= K_FRACTION / support_ratio, i.e. radii of
# curvature of at least 1.1 support radii (kernels smaller than the wall's
# radius of curvature; a tighter wall is refused by the effect's setup).
K_FRACTION = 0.9
N_K_HALF = 12              # k grid: 2 * N_K_HALF + 1 values
DQ_FLAT = 0.0025           # flat table spacing (linear interpolation error ~1e-7)
DQ_CURVED = 0.02           # curvature-difference table spacing


@dataclass(frozen=True)
class WallTables:
    """Tabulated wall integrals of one kernel in one dimension (q = d/h, k = kappa h).

    ``z, g, n`` on the uniform grid ``q0 + i dq`` (flat wall); ``dz, dg, dn`` the
    differences curved minus flat on ``q0 + i dqc`` x ``k0 + j dk``.  Multiply g by
    1/h and n by 1/h^2 for SI values.
    """

    kernel: str
    dim: int
    support_ratio: float
    q0: float
    dq: float
    z: np.ndarray
    g: np.ndarray
    n: np.ndarray
    dqc: float
    k0: float
    dk: float
    dz: np.ndarray
    dg: np.ndarray
    dn: np.ndarray
    n_full: float        # int over all space of -W'(r)/r (h = 1)
    mnn: np.ndarray      # flat: int_Omega (W'/r) e_n^2 dV  (dimensionless, -1/2 at d = 0)
    mtt: np.ndarray      # flat: int_Omega (W'/r) e_t^2 dV per tangent axis

    @property
    def k_max(self) -> float:
        return -self.k0

    def arrays(self):
        """The arguments of ``lookup`` after (q, k), in order."""
        return (self.q0, self.dq, self.z, self.g, self.n, self.dqc, self.k0, self.dk,
                self.dz, self.dg, self.dn, self.support_ratio)

    def __call__(self, q, k=None):
        """(Z, G h, N h^2) at arrays q (and k); a convenience for tests and glue."""
        q = np.atleast_1d(np.asarray(q, dtype=float))
        k = np.zeros_like(q) if k is None else np.broadcast_to(np.asarray(k, dtype=float), q.shape)
        out = np.empty((q.size, 3))
        lookup_many(q.ravel(), np.ascontiguousarray(k.ravel()), *self.arrays(), out)
        return out[:, 0].reshape(q.shape), out[:, 1].reshape(q.shape), out[:, 2].reshape(q.shape)


def _kernel_funcs(kernel: str, dim: int):
    kern = KERNELS[kernel]
    return kern.w[dim], kern.dwdr[dim], float(kern.support_ratio)


# Bump when the integrals or grids change: the on-disk cache is keyed by it.
TABLE_VERSION = 3


@functools.lru_cache(maxsize=None)
def wall_tables(kernel: str, dim: int) -> WallTables:
    """The wall weight tables of ``kernel`` in ``dim`` D: computed once, then cached.

    Cached in memory and, when ``NUMBA_CACHE_DIR`` is set (``scripts/_venv.sh``
    sets it), on disk next to the compiled kernels, since computing them takes
    several seconds on one core.
    """
    def compute():
        tables = _compute_tables(kernel, dim)
        return {f.name: getattr(tables, f.name) for f in dataclasses.fields(WallTables)
                if f.name not in ("kernel", "dim")}

    return WallTables(kernel=kernel, dim=dim, **disk_cached(f"{kernel}_{dim}d_v{TABLE_VERSION}.npz", compute))


def _compute_tables(kernel: str, dim: int) -> WallTables:
    w, dwdr, Q = _kernel_funcs(kernel, dim)
    xg, wg = gauss(24)
    nq = int(round((Q - Q_MIN) / DQ_FLAT)) + 1
    qf = Q_MIN + DQ_FLAT * np.arange(nq)
    Zf, Gf, Nf = (np.empty((nq, 1)) for _ in range(3))
    _fill(w, dwdr, dim, qf, np.zeros(1), Q, xg, wg, Zf, Gf, Nf)
    kmax = K_FRACTION / Q
    ks = kmax * np.arange(-N_K_HALF, N_K_HALF + 1) / N_K_HALF   # k = 0 exactly in the middle
    nqc = int(round((Q - Q_MIN) / DQ_CURVED)) + 1
    qc = Q_MIN + DQ_CURVED * np.arange(nqc)
    Zc, Gc, Nc = (np.empty((nqc, ks.size)) for _ in range(3))
    _fill(w, dwdr, dim, qc, ks, Q, xg, wg, Zc, Gc, Nc)
    step = int(round(DQ_CURVED / DQ_FLAT))
    flat = np.s_[::step, 0:1]
    n_full = volume_integral(1, w, dwdr, dim, -Q, 0.0, Q, xg, wg)
    mnn, mtt = np.empty(nq), np.empty(nq)
    _fill_moments(w, dwdr, dim, qf, Q, xg, wg, mnn, mtt)
    return WallTables(kernel, dim, Q, Q_MIN, DQ_FLAT, Zf[:, 0].copy(), Gf[:, 0].copy(), Nf[:, 0].copy(),
                      DQ_CURVED, -kmax, ks[1] - ks[0],
                      Zc - Zf[flat], Gc - Gf[flat], Nc - Nf[flat], float(n_full), mnn, mtt)


@njit
def _fill(w, dwdr, dim, qs, ks, Q, xg, wg, Z, G, N):
    for a in range(qs.shape[0]):
        for b in range(ks.shape[0]):
            Z[a, b] = volume_integral(0, w, dwdr, dim, qs[a], ks[b], Q, xg, wg)
            G[a, b] = wall_gradient(w, dwdr, dim, qs[a], ks[b], Q, xg, wg)
            N[a, b] = volume_integral(1, w, dwdr, dim, qs[a], ks[b], Q, xg, wg)


# Morris's extrapolated mirror velocity: the drag factor beta = N_ext / N is capped, so that the
# wall's viscous rate 2 nu beta N (beta N <= 3 N(0) = 4.9 / h^2) times the explicit viscous step
# 0.125 h^2 / nu stays below 1.2 (stable: below 2).  The exact factor reaches 3 at q = 0.18; at
# the first lattice row of h = 1.3 dp, q = 0.385, it is 1.8.  Morris et al. (1997) cap the factor
# of each ghost at 1.5.
EXTRAPOLATION_CAP = 3.0
EXTRAPOLATION_VERSION = 1


@functools.lru_cache(maxsize=None)
def extrapolation_table(kernel: str, dim: int) -> tuple[float, float, np.ndarray]:
    """(q0, dq, beta): the factor of the Morris wall term when the mirror fluid's velocity is
    extrapolated linearly through the wall (Morris, Fox & Zhu 1997, sec. 3.3: v_j - v_w =
    -(s / d)(v_a - v_w) at depth s behind a wall at distance d), instead of moving with it::

        int_Omega (v_a - v_j) F dV = (v_a - v_w) int_Omega (1 + s/d) F dV = beta(q) N(q) (v_a - v_w)

    beta(q) = P1(q) / (q N(q)) with P1 = int_Omega (d + s) F dV (flat wall, h = 1), capped at
    ``EXTRAPOLATION_CAP`` (it grows as 1/q at the wall) and held there for q <= 0; beta -> 1 at
    the support.  A linear shear profile then has no wall error, where the mirror moving with
    the wall slips (plane Poiseuille at L/40, h = 1.3 dp: +8 % at the centre).  The flat wall's
    factor is used for curved walls and lattice tables too."""
    def compute():
        w, dwdr, Q = _kernel_funcs(kernel, dim)
        xg, wg = gauss(24)
        qs = DQ_CURVED * np.arange(int(round(Q / DQ_CURVED)) + 1)
        flat = wall_tables(kernel, dim)          # N on the flat grid, which holds every q here
        n = flat.n[np.rint((qs - flat.q0) / flat.dq).astype(np.int64)]
        beta = np.full(qs.size, EXTRAPOLATION_CAP)
        _fill_extrapolation(w, dwdr, dim, qs, n, Q, xg, wg, beta)
        return {"beta": np.minimum(beta, EXTRAPOLATION_CAP)}

    data = disk_cached(f"{kernel}_{dim}d_extrapolation_v{EXTRAPOLATION_VERSION}.npz", compute)
    return 0.0, DQ_CURVED, data["beta"]


@njit
def _fill_extrapolation(w, dwdr, dim, qs, n, Q, xg, wg, beta):
    for a in range(1, qs.shape[0]):
        if n[a] > 1e-12:
            beta[a] = volume_integral(1, w, dwdr, dim, qs[a], 0.0, Q, xg, wg, 1) / (qs[a] * n[a])
        else:
            beta[a] = 1.0     # at the support the mirror region is a sliver: its factor tends to 1


@njit
def _fill_moments(w, dwdr, dim, qs, Q, xg, wg, mnn, mtt):
    """M_nn = int_Omega (W'/r) e_n^2 dV; M_tt from the trace int_Omega r W' dV = M_nn + (dim-1) M_tt."""
    for a in range(qs.shape[0]):
        mnn[a] = volume_integral(2, w, dwdr, dim, qs[a], 0.0, Q, xg, wg, 2)
        tr = volume_integral(3, w, dwdr, dim, qs[a], 0.0, Q, xg, wg, 0)
        mtt[a] = (tr - mnn[a]) / (dim - 1)


def exact(kernel: str, dim: int, q: float, k: float = 0.0, n_gauss: int = 32):
    """(Z, G h, N h^2) by direct quadrature (no table): the reference for tests."""
    w, dwdr, Q = _kernel_funcs(kernel, dim)
    xg, wg = gauss(n_gauss)
    return (volume_integral(0, w, dwdr, dim, float(q), float(k), Q, xg, wg),
            wall_gradient(w, dwdr, dim, float(q), float(k), Q, xg, wg),
            volume_integral(1, w, dwdr, dim, float(q), float(k), Q, xg, wg))


# ----------------------------------------------------------------- right-angle creases
@njit
def _fill_quadrant(w, dwdr, dim, qs, Q, xg, wg, Zq, Gq, Nq, M12):
    """Zq[a, b] = int_{s1 > q_a, s2 > q_b} g2 (the quadrant behind two orthogonal walls at q_a, q_b).

    Gq[a, b] = -dZq/dd1 (the slice at s1 = q_a); Nq likewise with the viscous integrand;
    M12[a, b] = int (W'/r) s1 s2 dV = -int_{s1 > q_a} s1 P(sqrt(s1^2 + q_b^2)) ds1 (by parts in
    s2: the first moment of the face s2 = q_b; P the kernel integrated along the crease).
    The s1 integrals run cumulatively from the support down, interval by interval.
    """
    nq = qs.shape[0]
    for b in range(nq):
        d2 = qs[b]
        accz = 0.0
        accn = 0.0
        accm = 0.0
        Zq[nq - 1, b] = 0.0
        Nq[nq - 1, b] = 0.0
        M12[nq - 1, b] = 0.0
        for a in range(nq - 1, -1, -1):
            Gq[a, b] = _quadrant_strip(0, w, dwdr, dim, qs[a], d2, Q, xg, wg)
            if a == nq - 1:
                continue
            lo, hi = qs[a], qs[a + 1]
            half, mid = 0.5 * (hi - lo), 0.5 * (hi + lo)
            for k in range(xg.shape[0]):
                s = mid + half * xg[k]
                accz += wg[k] * half * _quadrant_strip(0, w, dwdr, dim, s, d2, Q, xg, wg)
                accn += wg[k] * half * _quadrant_strip(1, w, dwdr, dim, s, d2, Q, xg, wg)
                accm -= wg[k] * half * s * _projected(0, w, dwdr, dim, math.sqrt(s * s + d2 * d2), Q, xg, wg)
            Zq[a, b] = accz
            Nq[a, b] = accn
            M12[a, b] = accm


@dataclass(frozen=True)
class QuadrantTables:
    """Integrals over the quadrant behind two orthogonal flat walls at q1 = d1/h, q2 = d2/h.

    z[a, b] (dimensionless), g[a, b] = -dZq/dd1 times h, n[a, b] times h^2, on
    q0 + i dq in both directions (g for the other wall is g[b, a]).  The moments
    int_quadrant (W'/r) s s dV of the hydrostatic mirror (dimensionless): m11[a, b]
    along wall 1's normal (m22 = m11[b, a]), m12 the off-diagonal, mtt along the
    crease (continuous: by parts m11 = -(q1 g + z), mtt = -z).
    """

    q0: float
    dq: float
    z: np.ndarray
    g: np.ndarray
    n: np.ndarray
    m11: np.ndarray
    m12: np.ndarray
    mtt: np.ndarray
    support_ratio: float

    def arrays(self):
        return (self.q0, self.dq, self.z, self.g, self.n)

    def moments(self):
        return (self.q0, self.dq, self.m11, self.m12, self.mtt)


DQ_QUADRANT = 0.025
QUADRANT_VERSION = 3


@functools.lru_cache(maxsize=None)
def quadrant_tables(kernel: str, dim: int) -> QuadrantTables:
    """Right-angle crease tables of ``kernel`` in ``dim`` D (computed once, cached like ``wall_tables``)."""
    def compute():
        w, dwdr, Q = _kernel_funcs(kernel, dim)
        xg, wg = gauss(12 if dim == 3 else 16)
        nq = int(round((Q - Q_MIN) / DQ_QUADRANT)) + 1
        qs = Q_MIN + DQ_QUADRANT * np.arange(nq)
        Zq, Gq, Nq, M12 = (np.zeros((nq, nq)) for _ in range(4))
        _fill_quadrant(w, dwdr, dim, qs, Q, xg, wg, Zq, Gq, Nq, M12)
        return dict(q0=Q_MIN, dq=DQ_QUADRANT, z=Zq, g=Gq, n=Nq, m11=-(qs[:, None] * Gq + Zq), m12=M12, mtt=-Zq,
                    support_ratio=Q)

    return QuadrantTables(**disk_cached(f"{kernel}_{dim}d_quadrant_v{QUADRANT_VERSION}.npz", compute))

