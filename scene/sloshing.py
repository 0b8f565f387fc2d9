"""Linear sloshing of liquid in an upright circular cylindrical tank under lateral base motion.

Potential flow, rigid tank of inner radius R filled to depth h, base acceleration
a(t) along x (the liquid feels -a(t) in the tank frame).  The antisymmetric modes
(m = 1) have wave numbers xi_n / R, xi_n the zeros of J1' (1.8412, 5.3314, 8.5363, ...),
and circular frequencies

    omega_n^2 = (g xi_n / R) tanh(xi_n h / R)                       (Abramson 1966, NASA SP-106, ch. 2)

The free-surface elevation at radius r on the excitation axis is a sum of modes,

    eta(r, t) = sum_n e_n(t) J1(xi_n r / R) / J1(xi_n),
    e_n'' + omega_n^2 e_n = -(omega_n^2 / g) C_n a(t),   C_n = 2 R / (xi_n^2 - 1),

from the free-surface conditions with r = sum_n C_n J1(xi_n r/R)/J1(xi_n) (so that
sum_n C_n = R).  From rest under a(t) = A sin(omega_1 t) the first mode is
e_1 = -(C_1 A / 2g)(sin w t - w t cos w t): its envelope grows at A R w / (g (xi_1^2 - 1)).
The steady design value is Housner's eta_max = 0.837 R S_a / g (API 650 Annex E).

The liquid's lateral force on a rigid tank splits the same way (Veletsos & Yang 1977; Housner
1963): mode n acts as a mass m_n = m 2 R tanh(xi_n h/R) / (xi_n (xi_n^2 - 1) h) on a spring of
frequency omega_n, x_n'' + omega_n^2 x_n = -a(t), and the rest, m_i = m - sum_n m_n, moves with the
tank (the impulsive mass), so that F_x = -m_i a(t) + sum_n m_n omega_n^2 x_n(t).
"""
from __future__ import annotations

import math

import numpy as np
from scipy import special

G = 9.81  # m/s^2


def response(numerator, denominator, u: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Output of the linear system numerator(s)/denominator(s) from rest under u(t), exact for
    piecewise-linear u (scipy.signal.lsim) on a uniform grid as fine as the finest sample
    spacing, read back at the samples ``t`` (which need not be uniform)."""
    from scipy import signal  # here: importing it (and scipy.stats with it) costs every program start 1-2 s

    t = np.asarray(t, float)
    dt = np.min(np.diff(t))
    grid = t[0] + dt * np.arange(int(np.ceil((t[-1] - t[0]) / dt * (1 - 1e-12))) + 1)
    _, y, _ = signal.lsim(signal.lti(numerator, denominator), np.interp(grid, t, u), grid)
    return np.interp(t, grid, y)


def mode_numbers(n_modes: int) -> np.ndarray:
    """xi_n, the first ``n_modes`` positive zeros of J1'."""
    return special.jnp_zeros(1, n_modes)


def frequencies(radius: float, depth: float, n_modes: int = 1, g: float = G) -> np.ndarray:
    """omega_n (rad/s) of the first antisymmetric modes."""
    xi = mode_numbers(n_modes)
    return np.sqrt(g * xi / radius * np.tanh(xi * depth / radius))


def first_period(radius: float, depth: float, g: float = G) -> float:
    """T1 = 2 pi / omega_1 (s)."""
    return float(2 * math.pi / frequencies(radius, depth, 1, g)[0])


def wall_elevation(t: np.ndarray, a: np.ndarray, radius: float, depth: float, r: float | None = None,
                   n_modes: int = 3, g: float = G) -> np.ndarray:
    """eta(r, t) on the excitation axis (m, positive up at +x) for the base acceleration
    samples a(t) (m/s^2, along +x), from rest, summed over ``n_modes`` modes (``response``).
    ``r`` defaults to the wall."""
    r = radius if r is None else r
    xi = mode_numbers(n_modes)
    w = frequencies(radius, depth, n_modes, g)
    out = np.zeros_like(np.asarray(t, dtype=float))
    for xn, wn in zip(xi, w):
        cn = 2 * radius / (xn ** 2 - 1)
        shape = special.j1(xn * r / radius) / special.j1(xn)
        out += shape * response([-(wn ** 2) * cn / g], [1.0, 0.0, wn ** 2], a, t)
    return out


def first_mode_resonant(t: np.ndarray, amplitude: float, radius: float, depth: float,
                        g: float = G) -> np.ndarray:
    """The issue's closed form at the wall: eta = -(A/g)[R sin wt - (R/(xi^2-1))(sin wt + wt cos wt)]
    (first mode resonant, the higher modes quasi-static), for a(t) = A sin(omega_1 t) from rest."""
    xi = mode_numbers(1)[0]
    w = frequencies(radius, depth, 1, g)[0]
    wt = w * np.asarray(t, dtype=float)
    return -(amplitude / g) * (radius * np.sin(wt) - radius / (xi ** 2 - 1) * (np.sin(wt) + wt * np.cos(wt)))


def gauge_response(t: np.ndarray, difference: np.ndarray, amplitude: float, period: float, radius: float,
                   depth: float, r: float, periods: int, n_modes: int = 3, g: float = G) -> dict:
    """A run's linear response against the modal solution: ``difference`` (m) is the elevation of a
    gauge at +r minus the one at -r on the excitation axis, sampled at ``t`` (s) from the start of
    a(t) = amplitude sin(2 pi t / period).  Returns the envelope ratio (largest |difference| over
    the modal solution's, 3 modes) in each excitation period 2 .. ``periods`` (the first is too
    small to read) and the phase lag (in periods, positive: the run lags) of the largest normalised
    correlation of the two after the first period."""
    difference = difference - difference[0]      # the fill's own level difference at the start
    theory = 2 * wall_elevation(t, amplitude * np.sin(2 * np.pi * t / period), radius, depth, r=r,
                                n_modes=n_modes, g=g)
    envelope = []
    for k in range(1, periods):
        within = (t >= k * period) & (t < (k + 1) * period)
        envelope.append(float(np.abs(difference[within]).max() / np.abs(theory[within]).max()))
    dt = np.median(np.diff(t))
    reach = int(0.5 * period / dt)
    # the same samples of the modal solution for every lag: after the first period, a half period
    # short of the record's end so that every shifted window lies inside the record
    window = np.arange(max(int(np.searchsorted(t, period)), reach), len(t) - reach)
    lags = np.arange(-reach, reach + 1)
    # normalised by the shifted record's norm: a growing response would favour the later samples
    corr = [np.dot(difference[window + k], theory[window]) / np.linalg.norm(difference[window + k]) for k in lags]
    return {"envelope": envelope, "phase_periods": float(lags[int(np.argmax(corr))] * dt / period)}


def housner_wave_height(radius: float, spectral_acceleration: float, g: float = G) -> float:
    """Design sloshing wave height eta_max = 0.837 R S_a / g (m) (Housner 1963; API 650 E.7.2)."""
    return 0.837 * radius * spectral_acceleration / g


def convective_masses(mass: float, radius: float, depth: float, n_modes: int) -> np.ndarray:
    """m_n (kg) of the first antisymmetric modes for a liquid of mass ``mass``."""
    xi = mode_numbers(n_modes)
    return mass * 2 * radius * np.tanh(xi * depth / radius) / (xi * (xi ** 2 - 1) * depth)


def rigid_tank_force(t: np.ndarray, a: np.ndarray, mass: float, radius: float, depth: float,
                     n_modes: int = 3, g: float = G) -> np.ndarray:
    """F_x (N) of the liquid on a rigid tank (in the tank frame) under the base acceleration
    samples a(t) (m/s^2, from rest): impulsive plus ``n_modes`` convective modes; the impulsive
    mass takes every mode beyond them (summed to 200)."""
    masses = convective_masses(mass, radius, depth, 200)
    w = frequencies(radius, depth, n_modes, g)
    force = -(mass - masses.sum()) * np.asarray(a, float)
    force = force - masses[n_modes:].sum() * np.asarray(a, float)
    for mn, wn in zip(masses[:n_modes], w):
        force += mn * wn ** 2 * response([-1.0], [1.0, 0.0, wn ** 2], a, t)
    return force
