"""Lookups in the wall tables inside the wall kernels: (bi)linear interpolation on uniform grids.

The flat tables are linear in q = d/h (spacing 0.0025: interpolation error
~1e-7), the curvature differences and the crease tables bilinear; both are
held at their edges (a particle deeper than q = -1 behind the wall is a leak)
and zero beyond the kernel support.  All are ``inline="always"`` numba
functions over the table arrays (``WallTables.arrays``,
``QuadrantTables.arrays`` / ``moments``), so that a kernel pays no call.
Returned values are the dimensionless table entries: multiply G by 1/h and N
by 1/h^2 for SI values.
"""
from __future__ import annotations

from numba import njit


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


@njit(cache=True, inline="always")
def _crease(q1, q2, q0, dq, a, b, c, Q):
    """(a(q1, q2), b(q1, q2), b(q2, q1), c(q1, q2)) from the crease tables on q0 + i dq (0 beyond the support).

    b is the table whose value for the other wall is b with its arguments swapped.
    """
    if q1 >= Q or q2 >= Q:
        return 0.0, 0.0, 0.0, 0.0
    return (_bilin(a, q0, dq, q0, dq, q1, q2), _bilin(b, q0, dq, q0, dq, q1, q2),
            _bilin(b, q0, dq, q0, dq, q2, q1), _bilin(c, q0, dq, q0, dq, q1, q2))


@njit(cache=True, inline="always")
def quadrant_moments(q1, q2, q0, dq, m11, m12, mtt, Q):
    """(M11, M22, M12, Mtt) of the quadrant at q1, q2 in the frame (n1, n2, crease) (0 beyond the support)."""
    M12, M11, M22, Mtt = _crease(q1, q2, q0, dq, m12, m11, mtt, Q)
    return M11, M22, M12, Mtt


@njit(cache=True, inline="always")
def quadrant_lookup(q1, q2, q0, dq, z, g, n, Q):
    """(Zq, Gq1 h, Gq2 h, Nq h^2) for two orthogonal walls at q1, q2 (0 beyond the support)."""
    return _crease(q1, q2, q0, dq, z, g, n, Q)
