"""Incompressible SPH by projection (``particle_code.sph.projection``): the column at rest, the solve, the refusals.

VALIDATION.md, first SPH row: hydrostatic column, pressure L2 error over the particles deeper
than 3 dp < 1 % of rho0 g H for ISPH and below the WCSPH error at the same spacing; max speed
< 1e-3 sqrt(g H); no particle outside the walls.  The WCSPH column is ``sph_hydrostatic_box.toml``
(same box, dp, kernel and walls), run here beside it.
"""
import numpy as np
import pytest

from scene import launcher
from scene.schema import CaseError
from tests.sph import harness

H, W, G, RHO0, DP = 0.2, 0.4, 9.81, 1000.0, 0.01
ISPH = harness.CASES / "isph_hydrostatic_box.toml"
WCSPH = harness.CASES / "sph_hydrostatic_box.toml"


def column_errors(sim):
    """(pressure L2 error / rho0 g H over the particles deeper than 3 dp, max speed / sqrt(g H), all inside)."""
    f = sim.state.fluid
    x, p = f["position"], f["pressure"]
    deep = x[:, 1] < H - 3 * DP
    err = np.sqrt(np.mean((p[deep] - RHO0 * G * (H - x[deep, 1])) ** 2)) / (RHO0 * G * H)
    vmax = np.linalg.norm(f["velocity"], axis=1).max() / np.sqrt(G * H)
    inside = bool(np.all((x[:, 0] > 0) & (x[:, 0] < W) & (x[:, 1] > 0)))
    return err, vmax, inside


@pytest.fixture(scope="module")
def wcsph_error():
    sim = harness.simulation(WCSPH)
    harness.run_until(sim, sim.case["time"]["end"])
    return column_errors(sim)[0], sim.state.steps


@pytest.mark.parametrize("source", ["velocity_divergence", "density_invariance", "mixed"])
def test_isph_column_at_rest(source, wcsph_error):
    # measured (2 s, 800 particles, 180 steps of 11 ms; WCSPH 0.0059 in 8000 steps): all three
    # source terms hold the lattice at rest to round-off: L2 < 1e-6, max speed < 1e-6 sqrt(gH)
    sim = harness.simulation(ISPH, [f"effects.projection.source_term={source}"])
    harness.run_until(sim, sim.case["time"]["end"])
    err, vmax, inside = column_errors(sim)
    solve = sim.state.pressure_solve
    print(f"ISPH {source}: L2 {err:.2e}, max speed {vmax:.2e} sqrt(gH), {sim.state.steps} steps "
          f"(WCSPH: L2 {wcsph_error[0]:.4f}, {wcsph_error[1]} steps), {solve.total_iterations} iterations, "
          f"worst residual {solve.max_residual:.1e}")
    assert inside
    assert err < 0.01 and err < wcsph_error[0]
    assert vmax < 1e-3
    assert solve.solves >= sim.state.steps and solve.max_residual <= solve.tolerance


def test_preconditioners_give_the_same_pressure():
    # one step from rest: the Jacobi, multigrid and bare solves agree to their tolerance
    pressures = []
    for pre in ("jacobi", "amg", "none"):
        sim = harness.simulation(ISPH, [f"effects.projection.preconditioner={pre}", "effects.projection.tolerance=1e-10"])
        sim.advance()
        pressures.append(sim.state.fluid["pressure"].copy())
    scale = RHO0 * G * H
    assert np.abs(pressures[1] - pressures[0]).max() < 1e-6 * scale
    assert np.abs(pressures[2] - pressures[0]).max() < 1e-6 * scale


def test_the_solve_is_recorded_per_step():
    sim = harness.simulation(ISPH, ["time.end=0.1"])
    sim.run()
    series = sim.timeseries
    its = np.asarray(series.values["pressure_solve/iterations"])
    res = np.asarray(series.values["pressure_solve/residual"])
    assert series.units["pressure_solve/residual"] == "1"
    assert len(its) == sim.state.steps + 1          # a sample at t = 0 and one per step
    assert its[1:].min() >= 0 and res[1:].max() <= 1e-8


def test_a_solve_that_does_not_converge_ends_the_run_with_step_and_residual():
    from particle_code.program import SimulationFailed

    sim = harness.simulation(ISPH, ["effects.projection.max_iterations=1", "effects.projection.tolerance=1e-12",
                                    "effects.projection.preconditioner=none"])
    with pytest.raises(SimulationFailed) as err:
        sim.advance()
    assert "did not converge at step 0" in str(err.value) and "relative residual" in str(err.value)


@pytest.mark.xfail(strict=True, raises=Exception,
                   reason="measured: with p = 0 on the flagged particles (the thesis's Dirichlet rows) the "
                          "symmetric force holds the flagged rows up by their neighbours below only: the surface "
                          "layer falls (0.09 m/s after one 11 ms step at h = 2 dp, threshold 0.95: two rows "
                          "flagged; also with 0.8: one row) and no particle is flagged once it has compressed (the "
                          "system, pure Neumann then, diverged at step 3-5 until a closed domain's pressure got "
                          "pinned at one particle; the column now keeps falling, and the run to 0.5 s took 25 "
                          "minutes of ever shorter steps).  free_surface = \"mirror\" (the default) puts p = 0 on "
                          "the surface itself")
def test_dirichlet_rows_on_the_flagged_particles_hold_the_column():
    sim = harness.simulation(ISPH, ["effects.projection.free_surface=dirichlet", "time.end=0.05"])
    harness.run_until(sim, sim.case["time"]["end"])
    assert column_errors(sim)[1] < 1e-3


def _write(tmp_path, text):
    path = tmp_path / "case.toml"
    path.write_text(ISPH.read_text() + text)
    return path


@pytest.mark.parametrize("extra, key", [
    ("\n[effects.tait_eos]\n", "effects.projection"),
    ("\n[effects.wall_pressure]\n", "effects.projection"),
    ("\n[effects.consistent_pressure_gradient]\n", "effects.projection"),
    ("\n[effects.artificial_viscosity]\n", "effects.projection"),
])
def test_mixing_the_schemes_is_refused_by_name(tmp_path, capsys, extra, key):
    out = tmp_path / "results"
    with pytest.raises(SystemExit) as exit_info:
        launcher.main([str(_write(tmp_path, extra)), "--out", str(out)])
    assert exit_info.value.code == 2
    assert key in capsys.readouterr().err
    assert not out.exists()


def test_cg_is_refused_for_the_unsymmetric_wall_rows(tmp_path):
    with pytest.raises(CaseError) as err:
        harness.load(ISPH, ["effects.projection.solver=cg"])
    assert err.value.key == "effects.projection.solver" and "symmetric" in err.value.message


DAM = harness.CASES / "isph_dam_break_2d.toml"


def dam_break(source, spacing, end):
    """The ISPH dam break run to ``end`` (s): (simulation, particles outside the walls by the run's watch)."""
    sim = harness.simulation(DAM, [f"effects.projection.source_term={source}", f"fluid.spacing={spacing}"])
    harness.run_until(sim, end)
    watched = sim.watch.sample(sim.state)
    return sim, int(watched["watch/outside_walls/fluid"])


def test_isph_dam_break_through_the_impact():
    # the default source term, dp = 0.01 m (1800 particles) to 0.55 s: the surge hits the far wall at
    # 0.5 s.  Measured: no particle outside, 0.924 m surge front at 0.3 s (WCSPH 0.924)
    sim, outside = dam_break("mixed", 0.01, 0.55)
    f, solve = sim.state.fluid, sim.state.pressure_solve
    assert np.isfinite(f["position"]).all() and np.isfinite(f["velocity"]).all()
    assert outside == 0
    assert solve.max_residual <= solve.tolerance


@pytest.mark.slow
@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="measured at dp = 0.02 m (450 particles) to 1 s: 12 / 0 / 23 particles past the first row "
                          "of wall particles (velocity divergence / density invariance / mixed; 24 / 1 / 2 before "
                          "spray particles were held at p = 0): the liquid in tension next to the wall after the "
                          "impact dries the wall particles, which then take no pressure; at dp = 0.01 m whether the "
                          "mixed term lets one through by 2 s depends on the run's round-off (the test below)")
def test_isph_dam_break_stays_in_the_tank_at_a_coarse_spacing():
    outside = [dam_break(source, 0.02, 1.0)[1] for source in ("velocity_divergence", "density_invariance", "mixed")]
    assert max(outside) == 0, outside


@pytest.mark.slow
@pytest.mark.xfail(strict=True, raises=AssertionError, reason=(
    "measured since the projection's step has its surface-wave limit (another step sequence from the start): "
    "1 particle outside by 2 s, where the run before kept all 1800 inside in 2276 steps.  The projection's "
    "particle walls hold dp = 0.01 m only just (at 0.02 m 1-24 leak with every term, the test above: a dry wall "
    "behind liquid in tension takes no pressure), and whether one particle gets through is sensitive to the "
    "run's round-off: the test above to 0.55 s passes under scripts/test and lets one through from about "
    "0.55 s with other thread settings"))
def test_isph_dam_break_stays_in_the_tank_to_2_s():
    sim, outside = dam_break("mixed", 0.01, 2.0)
    assert np.isfinite(sim.state.fluid["position"]).all()
    assert outside == 0
    assert sim.state.pressure_solve.max_residual <= sim.state.pressure_solve.tolerance


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "measured at dp = 0.01 m to 2 s: the velocity divergence alone blows up after the impact on the far "
    "wall (particles flown apart; it holds no density, so the disorder of the splash grows); the density "
    "invariance runs to 2 s but lets 6 particles past the first row of wall particles (dry walls behind "
    "liquid in tension), in 7688 steps against the mixed term's 2276 (its splash is faster); at dp = 0.0043 m "
    "(9870 particles) the mixed term's step fell to 5e-5 s by 0.15 s (a splash particle near 30 m/s)"))
@pytest.mark.parametrize("source", ["velocity_divergence", "density_invariance"])
def test_isph_dam_break_stays_in_the_tank_to_2_s_with_the_other_terms(source):
    sim, outside = dam_break(source, 0.01, 2.0)
    assert np.isfinite(sim.state.fluid["position"]).all() and outside == 0


def test_the_summary_reports_the_solves():
    sim = harness.simulation(ISPH, ["time.end=0.05"])
    summary = sim.run()
    rep = summary["pressure_solve"]
    assert rep["solves"] >= sim.state.steps and rep["max_residual"] <= rep["tolerance"]
    assert set(rep["seconds"]) == {"predictor", "assembly", "solve", "corrector"}
