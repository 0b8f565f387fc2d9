"""The energy guard of the staggered coupling (coupling/stability.py) on energy histories with a known answer.

One interface vertex under a constant 1 N load moved 1 mm: the fluid's mean load can supply
S = 1e-3 J, and the structure's energy E is given.  The test of the module doc, window 20 steps,
growth 1.5, ceiling 5, trend 5 windows:

- E growing x2 per window beyond 5 S: stops at the first step after the first window that sees it;
- E growing x1.15 per window (the panel at twice its coupling limit, measured): x1.15 per window
  never reaches x1.5 in one, but x2.0 over five steady windows: stops once five windows are in;
- E oscillating +-10 % about 10 S for 2 000 steps, or growing x1.15 per window below the ceiling:
  never stops.
"""
import math

import numpy as np
import pytest

from coupling.stability import EnergyGuard, UnstableCoupling

CASE = {"fluid": {}, "coupling": {"stability": {"guard": "energy", "window": 20, "growth": 1.5, "ceiling": 5.0,
                                               "trend": 5}}}
FORCE = np.array([[0.0, 0.0, -1.0]])
DISPLACEMENT = np.array([[0.0, 0.0, -1e-3]])   # supply 1e-3 J


def _run(energy_of, steps):
    """The step at which the guard stops the run (None: it never does)."""
    guard = EnergyGuard(CASE)
    for n in range(steps):
        try:
            guard.check(n, 1e-3 * n, FORCE, DISPLACEMENT, energy_of(n))
        except UnstableCoupling as err:
            assert "interface energy grows" in str(err) and "coupling.dt" in str(err)
            return n
    return None


def test_fast_growth_stops_after_the_first_window():
    assert _run(lambda n: 0.01 * 2.0 ** (n / 20), 400) == 20


def test_slow_steady_growth_stops_after_five_windows():
    # before the trend test, this history ran on for ever (x1.15 < x1.5 in every window)
    assert _run(lambda n: 0.01 * 1.15 ** (n / 20), 2000) == 100


@pytest.mark.parametrize("energy_of", [
    lambda n: 0.01 * (1.0 + 0.1 * math.sin(2 * math.pi * n / 37)),   # above the ceiling, not growing
    lambda n: 1e-4 * min(1.15 ** (n / 20), 40.0),                     # growing, but within the supply's ceiling
], ids=["oscillating", "below-ceiling"])
def test_bounded_or_supplied_energy_runs_on(energy_of):
    assert _run(energy_of, 2000) is None
