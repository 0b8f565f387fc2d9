"""Poiseuille and Couette start-up flows vs Morris, Fox & Zhu 1997 (eq. 21, 22), particle-wall plates.

VALIDATION.md target: profile error < 1 % of u_max (plate speed for Couette).
Compared with the series solution at the same time t = 0.6 s (within 0.3 % of steady).
Resolution L/40, Morris quintic, h = dp.
"""

import numpy as np
import pytest

from tests.sph import analytic
from tests.sph import harness

L, NU, F, V0 = 1e-3, 1e-6, 1e-4, 1.25e-5


def _profile_error(which):
    sim = harness.simulation(harness.CASES / f"sph_{which}.toml")
    harness.run_until(sim, sim.case["time"]["end"])
    f = sim.state.fluid
    y, u = f["position"][:, 1], f["velocity"][:, 0]
    t = sim.state.t
    if which == "poiseuille":
        ref, scale = analytic.poiseuille(y, t, F, NU, L), F * L * L / (8 * NU)
    else:
        ref, scale = analytic.couette(y, t, V0, NU, L), V0
    err = np.abs(u - ref).max() / scale
    print(f"{which}: max |u - u_ref| / u_max = {err:.4f} at t = {t:.3f} s, {f.count} particles")
    return err, f


@pytest.mark.parametrize("which", ["poiseuille", "couette"])
def test_profile_within_one_percent(which):
    err, f = _profile_error(which)
    assert np.all((f["position"][:, 1] > 0) & (f["position"][:, 1] < L)), "a particle left the channel"
    assert err < 0.01
