"""Wall weight tables (particle_code/sph/wall_tables.py): closed-form limits, brute-force
lattice sums of wall particles behind a flat wall, independent quadrature behind a
circle / sphere (curvature correction), and the right-angle crease tables.

Measured (this file asserts them):
- Z(0) = 1/2, Z(support) = 0, full-space integral 1: to 1e-12 (quadrature), 1e-9 (table).
- G = -dZ/dd: to 1e-7 by central differences of the quadrature.
- table interpolation vs direct quadrature: flat 1e-6 of G(0); curved 2e-4 of G(0).
- lattice of wall particles (spacing dp, averaged over tangential offsets) vs table:
  see LATTICE_TOL below (discretisation of the lattice, not of the table).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from particle_code.sph import wall_tables as wt
from particle_code.sph.kernels import KERNELS
from particle_code.sph.wall_tables.build import _kernel_funcs

CASES = [(k, d) for k in ("morris_quintic", "wendland_c2") for d in (2, 3)]


@pytest.fixture(scope="module", params=CASES, ids=lambda c: f"{c[0]}-{c[1]}d")
def tables(request):
    kernel, dim = request.param
    return kernel, dim, wt.wall_tables(kernel, dim)


def test_closed_form_limits(tables):
    kernel, dim, T = tables
    Q = T.support_ratio
    z0, g0, n0 = wt.exact(kernel, dim, 0.0)
    assert abs(z0 - 0.5) < 1e-12
    zf, gf, nf = wt.exact(kernel, dim, -Q)
    assert abs(zf - 1.0) < 1e-12 and gf == 0.0
    assert abs(n0 - 0.5 * nf) < 1e-10           # by symmetry, half the full Laplacian integral
    assert wt.exact(kernel, dim, Q)[0] == 0.0
    Z, G, N = T(np.array([0.0, Q, 0.999999 * Q, -0.4]))
    assert abs(Z[0] - 0.5) < 1e-9 and Z[1] == 0.0 and abs(Z[2]) < 1e-9
    assert abs(Z[3] - (1.0 - T(np.array([0.4]))[0][0])) < 1e-7   # Z(-d) = 1 - Z(d)


@pytest.mark.parametrize("k", [0.0, 0.15, -0.15])
def test_gradient_is_minus_dz_dd(tables, k):
    kernel, dim, T = tables
    kk = k * 3.0 / T.support_ratio
    e = 1e-5
    for q in (-0.3, 0.2, 0.7, 1.5):
        zm = wt.exact(kernel, dim, q - e, kk)[0]
        zp = wt.exact(kernel, dim, q + e, kk)[0]
        g = wt.exact(kernel, dim, q, kk)[1]
        assert abs(-(zp - zm) / (2 * e) - g) < 1e-7


def test_table_interpolation(tables):
    kernel, dim, T = tables
    rng = np.random.default_rng(3)
    q = rng.uniform(-0.95, T.support_ratio * 0.999, 40)
    k = rng.uniform(-T.k_max, T.k_max, 40)
    g_scale = wt.exact(kernel, dim, 0.0)[1]
    for kk, tol in ((np.zeros_like(q), 3e-6), (k, 2e-4)):
        Z, G, N = T(q, kk)
        ex = np.array([wt.exact(kernel, dim, a, b) for a, b in zip(q, kk)])
        assert np.abs(Z - ex[:, 0]).max() < tol
        assert np.abs(G - ex[:, 1]).max() < tol * g_scale
        assert np.abs(N - ex[:, 2]).max() < tol * ex[:, 2].max()


def _lattice_wall_sums(kernel, dim, h_over_dp, d_over_dp, n_offsets=4):
    """dp^dim sum W, sum dW/dn and sum -W'/r over wall particles behind y = 0 (h = 1).

    Wall particles at depth (j + 1/2) dp, tangential lattice shifted by n_offsets
    offsets per axis (averaged: the tangential sum of a periodic lattice then
    approximates the integral along the wall).
    """
    kern = KERNELS[kernel]
    h = 1.0
    dp = h / h_over_dp
    Q = kern.support_ratio
    nl = int(math.ceil(Q / dp)) + 2
    depth = -(np.arange(nl) + 0.5) * dp
    tang = np.arange(-nl, nl + 1) * dp
    w, dwdr = kern.w[dim], kern.dwdr[dim]
    d = d_over_dp * dp
    sums = np.zeros(3)
    offs = (np.arange(n_offsets) + 0.5) / n_offsets * dp
    for ox in offs:
        for oy in (offs if dim == 3 else [0.0]):
            if dim == 2:
                X, Y = np.meshgrid(tang + ox, depth, indexing="ij")
                pts = np.stack([X.ravel(), Y.ravel()], 1)
            else:
                X, Y, Zc = np.meshgrid(tang + ox, tang + oy, depth, indexing="ij")
                pts = np.stack([X.ravel(), Y.ravel(), Zc.ravel()], 1)
            rel = np.zeros(dim)
            rel[-1] = d
            e = rel - pts
            r = np.linalg.norm(e, axis=1)
            r = r[r < Q]
            en = (rel[-1] - pts[:, -1])[np.linalg.norm(e, axis=1) < Q]
            W = np.array([w(float(x), h) for x in r])
            Wd = np.array([dwdr(float(x), h) for x in r])
            sums += [W.sum(), (Wd * en / r).sum(), (-Wd / r).sum()]
    return sums * dp ** dim / (len(offs) ** (dim - 1))


# Measured agreement of a lattice of wall particles at spacing dp with the continuous
# table (worst over the lattice positions d = (m + 1/2) dp): absolute in Z, relative to
# G(0) and N(0) for the others.  This is the lattice's own (midpoint-rule in depth)
# discretisation error, second order in dp/h: Z error 9.6e-3 (quintic 2D), 2.1e-2
# (Wendland 2D/3D) at h/dp = 1.3; 2.2e-3 / 3.8e-3 at h/dp = 3 (ratio ~ (3/1.3)^2).
# It is why the effect uses lattice-consistent tables by default (wall_weight.table).
LATTICE_TOL = {1.3: 2.5e-2, 3.0: 5e-3}


@pytest.mark.parametrize("h_over_dp", [1.3, 3.0])
def test_lattice_sums_behind_flat_wall(tables, h_over_dp):
    kernel, dim, T = tables
    if dim == 3 and h_over_dp == 3.0:
        pytest.skip("3D lattice at h/dp = 3 is slow; 2D shows the convergence")
    g0 = wt.exact(kernel, dim, 0.0)[1]
    n0 = wt.exact(kernel, dim, 0.0)[2]
    worst = np.zeros(3)
    for m in range(int(T.support_ratio * h_over_dp) + 1):
        d_dp = m + 0.5                      # fluid particle positions of the lattice
        zs, gs, ns = _lattice_wall_sums(kernel, dim, h_over_dp, d_dp)
        Z, G, N = (a[0] for a in T(np.array([d_dp / h_over_dp])))
        # the wall sum of grad W along +n is -G n (Z falls away from the wall)
        worst = np.maximum(worst, [abs(zs - Z), abs(-gs - G) / g0, abs(ns - N) / n0])
    tol = LATTICE_TOL[h_over_dp]
    print(kernel, dim, h_over_dp, 'lattice vs table (Z, G, N):', worst)
    assert worst[0] < tol and worst[1] < 5 * tol and worst[2] < 5 * tol, worst


def _polar_reference(kernel, dim, q, k, n=1500):
    """int W over the region behind a circle/sphere of curvature k (h = 1), midpoint rule in
    polar/spherical coordinates about the wall centre: independent of wall_tables' slicing."""
    kern = KERNELS[kernel]
    Q = kern.support_ratio
    Rc = 1.0 / abs(k)
    rho = Rc - q if k > 0 else Rc + q
    if k > 0:
        r = Rc + (np.arange(n) + 0.5) / n * (Q - q)              # outside the circle, within reach
        dr = (Q - q) / n
    else:
        lo = max(0.0, Rc - (Q - q) - 1e-12)
        r = lo + (np.arange(n) + 0.5) / n * (Rc - lo)
        dr = (Rc - lo) / n
    th = (np.arange(2 * n) + 0.5) / (2 * n) * math.pi
    dth = math.pi / (2 * n)
    R, TH = np.meshgrid(r, th, indexing="ij")
    t = np.sqrt(np.maximum(rho * rho + R * R - 2 * rho * R * np.cos(TH), 0.0))
    wv = np.vectorize(lambda x: kern.w[dim](x, 1.0))(np.minimum(t, Q))
    if dim == 2:
        return 2.0 * (wv * R).sum() * dr * dth
    return 2.0 * math.pi * (wv * R * R * np.sin(TH)).sum() * dr * dth


@pytest.mark.parametrize("k", [0.2, -0.2])
def test_curved_weights_against_polar_quadrature(k):
    for kernel, dim in (("morris_quintic", 2), ("wendland_c2", 3)):
        T = wt.wall_tables(kernel, dim)
        kk = k * 3.0 / T.support_ratio
        for q in (0.1, 0.6, 1.3):
            ref = _polar_reference(kernel, dim, q, kk, n=700)
            assert abs(wt.exact(kernel, dim, q, kk)[0] - ref) < 2e-5
            assert abs(T(np.array([q]), np.array([kk]))[0][0] - ref) < 2e-4


def test_curvature_changes_weights_the_right_way():
    # Inside a tank (k > 0) there is more wall behind a particle than behind a plane;
    # outside a ball (k < 0) less.
    for kernel, dim in CASES:
        T = wt.wall_tables(kernel, dim)
        q = np.array([0.3, 0.8])
        zf = T(q)[0]
        assert np.all(T(q, np.full(2, 0.1))[0] > zf) and np.all(T(q, np.full(2, -0.1))[0] < zf)


def test_quadrant_tables():
    for kernel, dim in (("wendland_c2", 2), ("wendland_c2", 3)):
        Qt = wt.quadrant_tables(kernel, dim)
        i0 = int(round(-Qt.q0 / Qt.dq))
        assert abs(Qt.z[i0, i0] - 0.25) < 1e-8            # a quarter of the kernel at the edge
        # behind wall 1 only, when wall 2 is far behind the particle: the half-space
        # mirror symmetry about wall 2's plane: Zq(0, -1) = Z(0) - Zq(0, +1)
        i1 = int(round((1.0 - Qt.q0) / Qt.dq))
        assert abs(Qt.z[i0, 0] - (0.5 - Qt.z[i0, i1])) < 1e-8
        a, b = i0 + 12, i0 + 20
        assert abs(Qt.g[a, b] + (Qt.z[a + 1, b] - Qt.z[a - 1, b]) / (2 * Qt.dq)) < 1e-4


def test_lattice_sum_of_full_kernel():
    # The bulk summation density of a perfect lattice, relative to the continuous 1
    # (quoted in the module docstring; Wendland C2 at h/dp = 1.3 is 1 % high).
    assert abs(wt.lattice_sum("morris_quintic", 2, 1.0) - 1.0) < 1e-3
    assert abs(wt.lattice_sum("wendland_c2", 2, 1.3) - 1.0105) < 1e-3


def test_lattice_quadrant_closes_the_corner():
    # A fluid particle on the lattice in a 2D box corner: its own sum over the fluid lattice,
    # plus the two walls' lattice half-space tables, minus the lattice quadrant (counted by
    # both), is the full-lattice sum -- for Z and for the hydrostatic moments (W'/r) s s,
    # to the tables' interpolation error (q = d/h falls between table points).
    kernel, dim, hdp = "wendland_c2", 2, 1.5
    a = 1.0 / hdp
    T = wt.lattice_wall_tables(kernel, dim, hdp)
    Qt = wt.lattice_quadrant_tables(kernel, dim, hdp)
    w, dwdr, Q = _kernel_funcs(kernel, dim)
    m = int(np.ceil(Q / a)) + 3
    k = np.arange(-m, m + 1)
    for i1, i2 in ((0, 0), (0, 1), (1, 2)):
        d1, d2 = (i1 + 0.5) * a, (i2 + 0.5) * a           # distances to wall 1 (x = 0) and wall 2 (y = 0)
        X, Y = np.meshgrid((k + 0.5) * a - d1, (k + 0.5) * a - d2, indexing="ij")   # lattice relative to the particle
        r = np.hypot(X, Y)
        W = np.array([w(x, 1.0) if x < Q else 0.0 for x in r.ravel()]).reshape(r.shape)
        F = np.array([dwdr(x, 1.0) / x if 0 < x < Q else 0.0 for x in r.ravel()]).reshape(r.shape)
        fluid = (X + d1 > 0) & (Y + d2 > 0)
        vol = a ** dim
        full_z = W.sum() * vol
        full_m = np.array([[(F * X * X).sum(), (F * X * Y).sum()], [(F * X * Y).sum(), (F * Y * Y).sum()]]) * vol
        fz = W[fluid].sum() * vol
        fm = np.array([[(F * X * X)[fluid].sum(), (F * X * Y)[fluid].sum()],
                       [(F * X * Y)[fluid].sum(), (F * Y * Y)[fluid].sum()]]) * vol
        q1, q2 = d1, d2                                    # h = 1
        z1, z2 = T(np.array([q1]))[0][0], T(np.array([q2]))[0][0]
        mn1, mt1 = wt.moment_lookup(q1, T.q0, T.dq, T.mnn, T.mtt, T.support_ratio)
        mn2, mt2 = wt.moment_lookup(q2, T.q0, T.dq, T.mnn, T.mtt, T.support_ratio)
        zq = wt.quadrant_lookup(q1, q2, Qt.q0, Qt.dq, Qt.z, Qt.g, Qt.n, Qt.support_ratio)[0]
        m11, m22, m12, _ = wt.quadrant_moments(q1, q2, *Qt.moments(), Qt.support_ratio)
        walls_m = np.array([[mn1 + mt2 - m11, -m12], [-m12, mt1 + mn2 - m22]])
        # wall 1's normal is x: its mnn acts on xx, wall 2's mtt too; the quadrant's off-diagonal
        # enters with the sign of s1 s2 = (-X)(-Y)
        walls_m[0, 1] = walls_m[1, 0] = -m12
        assert abs(fz + z1 + z2 - zq - full_z) < 2e-3, (i1, i2, fz + z1 + z2 - zq, full_z)
        np.testing.assert_allclose(fm + walls_m, full_m, atol=5e-3)
        assert abs(fm[0, 1] - m12) < 5e-3
