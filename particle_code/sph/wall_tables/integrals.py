"""The quadrature of the wall tables: integrals of the radial kernel behind a wall (h = 1).

Everything is reduced to 1D integrals of the radial kernel over spheres around
the wall centre: in 3D the integral of g(t) over a sphere of radius R' at
distance rho from its centre is exactly (2 pi R'/rho) int_{|rho-R'|}^{rho+R'}
g(t) t dt (for a plane at distance s: 2 pi int_s g(t) t dt), a piecewise
polynomial for the kernels here, done by Gauss-Legendre between the kernel's
knots (exact to round-off); in 2D the circle integral is done in the polar angle
(plane: along the line) with Gauss-Legendre between the knot angles.  Volume
integrals (Z, N) integrate those surface integrals over the depth s behind the
wall (parallel planes / concentric spheres), again by composite Gauss between
the knots.  The accuracy (checked in ``tests/sph/test_wall_weight_tables.py``):
Z(0) = 1/2 and the full-space integral 1 to 1e-12, G = -dZ/dd to 1e-8,
agreement with brute-force lattice sums (see there).

A curved wall is a sphere (3D) or circle (2D) of radius 1/|k| (k = kappa h)
with the fluid on the concave side (k > 0, inside a tank) or on the convex side
(k < 0, outside a ball).  The right-angle crease (the quadrant behind two
orthogonal flat walls) is integrated in the plane normal to the crease.

The Morris viscous term's (x . grad W) / r^2 is F = W'(r)/r, finite at r = 0
for every kernel here, so it is used without Morris et al.'s (1997)
regularisation r^2 + 0.01 h^2 (laminar_viscosity.py says what that cost).

The integrands take the kernel functions as arguments.  numba cannot cache
functions typed on other functions (saving their index fails), and it need not:
the tables they build are cached on disk (``cache.disk_cached``).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

_GAUSS: dict = {}


def gauss(n: int):
    """Gauss-Legendre nodes and weights on [-1, 1] (kept per n)."""
    if n not in _GAUSS:
        _GAUSS[n] = np.polynomial.legendre.leggauss(n)
    return _GAUSS[n]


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


@njit(cache=True, inline="always")
def _gauss_node(br, j, xg, wg):
    """Node j of the composite Gauss-Legendre rule on the intervals br[p]..br[p + 1]: (x, weight).

    The nodes run interval by interval, ``xg.shape[0]`` per interval; summing
    weight * f(x) over j < (m - 1) ng integrates f from br[0] to br[m - 1].
    """
    ng = xg.shape[0]
    p = j // ng
    k = j - p * ng
    lo, hi = br[p], br[p + 1]
    half, mid = 0.5 * (hi - lo), 0.5 * (hi + lo)
    return mid + half * xg[k], wg[k] * half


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
    for j in range((m - 1) * xg.shape[0]):
        t, wt = _gauss_node(br, j, xg, wg)
        total += wt * _g(kind, w, dwdr, t) * t * (c0 + c2 * t * t)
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
        for j in range((m - 1) * xg.shape[0]):
            u, wt = _gauss_node(br, j, xg, wg)
            total += wt * _g(kind, w, dwdr, math.sqrt(s * s + u * u))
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
    for j in range((m - 1) * xg.shape[0]):
        phi, wt = _gauss_node(br, j, xg, wg)
        t = math.sqrt(max(rho * rho + Rs * Rs - 2.0 * rho * Rs * math.cos(phi), 0.0))
        if t < Q:
            f = _g(kind, w, dwdr, t)
            if weight_cos:
                f *= math.cos(phi)
            total += wt * f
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
    for j in range((m - 1) * xg.shape[0]):
        s, wt = _gauss_node(br, j, xg, wg)
        if sgn == 0.0:
            f = surface_integral(kind, w, dwdr, dim, d + s, np.inf, False, Q, xg, wg) * (d + s) ** npow
        else:
            f = surface_integral(kind, w, dwdr, dim, rho, Rc + sgn * s, False, Q, xg, wg)
        total += wt * f
    return total


@njit
def wall_gradient(w, dwdr, dim, d, k, Q, xg, wg):
    """G(d, k) = int_wall W cos(phi) dA = -dZ/dd (h = 1)."""
    rho, Rc, sgn = _geometry(d, k)
    if sgn == 0.0:
        return surface_integral(0, w, dwdr, dim, d, np.inf, True, Q, xg, wg)
    return surface_integral(0, w, dwdr, dim, rho, Rc, True, Q, xg, wg)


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
    for j in range((m - 1) * xg.shape[0]):
        t, wt = _gauss_node(br, j, xg, wg)
        total += wt * _projected(kind, w, dwdr, dim, math.sqrt(s * s + t * t), Q, xg, wg)
    return total

