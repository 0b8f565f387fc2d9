"""Blocks wetted by the fluid (fluid_solid/wet_blocks.py, cases/floating_block.toml).

- Action and reaction: at every step the force and torque the block receives equal minus the
  sum of the wall terms' forces on the fluid particles from the block's faces, the torque taken
  at the wall points where those forces act (about the block's centre of mass), to round-off
  (1e-12 of the force scale) while the block moves.
- The fluid lattice is not filled inside a block: the particles removed at set-up are exactly
  the lattice points inside it or closer than half a spacing to its faces.
- The watch counts a fluid particle inside a block as outside the walls, and not the block's
  own corner spheres.
- A block too small for the fluid's spacing, or wet blocks with an FEM wet surface, exit 2
  naming the key, nothing written.
- Slow (-m slow): the block of 500 kg/m^3 floats at the Archimedes draft within 3 %
  (VALIDATION.md), mean over 1.5-3 s, measured below the free surface beside it; the water keeps its
  volume within 1 % (a strict xfail: it packs closer, -4.3 % in 3 s).

  What the energy budget shows (dp = 0.025 m, 3 s, 2026-12-21): the same tank without the block
  comes to rest (fluid kinetic energy below 2.3 mJ after 1 s, potential energy constant to
  0.02 J).  With it the block never settles: it rolls to 5 deg (corners 0.135-0.157 m high at
  3 s) and turns about the vertical at 0.1-0.24 rad/s, the fluid's kinetic energy grows to 51 mJ,
  the wall repulsion does +0.88 J of work on the fluid, and fluid plus block lose 0.92 J of
  potential energy (fluid 0.63, block 0.29), which the artificial viscosity dissipates (0.91 J):
  the free surface beside the block falls 2 mm (a geometric volume loss at fixed sum m/rho)
  while the block sinks 7.5 mm below the draft of the volume's level; the first fluid layer under its bottom face
  closes from 0.9 to 0.34 dp with a pressure 0.80-0.87 of the hydrostatic one at its depth.
  With particle_shifting throughout the fluid spreads instead (potential energy +1.4 J) and the
  block rises to a draft of 0.026 m.
"""
import json

import numpy as np
import pytest

from particle_code.fluid_solid import wet_blocks as wb
from particle_code.sph.setup import region_points
from particle_code.watch import LeakError
from tests.conftest import CASES, run_case
from tests.sph import harness
from tests.sph import wall_cases as wcs

CASE = CASES / "floating_block.toml"
COARSE = ["fluid.spacing=0.04", "time.end=0.2"]


def _block_sheet_forces(state):
    """(force on the particles from the block's sheets (N, S, dim) N, their wall points (N, S, dim) m)."""
    wc, mesh = state.wall_sph, state.walls
    block = mesh.region_names.index(wb.BODY_REGION + "block")
    S = wc.cell.shape[1]
    on = (np.arange(S)[None, :] < wc.count[:, None]) & (mesh.cell_region[np.maximum(wc.cell, 0)] == block)
    corners = mesh.vertices[mesh.cells[np.maximum(wc.cell, 0)]]            # (N, S, 3, dim)
    return np.where(on[:, :, None], wc.force, 0.0), (wc.bary[:, :, :, None] * corners).sum(axis=2)


def test_block_load_is_the_reaction_of_the_wall_terms(monkeypatch):
    sim = wcs.simulation(CASE, COARSE)
    state = sim.state
    bodies = state.grains.bodies
    seen = {}
    run = wb.WetBlocks.run

    def run_and_keep(self, state, t, dt):
        # the wall points and the centre where the forces act, before the step moves the block
        seen["point"] = _block_sheet_forces(state)[1]
        seen["centre"] = bodies.position[0].copy()
        run(self, state, t, dt)

    monkeypatch.setattr(wb.WetBlocks, "run", run_and_keep)
    effect = state.grains.dem.wet_blocks
    z0, forces = bodies.position[0, 2], []
    while state.t < 0.1:
        sim.advance(sim.time_step())
        # after the whole step: every wall term has added its forces (the effect runs last)
        force, _ = _block_sheet_forces(state)
        scale = np.abs(force).sum()
        assert scale > 0
        np.testing.assert_allclose(effect.force[0], -force.sum(axis=(0, 1)), rtol=0, atol=1e-12 * scale)
        torque = np.cross(seen["point"] - seen["centre"], -force).sum(axis=(0, 1))
        np.testing.assert_allclose(effect.torque[0], torque, rtol=0, atol=1e-12 * scale * 0.3)
        forces.append(float(np.linalg.norm(effect.force[0])))
    moved = bodies.position[0, 2] - z0
    print(f"{len(forces)} steps, fluid force on the block {min(forces):.1f}-{max(forces):.1f} N, "
          f"moved {moved * 1e3:+.2f} mm")
    assert len(forces) > 50 and abs(moved) > 1e-3     # the block moved: its faces followed it


def test_fluid_is_not_filled_inside_a_block():
    sim = wcs.simulation(CASE, COARSE)
    reg = sim.case["fluid"]["regions"][0]
    lattice = region_points(reg, 3, 0.04)
    lo, hi = np.array([0.1, 0.1, 0.16]), np.array([0.3, 0.3, 0.26])
    inside = np.all((lattice > lo) & (lattice < hi), axis=1)
    gap = np.linalg.norm(np.maximum(np.maximum(lo - lattice, lattice - hi), 0.0), axis=1)
    near = inside | (gap < 0.02 - 1e-9)                 # inside or closer than dp/2 to the box
    assert near.sum() > inside.sum() > 0            # the side faces lie on lattice planes at dp 0.04
    assert sim.state.fluid.count == len(lattice) - near.sum()
    x = sim.state.fluid["position"]
    assert not np.any(np.all((x > lo) & (x < hi), axis=1))


def test_the_watch_counts_fluid_inside_a_block_not_its_members():
    sim = wcs.simulation(CASE, COARSE)
    state = sim.state
    assert sim.watch.measure(state)["watch/outside_walls/grains"] == 0     # the corner spheres are inside it
    state.fluid["position"][0] = [0.2, 0.2, 0.2]                           # the block's centre
    with pytest.raises(LeakError, match=r"1 fluid particles are outside .*one at \[0.2, 0.2, 0.2\]"):
        sim.watch.measure(state)


@pytest.mark.parametrize("sets, key, text", [
    (["fluid.spacing=0.12"], "granular.blocks[0]", "fluid spacings"),
])
def test_bad_wet_block_cases_exit_2(tmp_path, sets, key, text):
    out = tmp_path / "out"
    proc = run_case(CASE, out, *[a for s in sets for a in ("--set", s)], timeout=300)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert key in proc.stderr and text in proc.stderr
    assert not out.exists()


LEVELS = ("level_west", "level_east", "level_south", "level_north")   # the case's four gauges beside the block
TANK_AREA, BLOCK_AREA = 0.16, 0.04                                       # m^2


@pytest.fixture(scope="module")
def floating(tmp_path_factory):
    """The case as it is (dp = 0.0125 m, 3 s, ~15 min on one core): time, block bottom, gauge level (mean of
    the four), the water's volume sum m / rho."""
    import h5py

    out = tmp_path_factory.mktemp("floating")
    proc = run_case(CASE, out, "--set", "output.plots=false", timeout=3600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    with h5py.File(out / "timeseries.h5") as f:
        return {"t": f["time"][()], "bottom": f["block_position"][()][:, 2] - 0.05,
                "level": np.mean([f[k][()] for k in LEVELS], axis=0), "volume": f["water_volume"][()]}


@pytest.mark.slow
def test_block_floats_at_the_archimedes_draft(floating):
    """Draft = the free surface beside the block (four gauges half way between its faces and the tank's walls)
    minus the block's bottom, mean over 1.5-3 s (VALIDATION.md: within 3 % of rho_b / rho_w x 0.1 m).

    Measured (2026-12-22, one thread, 15 224 steps, ~14 min): 0.0511 m (+2.2 %; 0.0496 m at 1.5 s, 0.0522 m at
    3 s).  Until then the level was taken from the water's volume sum m / rho, h = (V - A_b z_b) / (A_t - A_b);
    that reads 0.0535 m (+7 %), since the water packs closer while sum m / rho stays (next test): the level
    it gives stands 2-4 mm above the gauges'.  The pressure the block floats on is that of the real surface
    (the momentum equation sees the particles where they are), so the draft is measured from it.  The
    gauges' kernel sums grow with the packing too: from the top particles (+ dp/2, snapshots every 0.25 s)
    the draft is 0.0482-0.0492 m over 1.5-3 s (-2.4 %), with no trend."""
    s = floating
    late = s["t"] > 1.5
    draft = s["level"] - s["bottom"]
    by_volume = (s["volume"] - BLOCK_AREA * s["bottom"]) / (TANK_AREA - BLOCK_AREA) - s["bottom"]
    print(f"draft below the gauges' level {draft[late].mean():.4f} m over 1.5-3 s ({draft[late].min():.4f}-"
          f"{draft[late].max():.4f}), {draft[-1]:.4f} m at 3 s; from the volume's level {by_volume[late].mean():.4f} m "
          f"(Archimedes 0.05 m)")
    assert draft[late].mean() == pytest.approx(0.05, rel=0.03)


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "measured (dp = 0.0125 m, 3 s): the gauges' surface beside the block falls from 0.1999 to 0.1972 m while "
    "the block sinks 15 mm (which alone would raise it 5 mm): the water's volume below its surface, "
    "(A_t - A_b) h + A_b z_b, loses 3.1 % (4.3 % from the top particles) while sum m / rho keeps it to 8e-5; "
    "the interior's kernel-sum density rises from 1.006 to 1.029 rho at a continuity density of 1.003 rho0: "
    "the stirred particles (the block rolls and turns about the vertical, the fluid's kinetic energy grows) "
    "pack closer than their continuity density says; without the block the tank comes to rest"))
def test_water_keeps_its_volume_beside_the_floating_block(floating):
    s = floating
    below_surface = (TANK_AREA - BLOCK_AREA) * s["level"] + BLOCK_AREA * s["bottom"]
    change = below_surface / below_surface[0] - 1
    print(f"the water's volume below its surface: {change.min():+.2%} .. {change.max():+.2%} of its start, "
          f"{change[-1]:+.2%} at 3 s; sum m / rho {s['volume'][-1] / s['volume'][0] - 1:+.1e}")
    assert np.all(np.abs(change) < 0.01)


def test_wet_blocks_with_an_fem_wet_surface_are_refused():
    from scene.case import load_case
    from scene.schema import CaseError

    case = load_case(CASE, COARSE)
    sim = wcs.simulation(CASE, COARSE)
    case["walls"] = case["walls"] + [dict(case["walls"][0], name="panel", shape="fem_interface")]
    with pytest.raises(CaseError, match="fem_interface"):
        wb.check_blocks(case, sim.state.grains.bodies)
