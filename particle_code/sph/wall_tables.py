"""Wall weight tables: kernel integrals over the space behind a wall, flat and curved.

Harada, Koshizuka & Kawaguchi (2007, "Improvement of the boundary conditions
in smoothed particle hydrodynamics", Computer Graphics & Geometry 9(3):2) and,
for polygon walls, Mitsume, Yoshimura, Murotani & Yamada (2015, Comput. Part.
Mech. 2:73) replace the wall particles by functions of the distance d from a
particle to the wall, integrated once.  Here the integrals are *continuous*
(no wall-particle lattice), so they do not depend on dp; with the support
radius ``Q h`` and q = d/h they are functions of q alone, per kernel and
dimension (``Omega`` is the region behind the wall, y the integration point,
r = |x - y|; N is the Morris viscous sum, (x . grad W) / r^2 = W'/r)::

    Z(d)  = int_Omega W(r) dV                                 dimensionless
    G(d)  = -dZ/dd = int_{wall surface} W(r) dA  (>= 0)       1/m   (grad Z = -G n)
    N(d)  = int_Omega -W'(r) / r dV  (>= 0)                   1/m^2

Z is the wall's share of the kernel's unit integral, so the wall density is
``rho_w Z`` (the continuous form of sum_wall m_j W_ij with wall mass density
rho_w); a particle at the wall (d = 0) has Z = 1/2 and one at the support has
Z = 0.  G is the surface integral of W over the wall (divergence theorem:
grad int_Omega W(x-y) dy = -oint W n_out dA), which gives the pressure-gradient
term; N is the Morris Laplacian's integral over Omega, which gives the no-slip
viscous term.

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

How the integrals are done.  Everything is reduced to 1D integrals of the
radial kernel over spheres around the wall centre: in 3D the integral of g(t)
over a sphere of radius R' at distance rho from its centre is exactly
(2 pi R'/rho) int_{|rho-R'|}^{rho+R'} g(t) t dt (for a plane at distance s:
2 pi int_s g(t) t dt), a piecewise polynomial for the kernels here, done by
Gauss-Legendre between the kernel's knots (exact to round-off); in 2D the
circle integral is done in the polar angle (plane: along the line) with
Gauss-Legendre between the knot angles.  Volume integrals (Z, N) integrate
those surface integrals over the depth s behind the wall (parallel planes /
concentric spheres), again by composite Gauss between the knots.  The
accuracy (checked in ``tests/sph/test_wall_weight_tables.py``): Z(0) = 1/2 and
the full-space integral 1 to 1e-12, G = -dZ/dd to 1e-8, agreement with
brute-force lattice sums (see there).

Tables are computed once per (kernel, dim) on first use (a few tenths of a
second) and kept in memory (``functools.lru_cache``); nothing is computed at
import time.  The only dp-dependent quantity, ``lattice_sum`` (the discrete
full-kernel sum dp^dim sum_j W_ij of a perfect lattice, which a summation
density of the fluid actually reaches in the bulk), is cached per (kernel,
dim, h/dp).
"""
from __future__ import annotations

import dataclasses
import functools
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numba import njit

from .kernels import KERNELS

# The Morris viscous term's (x . grad W) / r^2 is F = W'(r)/r, finite at r = 0 for every kernel
# here, so it is used without Morris et al.'s (1997) regularisation r^2 + 0.01 h^2
# (laminar_viscosity.py says what that cost).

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

_GAUSS: dict = {}


def _gauss(n: int):
    if n not in _GAUSS:
        _GAUSS[n] = np.polynomial.legendre.leggauss(n)
    return _GAUSS[n]


# ----------------------------------------------------------------- integrands
# The table builders take the kernel functions as arguments.  numba cannot cache
# functions typed on other functions (saving their index fails), and it need not:
# the tables they build are cached on disk (``_disk_cached``).  The lookups below
# are cached as usual.
@njit
def _g(kind, w, dwdr, t):
    """The radial integrand at distance t (h = 1).

    0 -> W(t); 1 -> -W'(t)/t (Morris Laplacian); 2 -> W'(t)/t and
    3 -> t W'(t) (the moment tensor of the hydrostatic mirror pressure).
    """
    if kind == 0:
        return w(t, 1.0)
    if kind == 1:
        return -_fac(dwdr, t)
    if kind == 2:
        return _fac(dwdr, t)
    return t * dwdr(t, 1.0)


@njit
def _fac(dwdr, t):
    """W'(t)/t (h = 1), with its limit W''(0) at t = 0."""
    if t < 1e-9:
        t = 1e-9
    return dwdr(t, 1.0) / t


@njit(cache=True)
def _add_breaks(lo, hi, Q, extra, out):
    """Sorted breakpoints in [lo, hi]: lo, the kernel knots 1..Q, the extra points, hi."""
    m = 0
    out[m] = lo
    m += 1
    for kk in range(1, int(Q) + 1):
        if lo < kk < hi:
            out[m] = kk
            m += 1
    for e in extra:
        if lo < e < hi:
            out[m] = e
            m += 1
    out[m] = hi
    m += 1
    out[:m].sort()
    return m


@njit
def _radial_t(kind, w, dwdr, a, b, Q, c0, c2, xg, wg):
    """int_a^b g(t) t (c0 + c2 t^2) dt (h = 1), Gauss between the knots (3D shells)."""
    if b > Q:
        b = Q
    if b <= a:
        return 0.0
    br = np.empty(8)
    m = _add_breaks(a, b, Q, np.empty(0), br)
    total = 0.0
    for p in range(m - 1):
        lo, hi = br[p], br[p + 1]
        half, mid = 0.5 * (hi - lo), 0.5 * (hi + lo)
        for k in range(xg.shape[0]):
            t = mid + half * xg[k]
            total += wg[k] * half * _g(kind, w, dwdr, t) * t * (c0 + c2 * t * t)
    return total


@njit
def surface_integral(kind, w, dwdr, dim, rho, Rs, weight_cos, Q, xg, wg):
    """Integral of g(|x - y|) over a sphere/circle of radius Rs at distance rho from its centre.

    ``Rs = inf`` means a plane (line) at distance |rho| from x.  With
    ``weight_cos`` the integrand carries cos(phi) (phi: angle at the centre
    between x and y; 1 on a plane), which turns the integral of W into G.
    Units: h = 1; 3D returns an area integral, 2D a line integral.
    """
    if not math.isfinite(Rs):
        s = abs(rho)
        if s >= Q:
            return 0.0
        if dim == 3:
            return 2.0 * math.pi * _radial_t(kind, w, dwdr, s, Q, Q, 1.0, 0.0, xg, wg)
        umax = math.sqrt(Q * Q - s * s)
        br = np.empty(2 * int(Q) + 4)
        extra = np.empty(int(Q))
        for kk in range(1, int(Q) + 1):
            extra[kk - 1] = math.sqrt(kk * kk - s * s) if kk > s else -1.0
        m = _add_breaks(0.0, umax, Q, extra, br)
        # knots were given in t; _add_breaks also inserted u = 1..Q, harmless extra splits
        total = 0.0
        for p in range(m - 1):
            lo, hi = br[p], br[p + 1]
            half, mid = 0.5 * (hi - lo), 0.5 * (hi + lo)
            for k in range(xg.shape[0]):
                u = mid + half * xg[k]
                total += wg[k] * half * _g(kind, w, dwdr, math.sqrt(s * s + u * u))
        return 2.0 * total
    a = abs(rho - Rs)
    if a >= Q:
        return 0.0
    if dim == 3:
        # dA = 2 pi (Rs / rho) t dt; cos(phi) = (rho^2 + Rs^2 - t^2) / (2 rho Rs)
        if weight_cos:
            c0 = (rho * rho + Rs * Rs) / (2.0 * rho * Rs)
            c2 = -1.0 / (2.0 * rho * Rs)
        else:
            c0, c2 = 1.0, 0.0
        return 2.0 * math.pi * Rs / rho * _radial_t(kind, w, dwdr, a, rho + Rs, Q, c0, c2, xg, wg)
    # 2D: dl = Rs dphi, t^2 = rho^2 + Rs^2 - 2 rho Rs cos(phi); integrate phi in [0, phimax], double.
    cmax = (rho * rho + Rs * Rs - Q * Q) / (2.0 * rho * Rs)
    phimax = math.pi if cmax <= -1.0 else math.acos(min(1.0, cmax))
    extra = np.empty(int(Q) + 3)
    ne = 0
    # knot angles, and angles where t = a + 0.05, 0.2, 0.6: the integrand varies on the
    # scale of a near phi = 0 when the circle passes close to x (penetrated particles).
    for kk in range(1, int(Q) + 1):
        c = (rho * rho + Rs * Rs - kk * kk) / (2.0 * rho * Rs)
        extra[ne] = math.acos(c) if -1.0 < c < 1.0 else -1.0
        ne += 1
    for dt in (0.05, 0.2, 0.6):
        tt = a + dt
        c = (rho * rho + Rs * Rs - tt * tt) / (2.0 * rho * Rs)
        extra[ne] = math.acos(c) if -1.0 < c < 1.0 else -1.0
        ne += 1
    br = np.empty(int(Q) + 8)
    m = 0
    br[m] = 0.0
    m += 1
    for e in extra[:ne]:
        if 0.0 < e < phimax:
            br[m] = e
            m += 1
    br[m] = phimax
    m += 1
    br[:m].sort()
    total = 0.0
    for p in range(m - 1):
        lo, hi = br[p], br[p + 1]
        half, mid = 0.5 * (hi - lo), 0.5 * (hi + lo)
        for k in range(xg.shape[0]):
            phi = mid + half * xg[k]
            t = math.sqrt(max(rho * rho + Rs * Rs - 2.0 * rho * Rs * math.cos(phi), 0.0))
            if t < Q:
                f = _g(kind, w, dwdr, t)
                if weight_cos:
                    f *= math.cos(phi)
                total += wg[k] * half * f
    return 2.0 * Rs * total


@njit(cache=True)
def _geometry(d, k):
    """(rho, Rc, sign): distance of x from the wall centre, wall radius, +1 concave / -1 convex."""
    if abs(k) < 1e-9:
        # radius of curvature beyond 1e9 h: flat to round-off, and the sphere formulas would cancel
        return d, np.inf, 0.0
    Rc = 1.0 / abs(k)
    if k > 0.0:
        return Rc - d, Rc, 1.0   # fluid inside: Omega = |y| > Rc
    return Rc + d, Rc, -1.0      # fluid outside: Omega = |y| < Rc


@njit
def volume_integral(kind, w, dwdr, dim, d, k, Q, xg, wg, npow=0):
    """int_Omega g dV for a particle at signed distance d from a wall of curvature k (h = 1).

    Omega is sliced into surfaces parallel to the wall at depth s >= 0 behind it
    (planes, or spheres/circles of radius Rc +- s); the particle is at distance
    |d + s| from the slice at depth s, so the slices that matter have
    -Q < d + s < Q.  ``npow`` weights each slice by (d + s)^npow, the normal
    offset of the slice from x (flat walls only; for the tensor moments).
    """
    rho, Rc, sgn = _geometry(d, k)
    smax = Q - d
    if sgn < 0.0:
        smax = min(smax, Rc)
    if smax <= 0.0:
        return 0.0
    extra = np.empty(2 * int(Q) + 2)
    ne = 0
    for kk in range(-int(Q), int(Q) + 1):
        extra[ne] = kk - d   # d + s = knot: where the slice integral changes its polynomial piece
        ne += 1
    br = np.empty(2 * int(Q) + 6)
    m = _add_breaks(max(0.0, -Q - d), smax, 0.0, extra[:ne], br)
    total = 0.0
    for p in range(m - 1):
        lo, hi = br[p], br[p + 1]
        half, mid = 0.5 * (hi - lo), 0.5 * (hi + lo)
        for j in range(xg.shape[0]):
            s = mid + half * xg[j]
            if sgn == 0.0:
                f = surface_integral(kind, w, dwdr, dim, d + s, np.inf, False, Q, xg, wg) * (d + s) ** npow
            else:
                f = surface_integral(kind, w, dwdr, dim, rho, Rc + sgn * s, False, Q, xg, wg)
            total += wg[j] * half * f
    return total


@njit
def wall_gradient(w, dwdr, dim, d, k, Q, xg, wg):
    """G(d, k) = int_wall W cos(phi) dA = -dZ/dd (h = 1)."""
    rho, Rc, sgn = _geometry(d, k)
    if sgn == 0.0:
        return surface_integral(0, w, dwdr, dim, d, np.inf, True, Q, xg, wg)
    return surface_integral(0, w, dwdr, dim, rho, Rc, True, Q, xg, wg)


@njit
def _fill(w, dwdr, dim, qs, ks, Q, xg, wg, Z, G, N):
    for a in range(qs.shape[0]):
        for b in range(ks.shape[0]):
            Z[a, b] = volume_integral(0, w, dwdr, dim, qs[a], ks[b], Q, xg, wg)
            G[a, b] = wall_gradient(w, dwdr, dim, qs[a], ks[b], Q, xg, wg)
            N[a, b] = volume_integral(1, w, dwdr, dim, qs[a], ks[b], Q, xg, wg)


# ----------------------------------------------------------------- the tables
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


def _disk_cached(name: str, compute) -> dict:
    """The arrays ``compute()`` returns (a dict), kept as ``NUMBA_CACHE_DIR/wall_tables/name``.

    Without ``NUMBA_CACHE_DIR`` (``scripts/_venv.sh`` sets it) they are computed
    each time.  0-d entries come back as floats.  A stale or partial file is
    recomputed; the file is written atomically, so parallel test processes never
    read half of one.
    """
    root = os.environ.get("NUMBA_CACHE_DIR")
    path = Path(root) / "wall_tables" / name if root else None
    if path is not None and path.is_file():
        try:
            with np.load(path) as data:
                return {k: float(data[k]) if data[k].ndim == 0 else data[k] for k in data.files}
        except (OSError, KeyError, ValueError):
            pass
    out = compute()
    if path is not None:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")
            np.savez(tmp, **out)
            os.replace(tmp, path)
        except OSError:
            pass
    return out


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

    return WallTables(kernel=kernel, dim=dim, **_disk_cached(f"{kernel}_{dim}d_v{TABLE_VERSION}.npz", compute))


def _compute_tables(kernel: str, dim: int) -> WallTables:
    w, dwdr, Q = _kernel_funcs(kernel, dim)
    xg, wg = _gauss(24)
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
def _fill_moments(w, dwdr, dim, qs, Q, xg, wg, mnn, mtt):
    """M_nn = int_Omega (W'/r) e_n^2 dV; M_tt from the trace int_Omega r W' dV = M_nn + (dim-1) M_tt."""
    for a in range(qs.shape[0]):
        mnn[a] = volume_integral(2, w, dwdr, dim, qs[a], 0.0, Q, xg, wg, 2)
        tr = volume_integral(3, w, dwdr, dim, qs[a], 0.0, Q, xg, wg, 0)
        mtt[a] = (tr - mnn[a]) / (dim - 1)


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


# ----------------------------------------------------------------- lookups
@njit(cache=True, inline="always")
def _lin(table, x0, dx, x):
    """Linear interpolation in a uniform 1D table, held constant beyond its ends."""
    u = (x - x0) / dx
    n = table.shape[0]
    if u <= 0.0:
        return table[0]
    if u >= n - 1:
        return table[n - 1]
    i = int(u)
    f = u - i
    return (1.0 - f) * table[i] + f * table[i + 1]


@njit(cache=True, inline="always")
def _bilin(table, x0, dx, y0, dy, x, y):
    """Bilinear interpolation in a uniform 2D table, clamped at its edges."""
    nx, ny = table.shape
    u = min(max((x - x0) / dx, 0.0), nx - 1.000000001)
    v = min(max((y - y0) / dy, 0.0), ny - 1.000000001)
    i, j = int(u), int(v)
    fu, fv = u - i, v - j
    return ((1.0 - fu) * ((1.0 - fv) * table[i, j] + fv * table[i, j + 1])
            + fu * ((1.0 - fv) * table[i + 1, j] + fv * table[i + 1, j + 1]))


@njit(cache=True, inline="always")
def lookup(q, k, q0, dq, z, g, n, dqc, k0, dk, dz, dg, dn, Q):
    """(Z, G h, N h^2) at q = d/h and k = kappa h: flat table plus the curvature difference.

    Beyond the support (q >= Q) all three are 0.  k = 0 skips the curvature
    table (flat walls pay nothing for it).
    """
    if q >= Q:
        return 0.0, 0.0, 0.0
    Z = _lin(z, q0, dq, q)
    G = _lin(g, q0, dq, q)
    N = _lin(n, q0, dq, q)
    if k != 0.0:
        Z += _bilin(dz, q0, dqc, k0, dk, q, k)
        G += _bilin(dg, q0, dqc, k0, dk, q, k)
        N += _bilin(dn, q0, dqc, k0, dk, q, k)
    return Z, G, N


@njit(cache=True, inline="always")
def flat_weight(q, q0, dq, z):
    """Z of the flat wall at q = d/h (the caller checks q < Q)."""
    return _lin(z, q0, dq, q)


@njit(cache=True, inline="always")
def moment_lookup(q, q0, dq, mnn, mtt, Q):
    """(M_nn, M_tt) at q = d/h (flat wall; 0 beyond the support)."""
    if q >= Q:
        return 0.0, 0.0
    return _lin(mnn, q0, dq, q), _lin(mtt, q0, dq, q)


@njit(cache=True)
def lookup_many(q, k, q0, dq, z, g, n, dqc, k0, dk, dz, dg, dn, Q, out):
    for i in range(q.shape[0]):
        a, b, c = lookup(q[i], k[i], q0, dq, z, g, n, dqc, k0, dk, dz, dg, dn, Q)
        out[i, 0] = a
        out[i, 1] = b
        out[i, 2] = c


def exact(kernel: str, dim: int, q: float, k: float = 0.0, n_gauss: int = 32):
    """(Z, G h, N h^2) by direct quadrature (no table): the reference for tests."""
    w, dwdr, Q = _kernel_funcs(kernel, dim)
    xg, wg = _gauss(n_gauss)
    return (volume_integral(0, w, dwdr, dim, float(q), float(k), Q, xg, wg),
            wall_gradient(w, dwdr, dim, float(q), float(k), Q, xg, wg),
            volume_integral(1, w, dwdr, dim, float(q), float(k), Q, xg, wg))


# ----------------------------------------------------------------- right-angle creases
@njit
def _projected(kind, w, dwdr, dim, rho, Q, xg, wg):
    """The kernel seen in the plane normal to a crease: g itself in 2D, its line integral in 3D."""
    if dim == 2:
        return _g(kind, w, dwdr, rho) if rho < Q else 0.0
    return surface_integral(kind, w, dwdr, 2, rho, np.inf, False, Q, xg, wg)


@njit
def _quadrant_strip(kind, w, dwdr, dim, s, d2, Q, xg, wg):
    """int_{d2}^{sqrt(Q^2 - s^2)} g2(sqrt(s^2 + t^2)) dt: the quadrant's slice at depth s behind wall 1."""
    if abs(s) >= Q:
        return 0.0
    tmax = math.sqrt(Q * Q - s * s)
    if d2 >= tmax:
        return 0.0
    lo = max(d2, -tmax)
    extra = np.empty(2 * int(Q) + 1)
    ne = 0
    for kk in range(1, int(Q) + 1):
        if kk > abs(s):
            t = math.sqrt(kk * kk - s * s)
            extra[ne] = t
            extra[ne + 1] = -t
            ne += 2
    extra[ne] = 0.0
    ne += 1
    br = np.empty(2 * int(Q) + 4)
    m = _add_breaks(lo, tmax, 0.0, extra[:ne], br)
    total = 0.0
    for p in range(m - 1):
        a, b = br[p], br[p + 1]
        half, mid = 0.5 * (b - a), 0.5 * (b + a)
        for k in range(xg.shape[0]):
            t = mid + half * xg[k]
            total += wg[k] * half * _projected(kind, w, dwdr, dim, math.sqrt(s * s + t * t), Q, xg, wg)
    return total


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
        xg, wg = _gauss(12 if dim == 3 else 16)
        nq = int(round((Q - Q_MIN) / DQ_QUADRANT)) + 1
        qs = Q_MIN + DQ_QUADRANT * np.arange(nq)
        Zq, Gq, Nq, M12 = (np.zeros((nq, nq)) for _ in range(4))
        _fill_quadrant(w, dwdr, dim, qs, Q, xg, wg, Zq, Gq, Nq, M12)
        return dict(q0=Q_MIN, dq=DQ_QUADRANT, z=Zq, g=Gq, n=Nq, m11=-(qs[:, None] * Gq + Zq), m12=M12, mtt=-Zq,
                    support_ratio=Q)

    return QuadrantTables(**_disk_cached(f"{kernel}_{dim}d_quadrant_v{QUADRANT_VERSION}.npz", compute))


@njit(cache=True, inline="always")
def quadrant_moments(q1, q2, q0, dq, m11, m12, mtt, Q):
    """(M11, M22, M12, Mtt) of the quadrant at q1, q2 in the frame (n1, n2, crease) (0 beyond the support)."""
    if q1 >= Q or q2 >= Q:
        return 0.0, 0.0, 0.0, 0.0
    return (_bilin(m11, q0, dq, q0, dq, q1, q2), _bilin(m11, q0, dq, q0, dq, q2, q1),
            _bilin(m12, q0, dq, q0, dq, q1, q2), _bilin(mtt, q0, dq, q0, dq, q1, q2))


@njit(cache=True, inline="always")
def quadrant_lookup(q1, q2, q0, dq, z, g, n, Q):
    """(Zq, Gq1 h, Gq2 h, Nq h^2) for two orthogonal walls at q1, q2 (0 beyond the support)."""
    if q1 >= Q or q2 >= Q:
        return 0.0, 0.0, 0.0, 0.0
    return (_bilin(z, q0, dq, q0, dq, q1, q2), _bilin(g, q0, dq, q0, dq, q1, q2),
            _bilin(g, q0, dq, q0, dq, q2, q1), _bilin(n, q0, dq, q0, dq, q1, q2))


# ----------------------------------------------------------------- lattice-consistent variant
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
    return dataclasses.replace(cont, **_disk_cached(tag, compute))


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
