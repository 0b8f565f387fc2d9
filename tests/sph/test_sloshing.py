"""Free sloshing in a rectangular tank: first-mode period within 2 % of linear theory
(VALIDATION.md). Particle walls; one cycle of base acceleration, then free motion;
period from the zero crossings of the water height next to the left wall (the gauge
interpolates the level between its dp/4 steps). Wendland C2, h = 1.5 dp, L/dp = 40."""

import numpy as np

from tests.sph import analytic
from tests.sph import harness


def test_first_mode_period():
    sim = harness.simulation(harness.CASES / "sph_sloshing_rect.toml")
    ts, eta = [], []
    gauge = dict(sim.probes)["eta_left"]

    def sample(s):
        ts.append(s.state.t)
        eta.append(gauge.sample(s.state, s.state.t))

    harness.run_until(sim, sim.case["time"]["end"], every=0.005, callback=sample)
    ts, eta = np.array(ts), np.array(eta)
    free = ts > 0.8                       # after the excitation cycle
    t, e = ts[free], eta[free] - eta[free].mean()
    up = np.nonzero((e[:-1] < 0) & (e[1:] >= 0))[0]
    cross = t[up] - e[up] * (t[up + 1] - t[up]) / (e[up + 1] - e[up])
    period = np.mean(np.diff(cross))
    ref = analytic.sloshing_period(0.2, 0.1)
    print(f"sloshing: T = {period:.4f} s vs {ref:.4f} s ({(period / ref - 1) * 100:+.2f} %), "
          f"{len(cross)} crossings, {sim.state.fluid.count} particles")
    assert len(cross) >= 3
    assert abs(period / ref - 1) < 0.02
