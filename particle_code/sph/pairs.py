"""Small helpers of the SPH pair laws and passes (no effects here)."""
from __future__ import annotations

import numba
from numba import njit


@njit(cache=True, inline="always", fastmath=True)
def relative(v, i, vs, j):
    """v_i - v_j as three scalars.  In 2D the third repeats the second: every pair law multiplies it
    by dz = 0 or returns it as the z component, which a 2D pass drops.  Why not 0: a branch on the
    dimension kept the pair loops from vectorising (a continuity pass took 62 instead of 30 ms
    for 8.3e6 pairs on one thread)."""
    k = v.shape[1] - 1
    return v[i, 0] - vs[j, 0], v[i, 1] - vs[j, 1], v[i, k] - vs[j, k]


def kernel_args(fl):
    """(code, w_scale, fac_scale, 1/h) of the run's kernel, the kernel arguments of every cached pair loop."""
    ws, fs = fl.kernel.scales(fl.dim, fl.h)
    return fl.kernel.code, ws, fs, 1.0 / fl.h



# An SPH-only run smaller than this many fluid particles runs on one thread.
# Why: a parallel launch cost 10 us to 6 ms on the shared 2-core machine (measured
# with the 1800-particle dam break: gravity, a trivial kernel, took 6.6 ms a call with
# 2 threads, 7 us with 1), more than such a step's whole pair work, and switching the
# thread count per call made the remaining parallel launches slower still.
SERIAL_BELOW = 20_000


def choose_threads(state) -> None:
    """One thread for a small SPH-only run (see ``SERIAL_BELOW``); larger runs all of numba's threads."""
    small = state.fluid.count < SERIAL_BELOW and getattr(state, "grains", None) is None
    numba.set_num_threads(1 if small else numba.config.NUMBA_NUM_THREADS)
