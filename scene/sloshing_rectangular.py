"""Linear sloshing in a rectangular tank of length L (along the excitation) and depth h.

Potential flow, rigid tank x in [0, L], base acceleration a(t) along +x (the liquid
feels -a(t) in the tank frame).  The modes are cos(k_n x), k_n = n pi / L, with

    omega_n^2 = g k_n tanh(k_n h)                                     (Lamb 1932, art. 257)

and the free surface eta(x, t) = sum_n b_n(t) cos(k_n x).  The free-surface conditions,
with x = L/2 + sum_n c_n cos(k_n x) (c_n = -4 / (L k_n^2) for odd n, 0 for even), give

    b_n'' + omega_n^2 b_n = -(omega_n^2 / g) c_n a(t),

so only the odd modes are forced; under a steady a the surface tilts to b = -c a / g,
eta(0) = sum 4 a / (g L k_n^2) = a L / (2 g).  The wall elevations are eta(0) = sum b_n
and eta(L) = -sum b_n.
"""
from __future__ import annotations

import math

import numpy as np

from .sloshing import response

G = 9.81  # m/s^2


def frequencies(length: float, depth: float, n_modes: int = 1, g: float = G) -> np.ndarray:
    """omega_n (rad/s) of the first ``n_modes`` odd (forced) modes n = 1, 3, 5, ..."""
    k = np.pi * (2 * np.arange(n_modes) + 1) / length
    return np.sqrt(g * k * np.tanh(k * depth))


def first_period(length: float, depth: float, g: float = G) -> float:
    return float(2 * math.pi / frequencies(length, depth, 1, g)[0])


def wall_elevation(t: np.ndarray, a: np.ndarray, length: float, depth: float, n_modes: int = 5,
                   g: float = G) -> np.ndarray:
    """eta(0, t) (m) at the wall x = 0, the one the liquid climbs while the base accelerates
    towards +x, for base acceleration samples a(t) (m/s^2), from rest; eta(L, t) is its negative."""
    out = np.zeros_like(np.asarray(t, dtype=float))
    for n, w in zip(2 * np.arange(n_modes) + 1, frequencies(length, depth, n_modes, g)):
        k = n * np.pi / length
        out += response([4 * w * w / (g * length * k * k)], [1.0, 0.0, w * w], a, t)
    return out
