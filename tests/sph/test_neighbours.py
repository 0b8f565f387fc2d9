"""Pair lists against brute force, with and without a periodic axis."""
import numpy as np
import pytest

from particle_code.neighbours import CellList, PairList, make_grid


def brute(xd, xs, cut, per, same):
    d = xd[:, None, :] - xs[None, :, :]
    for k, p in enumerate(per):
        if p > 0:
            d[..., k] -= p * np.rint(d[..., k] / p)
    r = np.sqrt((d ** 2).sum(-1))
    m = r < cut
    if same:
        np.fill_diagonal(m, False)
    return [set(np.nonzero(row)[0]) for row in m]


@pytest.mark.parametrize("dim,periodic", [(2, False), (3, False), (2, True), (3, True)])
def test_pairs_match_brute_force(dim, periodic):
    rng = np.random.default_rng(dim)
    xf = rng.random((400, dim))
    xb = rng.random((100, dim)) * 1.2 - 0.1
    per = np.zeros(dim)
    if periodic:
        per[0] = 1.0
        xb[:, 0] %= 1.0
    cut = 0.13
    grid = make_grid([xf, xb], cut, np.zeros(dim), per if periodic else None)
    cf, cb = CellList(xf, grid), CellList(xb, grid)
    for xd, cd, xs, cs, same in ((xf, cf, xf, cf, True), (xf, cf, xb, cb, False), (xb, cb, xf, cf, False)):
        pl = PairList(xd, cd, xs, cs, cut, same)
        ref = brute(xd, xs, cut, per, same)
        for i in range(len(xd)):
            assert set(pl.pairs[pl.start[i]:pl.start[i + 1]].tolist()) == ref[i]


@pytest.mark.parametrize("dim", [2, 3])
def test_one_search_build_equals_count_and_fill(dim):
    """Built in one search from the last list's offsets, the list is the count-then-fill list, entry for
    entry; when the points have crowded into a chunk beyond its room, it falls back to count and fill."""
    rng = np.random.default_rng(7)
    x = rng.random((5000, dim))
    cut = 0.05 if dim == 3 else 0.02
    grid = make_grid([x], cut)
    cells = CellList(x, grid)
    two = PairList(x, cells, x, cells, cut, True)
    one = PairList(x, cells, x, cells, cut, True, previous_start=two.start)
    assert (two.searches, one.searches) == (2, 1)
    assert np.array_equal(one.start, two.start) and np.array_equal(one.pairs, two.pairs)
    crowded = x.copy()
    crowded[:2048] = 0.5 + 0.05 * (x[:2048] - 0.5)     # the first chunk's points squeezed together
    cc = CellList(crowded, make_grid([crowded], cut))
    fallback = PairList(crowded, cc, crowded, cc, cut, True, previous_start=two.start)
    ref = PairList(crowded, cc, crowded, cc, cut, True)
    assert fallback.searches == 2
    assert np.array_equal(fallback.start, ref.start) and np.array_equal(fallback.pairs, ref.pairs)


def test_verlet_skin_changes_nothing():
    """Pair lists with a Verlet skin (rebuilt when particles moved skin/2) give the same flow as
    lists rebuilt every step: pairs in the skin have exactly zero weight."""
    from scipy.spatial import cKDTree

    from tests.sph import harness

    runs = []
    for skin in (0.0, 0.01):
        sim = harness.simulation(harness.CASES / "dam_break_2d.toml", [f"effects.fluid_neighbours.skin={skin}"])
        for _ in range(300):
            sim.advance(5e-5)
        runs.append((sim.state.fluid["position"].copy(), sim.state.fluid["velocity"].copy(), sim.state.sph.builds))
    (x0, v0, b0), (x1, v1, b1) = runs
    d, j = cKDTree(x1).query(x0)
    print(f"builds {b0} (no skin) vs {b1} (skin 0.01); position mismatch {d.max():.1e} m, "
          f"velocity {np.abs(v1[j] - v0).max():.1e} m/s")
    assert 1 < b1 < b0 / 2  # the rebuild path ran, and less often than every step
    assert d.max() < 1e-9 and np.abs(v1[j] - v0).max() < 1e-7
