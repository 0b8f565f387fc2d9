"""Poiseuille and Couette start-up flows vs Morris, Fox & Zhu 1997 (eq. 21, 22), particle-wall plates;
Poiseuille between wall-weight plates (cases/sph_poiseuille_wall_weights.toml) with the two mirror
velocities of the wall's no-slip term.

VALIDATION.md target: profile error < 1 % of u_max (plate speed for Couette).
Compared with the series solution at the same time t = 0.6 s (within 0.3 % of steady).
Resolution L/40, Morris quintic, h = dp.
"""

import numpy as np
import pytest

from tests.sph import analytic
from tests.sph import harness

L, NU, F, V0 = 1e-3, 1e-6, 1e-4, 1.25e-5


def _profile_error(which, overrides=()):
    sim = harness.simulation(harness.CASES / f"sph_{which}.toml", list(overrides))
    harness.run_until(sim, sim.case["time"]["end"])
    f = sim.state.fluid
    y, u = f["position"][:, 1], f["velocity"][:, 0]
    t = sim.state.t
    if which.startswith("poiseuille"):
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


# L / 20 (the case is L / 40): a few seconds
WALL_WEIGHT_COARSE = ("fluid.spacing=5e-5", "walls[0].spacing=5e-5")


def test_wall_weight_plates_extrapolated_mirror_holds_no_slip():
    """The wall's no-slip term against mirror fluid moving with the wall slips (the linear shear
    profile is not reproduced behind the wall: 0.6 dp per plate), the extrapolated mirror does not.
    Measured at L/20, 0.6 s: 2.0 % of u_max (bound 2.5 %) against 12.3 %; L/40 1.04 % against 6.1 %,
    L/60 0.75 % (the case file).  Particle walls, the same kernel at L/40: 0.39-0.48 %."""
    err, f = _profile_error("poiseuille_wall_weights", WALL_WEIGHT_COARSE)
    slip, _ = _profile_error("poiseuille_wall_weights",
                             WALL_WEIGHT_COARSE + ("effects.wall_viscosity.mirror_velocity=wall",))
    assert np.all((f["position"][:, 1] > 0) & (f["position"][:, 1] < L)), "a particle left the channel"
    assert err < 0.025
    assert err < slip / 4, (err, slip)
