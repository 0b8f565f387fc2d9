"""Contact laws and the contact response shared by every DEM contact (sphere-sphere, -wall, -block).

A law maps the overlap delta (m), effective mass m* (kg) and radius R* (m) and the
pair's material row to (f_el, c_n, k_t, c_t, mu, U_n): the elastic normal force (N),
the normal damping coefficient (N s/m), the tangential stiffness (N/m) and damping
(N s/m), the friction coefficient and the normal elastic energy (J).  The contact
drivers take the law as an argument (numba compiles one loop per law).

- ``linear_law`` (Kelvin-Voigt; Cundall & Strack 1979): f_el = k_n delta,
  c_n = 2 zeta sqrt(m* k_n), k_t from the table, c_t = 2 zeta sqrt(m* k_t),
  U_n = k_n delta^2 / 2.  Undamped period: omega0 = sqrt(k_n/m*); restitution
  e = exp(-pi zeta/sqrt(1 - zeta^2)), contact time t_c = pi/(omega0 sqrt(1-zeta^2)).
- ``hertz_law`` (Hertz-Mindlin no-slip, with the damping of Tsuji et al. 1992 in
  the form of Di Renzo & Di Maio 2004 / LIGGGHTS): f_el = 4/3 E* sqrt(R*) delta^1.5,
  S_n = 2 E* sqrt(R* delta), k_t = 8 G* sqrt(R* delta),
  c_n = 2 sqrt(5/6) beta sqrt(S_n m*), c_t = 2 sqrt(5/6) beta sqrt(k_t m*),
  beta = -ln e / sqrt(ln^2 e + pi^2), U_n = 8/15 E* sqrt(R*) delta^2.5.

``contact_response`` (the generic part): n the unit normal towards sphere i,
v the velocity of i relative to its partner at the contact point.
  normal:      f_n = f_el - c_n v.n; with ``no_tension`` max(f_n, 0).  The analytic
               restitution e(zeta) holds without the cut-off (the dashpot pulls
               at the end of the contact); LIGGGHTS' default (limitForce off) too.
  tangential:  xi <- xi projected on the tangent plane, rescaled to its old length
               (the history follows the rotating contact, Luding 2008), xi += v_t dt,
               F_t = -k_t xi - c_t v_t;  Coulomb: |F_t| <= mu f_n, on slip F_t is scaled
               onto the cone and xi = -F_t / k_t (the spring holds what friction allows).
  dissipated:  per step, trapezoidal work of the contact force minus the change of its
               stored energy (``contact_response``); dashpots, tensile cut-off and slip.
"""
from __future__ import annotations

import math

from numba import njit

_SQ56 = 2.0 * math.sqrt(5.0 / 6.0)


@njit(cache=True, inline="always")
def linear_law(delta, m_eff, r_eff, mi, mj, table):
    kn = table[mi, mj, 0]
    kt = table[mi, mj, 1]
    zeta = table[mi, mj, 2]
    cn = 2.0 * zeta * math.sqrt(m_eff * kn)
    ct = 2.0 * zeta * math.sqrt(m_eff * kt)
    return kn * delta, cn, kt, ct, table[mi, mj, 3], 0.5 * kn * delta * delta


@njit(cache=True, inline="always")
def hertz_law(delta, m_eff, r_eff, mi, mj, table):
    E = table[mi, mj, 0]
    G = table[mi, mj, 1]
    beta = table[mi, mj, 2]
    a = math.sqrt(r_eff * delta)            # contact radius
    sn = 2.0 * E * a
    kt = 8.0 * G * a
    cn = _SQ56 * beta * math.sqrt(sn * m_eff)
    ct = _SQ56 * beta * math.sqrt(kt * m_eff)
    fel = 4.0 / 3.0 * E * a * delta
    return fel, cn, kt, ct, table[mi, mj, 3], 8.0 / 15.0 * E * a * delta * delta


# The laws by integer code: the drivers take the code, not the function.  Why: a numba
# function passed as an argument made the drivers' cache miss in every new process
# (``wall_contact_forces`` compiled at the first step of every block run); the branch
# on the code is the same for every pair, so it predicts perfectly.
LINEAR, HERTZ = 0, 1


@njit(cache=True, inline="always")
def contact_law(code, delta, m_eff, r_eff, mi, mj, table):
    """(f_el, c_n, k_t, c_t, mu, u_n) of law ``code`` (``LINEAR`` or ``HERTZ``) at overlap delta (m)."""
    if code == HERTZ:
        return hertz_law(delta, m_eff, r_eff, mi, mj, table)
    return linear_law(delta, m_eff, r_eff, mi, mj, table)


# Columns of a contact's history row (carried across steps with the contact):
# the tangential spring xi (3) and, for the energy account, the previous step's
# normal force, overlap, normal elastic energy, tangential force (3) and tangential energy.
# Columns 10-13: the rolling-resistance spring torque (3) and its energy (``rolling``).
H_XI, H_FN, H_DELTA, H_UN, H_FT, H_ET, H_MR, H_ER = 0, 3, 4, 5, 6, 9, 10, 13
HISTORY_WIDTH = 14


@njit(cache=True, inline="always")
def contact_response(nx, ny, nz, vx, vy, vz, delta, fel, cn, kt, ct, mu, un, hist, slot, dt, no_tension):
    """Force (fx, fy, fz) on sphere i, normal force f_n, dissipated energy of the last step and elastic
    energy; updates the contact's history row hist[slot] (see the module docstring).

    Dissipation over the step (t - dt, t), per contact, from the trapezoidal work of the force on the
    relative displacement minus the change of the stored energy (the discrete work that leapfrog's
    kinetic energy 1/2 m v(t-dt/2).v(t+dt/2) feels, so the budget closes to O(dt^2) rotation terms):
      normal      D_n = (f_n' + f_n)/2 (delta - delta') - (U_n - U_n')
      tangential  D_t = -(F_t' + F_t)/2 . v_t dt - (U_t - U_t')      (primes: previous step; 0 if new)
    """
    vn = vx * nx + vy * ny + vz * nz
    fn = fel - cn * vn
    if no_tension and fn < 0.0:
        fn = 0.0
    tx = vx - vn * nx
    ty = vy - vn * ny
    tz = vz - vn * nz
    x0, x1, x2 = hist[slot, 0], hist[slot, 1], hist[slot, 2]
    old = x0 * x0 + x1 * x1 + x2 * x2
    if old > 0.0:
        d = x0 * nx + x1 * ny + x2 * nz
        x0 -= d * nx
        x1 -= d * ny
        x2 -= d * nz
        new = x0 * x0 + x1 * x1 + x2 * x2
        if new > 0.0:
            s = math.sqrt(old / new)
            x0 *= s
            x1 *= s
            x2 *= s
    x0 += tx * dt
    x1 += ty * dt
    x2 += tz * dt
    f0 = -kt * x0 - ct * tx
    f1 = -kt * x1 - ct * ty
    f2 = -kt * x2 - ct * tz
    ft = math.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
    fmax = mu * fn if fn > 0.0 else 0.0
    if ft > fmax:
        s = fmax / ft if ft > 0.0 else 0.0
        f0 *= s
        f1 *= s
        f2 *= s
        x0, x1, x2 = -f0 / kt, -f1 / kt, -f2 / kt
    et = 0.5 * kt * (x0 * x0 + x1 * x1 + x2 * x2)
    # energy account of the step
    diss = 0.5 * (hist[slot, H_FN] + fn) * (delta - hist[slot, H_DELTA]) - (un - hist[slot, H_UN])
    diss -= 0.5 * ((hist[slot, H_FT] + f0) * tx + (hist[slot, H_FT + 1] + f1) * ty
                   + (hist[slot, H_FT + 2] + f2) * tz) * dt
    diss -= et - hist[slot, H_ET]
    hist[slot, 0] = x0
    hist[slot, 1] = x1
    hist[slot, 2] = x2
    hist[slot, H_FN] = fn
    hist[slot, H_DELTA] = delta
    hist[slot, H_UN] = un
    hist[slot, H_FT] = f0
    hist[slot, H_FT + 1] = f1
    hist[slot, H_FT + 2] = f2
    hist[slot, H_ET] = et
    return fn * nx + f0, fn * ny + f1, fn * nz + f2, fn, diss, un + et


@njit(cache=True, inline="always")
def contact_release(hist, slot, delta, vt0, vt1, vt2, dt):
    """Dissipation of the step in which a contact ended (overlap delta <= 0 now), then clear its row.

    The force of the previous step acted over the step and drops to zero:
    D = f_n'/2 (delta - delta') + U_n' - F_t'/2 . v_t dt + U_t'."""
    if hist[slot, H_FN] == 0.0 and hist[slot, H_UN] == 0.0 and hist[slot, H_ET] == 0.0 and hist[slot, H_ER] == 0.0:
        for q in range(HISTORY_WIDTH):
            hist[slot, q] = 0.0
        hist[slot, H_DELTA] = delta
        return 0.0
    d = (0.5 * hist[slot, H_FN] * (delta - hist[slot, H_DELTA]) + hist[slot, H_UN] + hist[slot, H_ET]
         + hist[slot, H_ER])
    d -= 0.5 * (hist[slot, H_FT] * vt0 + hist[slot, H_FT + 1] * vt1 + hist[slot, H_FT + 2] * vt2) * dt
    for q in range(HISTORY_WIDTH):
        hist[slot, q] = 0.0
    # a listed pair keeps its (negative) gap: the next contact's first step starts from it
    hist[slot, H_DELTA] = delta
    return d


def max_time_step_linear(table, materials_present, contact_mass_min) -> float:
    """sqrt(m_min / k_max) (s): the driver takes time.cfl (0.25) of it, ~1/12 of a contact period."""
    import numpy as np

    mp = np.asarray(materials_present)
    k = table[np.ix_(mp, mp)][:, :, 0].max()
    kt = table[np.ix_(mp, mp)][:, :, 1].max()
    return float(math.sqrt(contact_mass_min / max(k, 3.5 * kt)))


def rayleigh_time_step(radius, density, shear_modulus, poisson) -> float:
    """Rayleigh time t_R = pi R sqrt(rho/G) / (0.1631 nu + 0.8766) (s) (Li et al. 2005; LIGGGHTS, EDEM).

    The Hertz contact time of a sphere pair is longer than t_R for any impact speed
    well below the sound speed; 0.25 t_R is the usual safe step."""
    return float(math.pi * radius * math.sqrt(density / shear_modulus) / (0.1631 * poisson + 0.8766))


@njit(cache=True, inline="always")
def linear_stiffness(delta, r_eff, mi, mj, table):
    """Normal contact stiffness of the linear law, k_n (N/m)."""
    return table[mi, mj, 0]


@njit(cache=True, inline="always")
def hertz_stiffness(delta, r_eff, mi, mj, table):
    """Tangent normal stiffness of Hertz, S_n = 2 E* sqrt(R* delta) (N/m)."""
    return 2.0 * table[mi, mj, 0] * math.sqrt(r_eff * delta)


@njit(cache=True, inline="always")
def contact_stiffness(code, delta, r_eff, mi, mj, table):
    """The normal stiffness (N/m) of law ``code`` at overlap delta: k_n (linear), S_n (Hertz)."""
    if code == HERTZ:
        return hertz_stiffness(delta, r_eff, mi, mj, table)
    return linear_stiffness(delta, r_eff, mi, mj, table)
