"""The particle program alone, stopped and continued from its checkpoint, equals the uninterrupted run.

``[output] checkpoint_interval`` makes a run write ``checkpoint/particle.h5`` (every
rank's whole state: particles, neighbour and contact lists, bodies, probe sums; the
series so far; when the next sample, snapshot and checkpoint are due);
``scripts/run CASE --restart DIR`` continues from it.  A fluid (2D dam break,
particle walls) and a granular case (the drop weight on the sand bed: contact
histories, a clump) are run to the end once, and once to past the first
checkpoint and then continued: every series and the final particle state are the
same bit for bit.
"""
from __future__ import annotations

import h5py
import numpy as np
import pytest

from tests.conftest import CASES, run_case


def _datasets(path):
    out = {}
    with h5py.File(path) as f:
        f.visititems(lambda n, d: out.__setitem__(n, d[()]) if isinstance(d, h5py.Dataset) else None)
    return out


@pytest.mark.parametrize("case, sets, stop", [
    ("dam_break_2d.toml", ["fluid.spacing=0.04", "time.end=0.3", "output.checkpoint_interval=0.1"], 0.2),
    ("dem_sand_cushion_sphere.toml", ["time.end=0.012", "output.checkpoint_interval=0.006"], 0.009),
], ids=["fluid", "grains"])
def test_restarted_run_equals_uninterrupted(tmp_path, case, sets, stop):
    options = [a for s in sets for a in ("--set", s)]
    full, half, rest = tmp_path / "full", tmp_path / "half", tmp_path / "rest"
    for out, extra in ((full, []), (half, ["--set", f"time.end={stop}"]), (rest, ["--restart", str(half)])):
        proc = run_case(CASES / case, out, *options, *extra, timeout=600)
        assert proc.returncode == 0, proc.stderr[-3000:]
    with h5py.File(half / "checkpoint" / "particle.h5") as f:
        assert 0 < f.attrs["t"] < stop  # continued from the checkpoint, not from the end of the half run
    a, b = _datasets(full / "timeseries.h5"), _datasets(rest / "timeseries.h5")
    assert a.keys() == b.keys() and len(a) > 1
    for name in a:
        assert a[name].shape == b[name].shape, name
        assert np.array_equal(a[name], b[name], equal_nan=True), name
    # the final particle state too (the last snapshot of each run)
    last = {}
    for run in (full, rest):
        with h5py.File(run / "particles.h5") as f:
            kind = next(iter(f))
            steps = sorted(k for k in f[kind] if k.isdigit())
            last[run] = (steps[-1], {n: d[()] for n, d in f[kind][steps[-1]].items()})
            first = int(steps[0])
        # the continued run did not start over: its first state written is past the checkpoint's
        assert (first == 0) == (run == full), (run, first)
    assert last[full][0] == last[rest][0]  # the same step count
    for name, values in last[full][1].items():
        assert np.array_equal(values, last[rest][1][name]), name
