"""A kernel gives the same bits whether numba compiles it in this process or loads it from its cache.

The hard cases' "same result twice" and a restart's "bit for bit" compare runs that found the
same cache.  A run that compiles its kernels (an empty ``NUMBA_CACHE_DIR``) and one that loads
them are a different matter.  Measured 2026-12-21 on this machine (icelake-server) with numba's
native target: the free surface's position divergence of the ISPH dam break's first step differed
by 4.4e-16 (1-2 ulp) between the two, and the dam break's chaos grew that to one particle splashed
over the wall in one run and none in the other; with the host's name and features given
explicitly, and with FMA off, still so: the cached object code was not the code the process had
JIT-compiled.  With ``NUMBA_CPU_NAME=generic`` the two agree to the bit, and the SPH step ran
2.0-2.3x faster here, so ``scripts/_venv.sh`` sets it (``NUMBA_CPU_NAME=host`` restores the
native target, and this test fails there).  Slow: two cold compilations (about a minute).
"""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from tests.conftest import ROOT

SCRIPT = """
import sys, numpy as np
from tests.sph import harness
from particle_code.sph.free_surface import surface_sums
sim = harness.simulation(harness.CASES / "isph_dam_break_2d.toml", ["fluid.spacing=0.01"])
[e for e in sim.step.effects if e.name == "fluid_neighbours"][0].run(sim.state, 0.0, 0.0)
c, d = surface_sums(sim.state)
np.savez(sys.argv[1], kernel_sum=c, position_divergence=d)
"""


def surface_sums_in_a_new_process(cache, out):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), NUMBA_NUM_THREADS="1")
    proc = subprocess.run([sys.executable, "-c", SCRIPT, str(out)], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return np.load(out)


@pytest.mark.slow
def test_compiled_and_cached_kernels_give_the_same_bits(tmp_path):
    cold = surface_sums_in_a_new_process(tmp_path / "cache", tmp_path / "cold.npz")
    warm = surface_sums_in_a_new_process(tmp_path / "cache", tmp_path / "warm.npz")
    for name in cold.files:
        print(name, float(np.abs(cold[name] - warm[name]).max()))
        assert np.array_equal(cold[name], warm[name]), name
