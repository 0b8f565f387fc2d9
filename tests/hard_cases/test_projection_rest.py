"""The projection scheme's water at rest at a fine spacing (found by scripts/accuracy_cost.py).

``cases/isph_ww_hydrostatic_box.toml`` (2D box, H = 0.2 m, wall weights, mixed source term) at
dp = 0.005 m, run at the case's ``time.cfl = 0.25``: the step is the force limit
0.25 sqrt(h / g) = 7.98e-3 s (the fluid at rest has no CFL limit), and by 0.2 s the column has
blown up (max speed 1.38 sqrt(gH), pressure L2 0.34 rho0 g H; at the run's end, 2 s, 0.49 sqrt(gH)
and 5.07).  At dp = 0.04, 0.02, 0.01 m the same case ends with L2 4e-9 .. 7e-7 and at dp = 0.005 m
with time.cfl = 0.1 (dt 3.19e-3 s) it stays at rest (max speed 2.2e-7 sqrt(gH) at 1 s).  The
threshold fits a step limit the projection lacks, the surface gravity wave's CFL h / sqrt(g H)
(7.1e-3 s here; 1.43e-2 s at dp = 0.01 m, where the step 1.13e-2 s is stable): the step
cfl sqrt(h / g) exceeds it once h < cfl^2 H (h = 2 dp < 0.0125 m here), so the finer the spacing,
the sooner a column at rest breaks.  The projection's step now has that limit
(``projection.surface_wave_step``): asserted here, the column at dp = 0.005 m and cfl 0.25 stays
at rest, its step the surface wave's 0.25 h / sqrt(g D).
"""
import math

from tests.sph import harness, wall_cases

H = 0.2


def test_projection_box_at_rest_at_a_fine_spacing():
    dp = 0.005
    sim = harness.simulation(harness.CASES / "isph_ww_hydrostatic_box.toml",
                             [f"fluid.spacing={dp}", f"walls[0].spacing={dp}", "time.end=0.25"])
    harness.run_until(sim, 0.25)
    err, vmax = wall_cases.hydrostatic_errors(sim.state, H, 3 * dp)
    print(f"dp {dp}: {sim.state.steps} steps to {sim.state.t:.3f} s, pressure L2 {err:.3g}, max speed "
          f"{vmax:.3g} sqrt(gH)")
    fl = sim.state.sph.fl
    wave = 0.25 * fl.h / math.sqrt(9.81 * H)
    assert abs(sim.time_step() / wave - 1) < 0.05, (sim.time_step(), wave)   # the step the surface wave sets
    assert err < 0.01 and vmax < 1e-3 and math.isfinite(err)
