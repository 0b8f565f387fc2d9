"""Hydrostatic column in a 2D box with particle walls (VALIDATION.md, first SPH row).

Targets after settling: pressure L2 error over particles deeper than 3 dp < 2 % of
rho0 g H; max speed < 1e-3 sqrt(g H); no particle outside the box.
"""

import numpy as np

from tests.sph import harness

H, W, G, RHO0, DP = 0.2, 0.4, 9.81, 1000.0, 0.01


def test_hydrostatic_column():
    sim = harness.simulation(harness.CASES / "sph_hydrostatic_box.toml")
    harness.run_until(sim, sim.case["time"]["end"])
    f = sim.state.fluid
    x, p = f["position"], f["pressure"]
    deep = x[:, 1] < H - 3 * DP
    err = np.sqrt(np.mean((p[deep] - RHO0 * G * (H - x[deep, 1])) ** 2)) / (RHO0 * G * H)
    vmax = np.linalg.norm(f["velocity"], axis=1).max() / np.sqrt(G * H)
    inside = np.all((x > 0) & (x[:, :1] < W), axis=1)
    print(f"hydrostatic: pressure L2 error {err:.4f} of rho0 g H, max speed {vmax:.2e} sqrt(gH), "
          f"{f.count} particles, t = {sim.state.t:.2f} s")
    assert inside.all()
    assert err < 0.02
    assert vmax < 1e-3
