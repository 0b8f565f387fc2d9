"""Benchmark: a loop that branches on the kernel code against one that calls the kernel directly.

    NUMBA_NUM_THREADS=1 python scripts/bench_kernel_choice.py

The SPH kernels take the kernel as an integer code (``shape_fac(code, q)``) so that one compiled
loop serves every kernel; this prints what the branch costs: the best of 15 interleaved timings
of each loop over 2e6 distances, and their ratio (about 1.0 means the choice costs nothing).
A timing, so a benchmark and not a test (the machine is shared).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from numba import njit

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from particle_code.sph.kernels import KERNELS, shape_fac, wc2_fac3  # noqa: E402


@njit(cache=True)
def loop_code(code, r, h):
    s = 0.0
    inv = 1.0 / h
    for i in range(r.size):
        s += shape_fac(code, r[i] * inv)
    return s


@njit(cache=True)
def loop_direct(r, h):
    s = 0.0
    for i in range(r.size):
        s += wc2_fac3(r[i], h)
    return s


def main() -> int:
    r = np.random.default_rng(1).random(2_000_000) * 2.0
    code = KERNELS["wendland_c2"].code
    loop_code(code, r, 1.0), loop_direct(r, 1.0)
    best = {"by code": np.inf, "direct": np.inf}
    for _ in range(15):
        for name, f in (("by code", lambda: loop_code(code, r, 1.0)), ("direct", lambda: loop_direct(r, 1.0))):
            t = time.perf_counter()
            f()
            best[name] = min(best[name], time.perf_counter() - t)
    print("| loop | best of 15 (ms) |\n|---|---|")
    for name, t in best.items():
        print(f"| {name} | {t * 1e3:.2f} |")
    print(f"ratio by code / direct: {best['by code'] / best['direct']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
