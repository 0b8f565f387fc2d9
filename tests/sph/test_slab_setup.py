"""Each particle rank builds only its own slab of the initial fluid (decomposition.SlabDecomposition.plan, owns;
sph.setup.create_fluid with keep).

No MPI needed: planning sends no message (every rank streams the same lattice), so the ranks of a
3-rank split are played one after the other with a stand-in communicator.  Asserted, on a 2D box, a
2D circle, a 3D cylinder of rings and a sphere: the layer-at-a-time lattice is the whole-region lattice in the
same order (ids are indices of the one-rank fluid); the ranks' parts are disjoint, cover the whole
fluid, and each particle has the whole fluid's position, velocity and (hydrostatic) density; the
counts differ by at most one lattice layer; every part lies in its slab.
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from particle_code.decomposition import PARTICLE_ID, SlabDecomposition
from particle_code.sph.constants import fluid_constants
from particle_code.sph.setup import create_fluid, lattice, lattice_chunks, region_points
from scene.case import load_case
from tests.conftest import CASES

RANKS = 3


def split_among(case, ranks):
    fl = fluid_constants(case)
    whole = create_fluid(case, fl)
    parts, splits = [], []
    for rank in range(ranks):
        split = SlabDecomposition(SimpleNamespace(rank=rank, size=ranks), case, fl)
        split.plan(lambda: (pts for _, pts in lattice_chunks(case, fl)))
        parts.append(create_fluid(case, fl, keep=split.owns))
        splits.append(split)
    return whole, parts, splits


@pytest.mark.parametrize("case_file, sets", [
    ("dam_break_2d.toml", ["fluid.spacing=0.01"]),
    ("sph_hydrostatic_cylinder.toml", []),
    ("sph_drop_2d.toml", []),
    ("sph_squeezed_sphere.toml", []),
])
def test_ranks_build_disjoint_slabs_of_the_one_rank_fluid(case_file, sets):
    case = load_case(CASES / case_file, sets)
    whole, parts, splits = split_among(case, RANKS)
    ids = np.concatenate([p[PARTICLE_ID] for p in parts])
    assert np.array_equal(np.sort(ids), np.arange(whole.count))          # disjoint and complete
    for p in parts:
        for name in ("position", "velocity", "mass", "density"):
            assert np.array_equal(p[name], whole[name][p[PARTICLE_ID]]), name
    cuts = splits[0].cuts
    assert all(np.array_equal(s.cuts, cuts) and s.axis == splits[0].axis for s in splits)
    axis = splits[0].axis
    layer = np.unique(np.round(whole["position"][:, axis], 9), return_counts=True)[1].max()
    counts = [p.count for p in parts]
    assert max(counts) - min(counts) <= layer, (counts, layer)
    for rank, p in enumerate(parts):
        c = p["position"][:, axis]
        lo, hi = (cuts[rank - 1] if rank else -np.inf), (cuts[rank] if rank < RANKS - 1 else np.inf)
        assert np.all(c >= lo) and np.all(c < hi)


def test_layers_stream_the_region_lattice_in_order():
    box = {"shape": "box", "min": [0.0, -0.1, 0.2], "max": [0.3, 0.2, 0.45]}
    assert np.array_equal(region_points(box, 3, 0.05), lattice(box["min"], box["max"], 0.05))
    c, r = np.array([0.1, 0.2]), 0.17
    pts = lattice(c - r, c + r, 0.02)
    circle = {"shape": "circle", "center": list(c), "radius": r}
    assert np.array_equal(region_points(circle, 2, 0.02), pts[np.sum((pts - c) ** 2, axis=1) <= r * r])
