"""The fluid's wall candidates (cells within the support + a skin, kept while motion stays within the skin)
give the sheets of the full search over the wall bins, to the bit.

Reference: the same queries (``walls.query.nearest_wall``, ``wall_sheets.find_sheets``) over each
particle's bin instead of its candidates, called on the same positions at every step of a run.
Both scan the same cells in the same order, so every output is asserted bit for bit equal.  The
runs make the lists go stale every way they can: a violent flow (the SPHERIC dam break at dp =
0.1 m: particles at 3 m/s, the box obstacle's convex edges, the tank's creases), the neighbour
sort permuting the fluid between listings (the rows are followed), and a moving wall (the
squeezed sphere: the wall's displacement counts against the skin).
"""
import numpy as np
import pytest

from particle_code.fields import ParticleSet
from particle_code.sph import wall_sheets as ws
from particle_code.walls.query.nearest import bin_rows
from scripts import spheric_dam_break as spheric_study
from tests.conftest import CASES
from tests.sph import harness
from tests.sph import wall_cases as wcs


def _checked_queries(monkeypatch, seen):
    """Patch the two queries of ``locate_sheets`` to run a second time over the bins and compare."""
    nearest, find = ws.nearest_wall, ws.find_sheets

    def nearest_both(x, mesh, bins, cutoff, candidates):
        got = nearest(x, mesh, bins, cutoff, candidates)
        ref = nearest(x, mesh, bins, cutoff)
        for a, b in zip(got, ref):
            assert np.array_equal(a, b)
        seen["nearest"] += 1
        seen["near_wall"] = max(seen["near_wall"], int((ref.cell >= 0).sum()))
        return got

    def find_both(x, vertices, cells, cell_normal, group, vertex_velocity, rows, list_start, list_cells, *rest):
        args, outs = rest[:8], rest[8:]
        find(x, vertices, cells, cell_normal, group, vertex_velocity, rows, list_start, list_cells, *args, *outs)
        bins = seen["sim"].state.wall_sph.bins
        ref_rows = np.empty(x.shape[0], dtype=np.int64)
        bin_rows(x, bins.lo, bins.bin_size, bins.n_bins, ref_rows)
        ref = [np.array(o, copy=True) for o in outs]
        find(x, vertices, cells, cell_normal, group, vertex_velocity, ref_rows, bins.bin_start, bins.bin_cells,
             *args, *ref)
        for a, b in zip(outs, ref):
            assert np.array_equal(a, b)
        seen["creases"] = max(seen["creases"], int((ref[-1] > 1).sum()))

    monkeypatch.setattr(ws, "nearest_wall", nearest_both)
    monkeypatch.setattr(ws, "find_sheets", find_both)


@pytest.mark.parametrize("case", ["spheric", "squeezed_sphere"])
def test_candidates_give_the_bin_search_sheets(case, monkeypatch):
    if case == "spheric":
        sets = spheric_study.overrides(0.1, 0.6) + ["output.plots=false"]
        sim, t_end = wcs.simulation(CASES / "spheric_dam_break.toml", sets), 0.6
    else:
        sets = ["fluid.spacing=0.025", "walls[0].spacing=0.025", "effects.wall_motion.walls[0].start=0.0"]
        sim, t_end = wcs.simulation(CASES / "sph_squeezed_sphere.toml", sets), 0.15
    seen = {"nearest": 0, "near_wall": 0, "creases": 0, "sim": sim}
    _checked_queries(monkeypatch, seen)
    harness.run_until(sim, t_end)
    cand = sim.state.wall_sph.candidates
    sorts = sim.state.sph.builds
    print(f"{case}: {seen['nearest']} steps, {sorts} neighbour sorts, {cand.builds} candidate listings, "
          f"{cand.lists.per_sphere:.1f} cells per particle, up to {seen['near_wall']} particles near a wall, "
          f"{seen['creases']} with two or more sheets")
    assert seen["nearest"] > 100 and seen["near_wall"] > 50
    # the dam break's tank has creases; the sphere is one smooth face group, whose far side is no
    # second sheet (walls.geometry.face_groups)
    assert seen["creases"] > 10 if case == "spheric" else seen["creases"] == 0
    # the lists outlived neighbour sorts (rows followed) and were made anew as motion used up the skin
    assert 3 <= cand.builds < sorts


def test_followed_rows_survive_reordering_and_removal():
    p = ParticleSet("fluid", 6, 2)
    p.set("position", np.arange(12.0).reshape(6, 2))
    p.follow_rows("probe")
    p.permute(np.array([5, 3, 1, 0, 2, 4]))
    p.permute(np.array([0, 2, 3, 5]))           # particles removed: keep four rows
    assert np.array_equal(p.origins["probe"], [5, 1, 0, 4])
    assert np.array_equal(p["position"][:, 0] / 2, p.origins["probe"])
