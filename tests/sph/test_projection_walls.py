"""Projection ISPH with wall-weight walls (``particle_code.sph.projection``): the mirror behind the wall sheets.

VALIDATION.md, first SPH row, with triangle-patch walls: hydrostatic column, pressure L2 error over the
particles deeper than 3 dp < 1 % of rho0 g H and below the WCSPH wall-weight error at the same spacing;
max speed < 1e-3 sqrt(g H); no particle outside; the fluid's vertical load on the walls = its weight.
The WCSPH columns are ``sph_ww_hydrostatic_box.toml`` (measured L2 0.0055, run beside it in the slow
test), ``sph_ww_hydrostatic_box_3d.toml`` (0.0057) and ``sph_ww_hydrostatic_cylinder.toml`` (0.0052;
tests/sph/test_wall_weight.py).
"""
from __future__ import annotations

import numpy as np
import pytest

from scene import launcher
from tests.sph import harness
from tests.sph import wall_cases as wcs

BOX = harness.CASES / "isph_ww_hydrostatic_box.toml"
BOX_3D = harness.CASES / "isph_ww_hydrostatic_box_3d.toml"
CYLINDER = harness.CASES / "isph_ww_hydrostatic_cylinder.toml"
WCSPH_BOX = harness.CASES / "sph_ww_hydrostatic_box.toml"
G, DP = 9.81, 0.01
WCSPH_L2 = {"box": 0.0055, "box_3d": 0.0057, "cylinder": 0.0052}   # measured, tests/sph/test_wall_weight.py


def inside_box(state, width):
    x = state.fluid["position"]
    dim = x.shape[1]
    return bool(np.all((x[:, :dim - 1] > 0) & (x[:, :dim - 1] < width)) and np.all(x[:, -1] > 0))


def run_column(path, depth, overrides=()):
    """Run ``path`` to its end and one step more (that step's loads): (sim, L2, max speed, load / weight)."""
    sim = wcs.simulation(path, overrides)
    harness.run_until(sim, sim.case["time"]["end"])
    sim.advance()
    st = sim.state
    err, vmax = wcs.hydrostatic_errors(st, depth, 3 * DP)
    return sim, err, vmax, wcs.vertical_reaction(st) / (st.fluid["mass"].sum() * G)


def report(name, sim, err, vmax, load):
    solve = sim.state.pressure_solve
    print(f"ISPH wall weights {name}: {sim.state.fluid.count} particles, {sim.state.steps} steps, {solve.solves} "
          f"solves: pressure L2 {err:.2e} rho0 g H, max speed {vmax:.2e} sqrt(gH), load / weight {load:.6f}")


def test_box_at_rest():
    # measured (2 s, 800 particles, 180 steps of 11 ms, 1 solve a step): L2 1.2e-7, max speed 3.8e-6
    # sqrt(gH), load / weight 1.000000 (WCSPH: L2 0.0055, 3.4e-4 sqrt(gH), 8481 steps); the velocity
    # divergence 1.2e-7 / 3.9e-6, the density invariance 3e-8 / 3.5e-7
    sim, err, vmax, load = run_column(BOX, 0.2)
    report("2D box", sim, err, vmax, load)
    solve = sim.state.pressure_solve
    assert inside_box(sim.state, 0.4)
    assert err < 0.01 and err < WCSPH_L2["box"]
    assert vmax < 1e-3
    assert abs(load - 1.0) < 0.01
    assert solve.max_residual <= solve.tolerance


def test_box_3d_at_rest():
    # the box's vertical edges and floor corners (octants); measured (0.5 s, 1000 particles, 53 steps):
    # L2 2.9e-5, max speed 8.9e-5 sqrt(gH), load / weight 1.00002 (WCSPH: 0.0057, 4.1e-4)
    sim, err, vmax, load = run_column(BOX_3D, 0.1)
    report("3D box", sim, err, vmax, load)
    assert inside_box(sim.state, 0.1)
    assert err < 0.01 and err < WCSPH_L2["box_3d"]
    assert vmax < 1e-3
    assert abs(load - 1.0) < 0.01


@pytest.mark.parametrize("path", [BOX, BOX_3D])
def test_one_step_from_rest_is_hydrostatic(path):
    # the lattice at rest is the discrete equilibrium: one solve, the pressure hydrostatic at every
    # particle (floor corners, the free surface's corners by the side walls, included) and no motion.
    # Measured: 4e-7 (2D) and 2e-6 (3D) of rho0 g H, 2e-7 and 3e-5 sqrt(gH)
    sim = wcs.simulation(path)
    sim.advance(sim.time_step())
    f = sim.state.fluid
    H = 0.2 if f.dim == 2 else 0.1
    z = f["position"][:, -1]
    worst = np.abs(f["pressure"] - 1000.0 * G * (H - z)).max() / (1000.0 * G * H)
    speed = np.linalg.norm(f["velocity"], axis=1).max() / np.sqrt(G * H)
    print(f"{path.name}: worst pressure error {worst:.1e} rho0 g H, max speed {speed:.1e} sqrt(gH), "
          f"{sim.state.pressure_solve.solves} solves")
    assert worst < 1e-4
    assert speed < 1e-4


def test_the_walls_load_is_minus_their_force_and_wall_viscosity_is_a_predictor_force(tmp_path):
    # random velocities: dry sheets, Neumann targets, the viscous wall term; the loads on the wall
    # vertices are minus the wall forces on the liquid (mirror pressure and viscosity) to round-off
    text = BOX.read_text().replace("[effects.wall_weight]\n", "[effects.wall_weight]\n[effects.wall_viscosity]\n")
    text = text.replace("viscosity = 1e-6  ", "sound_speed = 20.0   # for the schema: wall_viscosity's artificial "
                                              "part, alpha = 0\nviscosity = 1e-6  ")
    path = tmp_path / "isph_ww_box_wall_viscosity.toml"
    path.write_text(text)
    sim = wcs.simulation(path)
    assert [e.name for e in sim.step.by_phase["forces"]][-1] == "wall_viscosity"
    f = sim.state.fluid
    rng = np.random.default_rng(3)
    f["velocity"][:] = rng.normal(0.0, 0.1, f["velocity"].shape)
    sim.advance(1e-3)
    st = sim.state
    on_fluid = st.wall_sph.force.sum(axis=(0, 1))
    on_wall = st.wall_loads.force.sum(axis=0)
    assert np.abs(on_fluid).max() > 1.0
    np.testing.assert_allclose(on_wall, -on_fluid, rtol=1e-12, atol=1e-12 * np.abs(on_fluid).max())
    assert np.isfinite(f["pressure"]).all()


def test_a_wall_does_not_pull_liquid_leaving_it():
    # the column moving off the left wall at 1.4 g dt: the Neumann condition would hold it back with a mirror
    # in tension.  Those sheets are dry, and on the wet ones the mirror past the depth where its pressure
    # reaches 0 is (the slabs): no wall force on any particle points into a wall.  Measured: 12 of 80
    # left-wall sheets push (the others dry); the smallest force along a normal 0.  (At 2.8 g dt the three
    # solves of the step leave one sheet at -0.2 N, of 38 N the largest; at 4.2 g dt, -0.10 N of 52 N.)
    sim = wcs.simulation(BOX)
    f = sim.state.fluid
    dt = sim.time_step()
    f["velocity"][:, 0] = 1.4 * 9.81 * dt
    sim.advance(dt)
    wc = sim.state.wall_sph
    normal = f["wall_normal"].reshape(f.count, 3, 2)
    k = np.arange(3)[None, :] < wc.count[:, None]
    along = (wc.force * normal).sum(axis=2)            # along each sheet's normal (into the liquid)
    left = (normal[:, :, 0] > 0.9) & k
    pushing = np.count_nonzero(np.abs(wc.force[left]).sum(axis=1))
    print(f"wall force along the normal: min {along[k].min():.2e} N, max {along[k].max():.2e} N; left-wall sheets "
          f"with a force {pushing} of {left.sum()}")
    assert 0 < pushing < left.sum()
    assert along[k].min() >= -1e-9 * along[k].max()
    assert np.isfinite(f["pressure"]).all()


def _write(tmp_path, extra):
    path = tmp_path / "case.toml"
    path.write_text(BOX.read_text() + extra)
    return path


@pytest.mark.parametrize("extra", ["\n[effects.wall_pressure]\n", "\n[effects.wall_repulsion]\n"])
def test_wall_pressure_and_repulsion_are_refused_by_name(tmp_path, capsys, extra):
    out = tmp_path / "results"
    with pytest.raises(SystemExit) as exit_info:
        launcher.main([str(_write(tmp_path, extra)), "--out", str(out)])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "effects.projection" in err and extra.strip()[9:-1] in err
    assert not out.exists()


@pytest.mark.slow
def test_box_at_rest_below_wcsph_run_beside_it():
    # all three source terms against the WCSPH wall-weight column, run here (12 s)
    wsim = wcs.simulation(WCSPH_BOX)
    harness.run_until(wsim, wsim.case["time"]["end"])
    wsim.advance()
    wcsph, _ = wcs.hydrostatic_errors(wsim.state, 0.2, 3 * DP)
    for source in ("velocity_divergence", "density_invariance", "mixed"):
        sim, err, vmax, load = run_column(BOX, 0.2, [f"effects.projection.source_term={source}"])
        report(f"2D box, {source} (WCSPH L2 {wcsph:.4f})", sim, err, vmax, load)
        assert inside_box(sim.state, 0.4)
        assert err < 0.01 and err < wcsph
        assert vmax < 1e-3
        assert abs(load - 1.0) < 0.01


@pytest.fixture(scope="module")
def cylinder():
    """The cylinder case to 0.5 s (damped start with shifting to 0.3 s, then 0.2 s undamped)."""
    sim = wcs.simulation(CYLINDER)
    harness.run_until(sim, sim.case["time"]["end"])
    sim.advance()
    st = sim.state
    depth = wcs.fill_depth(sim)
    err, vmax = wcs.hydrostatic_errors(st, depth, 3 * DP)
    load = wcs.vertical_reaction(st) / (st.fluid["mass"].sum() * G)
    report("cylinder", sim, err, vmax, load)
    return {"err": err, "vmax": vmax, "load": load, "inside": wcs.inside_cylinder(st, 0.1)}


@pytest.mark.slow
def test_cylinder_pressure_and_load(cylinder):
    # measured (3140 particles in rings, 101 steps, 0.5 s, 9 s): L2 0.0021, load / weight 0.9998, none outside
    assert cylinder["inside"]
    assert cylinder["err"] < 0.01 and cylinder["err"] < WCSPH_L2["cylinder"]
    assert abs(cylinder["load"] - 1.0) < 0.01


@pytest.mark.slow
@pytest.mark.xfail(strict=True, raises=AssertionError, reason=(
    "measured at 0.5 s (3140 particles, ring fill, dp = 0.01 m, h = 1.5 dp; damped start with shifting to "
    "0.3 s): max speed 1.8e-2 sqrt(gH), growing after the damping ends (3e-2 at 1.2 s; 5e-2 without the "
    "damped start, 4e-2 with density invariance, 2.8e-2 with shifting throughout).  The ring fill: with the "
    "exact hydrostatic pressure the symmetric gradient is off by 46 % g (rms) in the rings within dp of the "
    "axis and 4-6 % g further out, the wall ring's no worse (6 %); the lattice-filled 3D box rests at "
    "8.9e-5.  WCSPH's cylinder also misses it (4.2e-3, with alpha = 0.1 artificial viscosity); ISPH here "
    "has water's viscosity only"))
def test_cylinder_comes_to_rest(cylinder):
    assert cylinder["vmax"] < 1e-3


def test_wall_viscosity_without_its_artificial_part_needs_no_sound_speed():
    """Under the projection (no sound speed) the walls' no-slip term is water's viscosity alone; asking
    for its artificial part, which scales with c0, is refused naming the missing sound speed."""
    from scene.case import load_case
    from scene.schema import CaseError

    sim = wcs.simulation(BOX, ["effects.wall_viscosity.alpha=0.0", "fluid.viscosity=1e-6"])
    wall = next(e for e in sim.step.effects if e.name == "wall_viscosity")
    assert wall.nu(sim.state) == 1e-6
    with pytest.raises(CaseError, match=r"fluid\.sound_speed.*wall_viscosity"):
        load_case(BOX, ["effects.wall_viscosity.alpha=0.1", "fluid.viscosity=1e-6"])
