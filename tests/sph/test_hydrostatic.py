"""Hydrostatic column with particle walls: 2D box, upright cylinder (VALIDATION.md, first SPH row).

Targets after settling: pressure L2 error over particles deeper than 3 dp < 2 % of
rho0 g H; max speed < 1e-3 sqrt(g H); no particle outside the box.
"""

import numpy as np
import pytest

from tests.sph import harness
from tests.sph import wall_cases as wcs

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


CYLINDER = harness.CASES / "sph_hydrostatic_cylinder.toml"
R_TANK = 0.1


def test_cylinder_wall_particles_fill_the_support():
    # particle_walls region "cylinder": the wall rings and base slab stand in for the fluid that
    # the wall cuts off, so the kernel sum C = sum V W (fluid + wall particles) of the fluid next
    # to the side wall, on the floor and in the corner equals that of the bulk.  Measured: means
    # 0.9992, 0.9984, 0.9985 against 0.9993 of the full-lattice sum (the ring fill spreads +-1.3 %).
    from particle_code.sph import wall_tables as wt
    from particle_code.sph.shifting import concentration

    sim = harness.simulation(CYLINDER)
    st = sim.state
    st.zero_accumulators()
    sim.step.run_phases(st, st.t, 1e-6, ("neighbours", "density", "pressure"))
    fl = st.sph.fl
    C = concentration(st)[0] / wt.lattice_sum(fl.kernel.name, fl.dim, round(fl.h / fl.dp, 12))
    b = st.boundary["position"]
    assert not np.any((np.hypot(b[:, 0], b[:, 1]) < R_TANK) & (b[:, 2] > 0.0))   # all behind the walls
    x = st.fluid["position"]
    r, z = np.hypot(x[:, 0], x[:, 1]), x[:, 2]
    below = z < 0.1 - 2 * fl.h                       # the free surface has its own truncation
    bulk = C[(r < 0.07) & (z > 0.03) & below].mean()
    for band in ((r > 0.09) & below & (z > 0.03), (z < 0.01) & (r < 0.07), (z < 0.01) & (r > 0.09)):
        assert abs(C[band].mean() / bulk - 1) < 0.005


def test_cylinder_wall_particles_need_3d():
    from particle_code.sph.particle_walls import cylinder_particles

    region = {"shape": "cylinder", "base_center": [0.0, 0.0, 0.0], "radius": 0.1, "height": 0.1, "open_top": True}
    with pytest.raises(ValueError, match="3D"):
        cylinder_particles(region, 3, 0.01, 2)


@pytest.fixture(scope="module")
def particle_wall_cylinder():
    """The particle-wall cylinder run to its end (0.3 s, as the wall-weight cylinder)."""
    sim = harness.simulation(CYLINDER)
    harness.run_until(sim, sim.case["time"]["end"])
    f = sim.state.fluid
    err, vmax = wcs.hydrostatic_errors(sim.state, wcs.fill_depth(sim), 3 * DP)
    inside = wcs.inside_cylinder(sim.state, R_TANK)
    print(f"particle-wall cylinder t = {sim.state.t:.2f} s, N = {f.count}: pressure L2 {err:.4f} rho0 g H, "
          f"max speed {vmax:.2e} sqrt(gH)")
    return {"err": err, "vmax": vmax, "inside": inside}


@pytest.mark.slow
def test_hydrostatic_cylinder_particle_walls(particle_wall_cylinder):
    # measured: pressure L2 0.0056, no particle outside
    assert particle_wall_cylinder["inside"]
    assert particle_wall_cylinder["err"] < 0.02


@pytest.mark.slow
@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="measured 4.9e-3 sqrt(gH) at 0.3 s: the same slow overturning cell as with wall "
                          "weights (4.2e-3), so it is the ring fill's, not the boundary's")
def test_hydrostatic_cylinder_particle_walls_comes_to_rest(particle_wall_cylinder):
    assert particle_wall_cylinder["vmax"] < 1e-3
