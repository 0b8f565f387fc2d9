"""Reference solutions of the SPH validation cases (VALIDATION.md)."""
from __future__ import annotations

import numpy as np


def poiseuille(y, t, F, nu, L, terms=200):
    """Start-up plane Poiseuille flow u(y, t) (m/s), Morris, Fox & Zhu 1997, eq. 21."""
    u = F / (2 * nu) * y * (L - y)
    for n in range(terms):
        m = 2 * n + 1
        u -= 4 * F * L**2 / (nu * np.pi**3 * m**3) * np.sin(np.pi * y * m / L) * np.exp(-m**2 * np.pi**2 * nu * t / L**2)
    return u


def couette(y, t, V0, nu, L, terms=200):
    """Start-up Couette flow u(y, t) (m/s), top plate at V0, Morris, Fox & Zhu 1997, eq. 22."""
    u = V0 * y / L
    for n in range(1, terms + 1):
        u += 2 * V0 / (n * np.pi) * (-1) ** n * np.sin(n * np.pi * y / L) * np.exp(-nu * n**2 * np.pi**2 * t / L**2)
    return u


def sloshing_period(L, depth, g=9.81, mode=1):
    """Linear sloshing period (s) of a rectangular tank: omega^2 = g k tanh(k h), k = n pi / L."""
    k = mode * np.pi / L
    return 2 * np.pi / np.sqrt(g * k * np.tanh(k * depth))


def cylinder_sloshing_period(radius, depth, g=9.81, xi=1.8412):
    """Linear first-mode sloshing period (s) of an upright circular cylindrical tank,
    omega^2 = (g xi / R) tanh(xi h / R), xi = 1.8412 the first zero of J1' (the first
    antisymmetric mode, m = 1); Abramson 1966, NASA SP-106, ch. 2; Ibrahim 2005, Liquid
    Sloshing Dynamics, ch. 2."""
    k = xi / radius
    return 2 * np.pi / np.sqrt(g * k * np.tanh(k * depth))
