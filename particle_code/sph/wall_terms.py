"""The wall terms of the SPH equations over the mirror fluid behind each wall sheet (numba kernels).

The wall region behind each sheet is filled, in the continuous sense, with
"mirror" fluid of the particle's own density rho_a, pressure p_a and the wall
velocity (Harada et al. 2007 sec. 3; Mitsume et al. 2015, Comput. Part. Mech.
2:73, for polygon walls).  With the tabulated integrals of ``wall_tables``
(Z, G = |grad Z| = int_wall W dA, N = int_Omega -W'(r)/r dV, functions of
d/h and kappa h) the sums over that mirror fluid become, per sheet k,

    drho_a/dt += -rho_a G_k (v_a - v_w,k) . n_k                    kg/(m^3 s)
    dv_a/dt   += 2 (p_a / rho_a) G_k n_k                           m/s^2
    dv_a/dt   += -2 nu_w beta_k N_k (v_a - v_w,k)                  m/s^2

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
wall (beta = 1; moving and deforming walls through v_w) or, with the wall
viscosity's ``mirror_velocity = "extrapolated"``, against mirror fluid whose
velocity is extrapolated linearly through the wall as in Morris et al.'s sec. 3.3
(beta(d/h) >= 1, ``wall_tables.extrapolation_table``: the mirror moving with the
wall slips, 0.6-0.8 dp per wall in plane Poiseuille flow at h = 1.5-1.3 dp), with
nu_w = nu + alpha c0 h / (2 (dim + 2)) (the laminar viscosity of ``[fluid]``
plus an optional artificial part, Monaghan 2005, Rep. Prog. Phys. 68:1703,
eq. 4.8/4.9 with alpha of the artificial viscosity).

Near a concave crease the region behind two sheets is the union of two
half-spaces; adding both sheets counts the wedge behind both twice (at a 90 deg
edge of a box that wedge is a quadrant, a quarter of the kernel at the edge).
With ``overlap`` the kernels subtract, for sheet pairs that meet at about a
right angle, the quadrant integrals of ``wall_tables.quadrant_tables`` (as
lattice sums, ``lattice_quadrant_tables``, with the lattice tables) from the
weights and from the hydrostatic moments of the mirror pressure.

The force kernels also return each sheet's force on the particle (N), whose
reaction ``walls.loads`` carries to the wall vertices.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .wall_tables.interpolation import _lin, flat_weight, lookup, moment_lookup, quadrant_lookup, quadrant_moments


@njit(cache=True, inline="always")
def right_angle(normal, i, k, l):
    """Whether sheets k and l of particle i meet at about a right angle (|n_k . n_l| <= 0.1): a concave
    crease whose quadrant behind both sheets the weights count once."""
    dot = 0.0
    for d in range(normal.shape[2]):
        dot += normal[i, k, d] * normal[i, l, d]
    return abs(dot) <= 0.1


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
    for i in prange(nn):
        tot = 0.0
        for k in range(count[i]):
            kh = kappa[i, k] * h
            Zk, Gk, Nk = lookup(dist[i, k] / h, kh, q0, dq, z, g, n, dqc, k0, dk, dz, dg, dn, Q)
            Zs[i, k] = Zk
            Gs[i, k] = Gk / h
            Ns[i, k] = Nk / (h * h)
            tot += Zk
        if overlap:
            for k in range(count[i]):
                for l in range(k + 1, count[i]):
                    if not right_angle(normal, i, k, l):
                        continue
                    qk = dist[i, k] / h
                    ql = dist[i, l] / h
                    zq, gk, gl, nq = quadrant_lookup(qk, ql, oq0, odq, oz, og, on, Q)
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
    p_j = p_a + rho_a b.(x_j - x_a) for the body acceleration b_a of each particle
    (``body`` (N, dim): gravity minus the base acceleration, plus a turning tank's
    inertial terms; Adami et al. 2012 eq. 27 use the same idea for wall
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
            mn, mt = moment_lookup(dist[i, k] / h, q0, dq, mnn, mtt, Q)
            if curved_tangent and dist[i, k] < Q * h:
                mt -= Zs[i, k] - flat_weight(dist[i, k] / h, q0, dq, ztab)
            bn = 0.0
            for d in range(dim):
                bn += body[i, d] * normal[i, k, d]
            for d in range(dim):
                nd = normal[i, k, d]
                a = s * Gs[i, k] * nd + mn * bn * nd + mt * (body[i, d] - bn * nd)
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
                    b1 += body[i, d] * normal[i, k, d]
                    b2 += body[i, d] * normal[i, l, d]
                if abs(dot) > 0.1:
                    continue
                m11, m22, m12, mtq = quadrant_moments(dist[i, k] / h, dist[i, l] / h, oq0, odq, om11, om12, omtt,
                                                      Q)
                for d in range(dim):
                    n1 = normal[i, k, d]
                    n2 = normal[i, l, d]
                    a = -((m11 * b1 + m12 * b2) * n1 + (m12 * b1 + m22 * b2) * n2
                          + mtq * (body[i, d] - b1 * n1 - b2 * n2))
                    acc[i, d] += a
                    force[i, k, d] += 0.5 * mass[i] * a
                    force[i, l, d] += 0.5 * mass[i] * a


# (beta_q0, beta_dq, beta) of ``wall_viscous_acceleration`` for the mirror moving with the wall
MIRROR_AT_WALL_VELOCITY = (0.0, 1.0, np.empty(0))


@njit(cache=True, parallel=True)
def wall_viscous_acceleration(nu, v, mass, count, wvel, Ns, h, dist, beta_q0, beta_dq, beta, acc, force):
    """dv_a/dt += -2 nu sum_k beta_k N_k (v_a - v_w,k) (m/s^2); force[a, k] = m_a times sheet k's part (N).

    beta_k = 1 (the mirror moves with the wall) where ``beta`` is empty, else the extrapolated
    mirror's factor at q = d_k / h (``wall_tables.extrapolation_table``)."""
    n, dim = acc.shape
    extrapolated = beta.shape[0] > 0
    for i in prange(n):
        for k in range(count[i]):
            c = -2.0 * nu * Ns[i, k]
            if extrapolated:
                c *= _lin(beta, beta_q0, beta_dq, dist[i, k] / h)
            for d in range(dim):
                a = c * (v[i, d] - wvel[i, k, d])
                acc[i, d] += a
                force[i, k, d] += mass[i] * a
