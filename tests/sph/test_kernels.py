"""Kernels: normalisation, derivatives, support, and that the kernel choice costs nothing in a loop."""
import math
import time

import numpy as np
import pytest
from numba import njit
from scipy import integrate

from particle_code.sph.kernels import KERNELS, shape_fac, shape_w, wc2_fac3


@pytest.mark.parametrize("name", list(KERNELS))
def test_normalised_and_compact(name):
    k = KERNELS[name]
    h = 0.37
    s = k.support(h)
    i2 = integrate.quad(lambda r: 2 * math.pi * r * k.w[2](r, h), 0, s, limit=200)[0]
    i3 = integrate.quad(lambda r: 4 * math.pi * r * r * k.w[3](r, h), 0, s, limit=200)[0]
    assert abs(i2 - 1) < 1e-9 and abs(i3 - 1) < 1e-9
    for d in (2, 3):
        assert k.w[d](s * 1.0001, h) == 0.0 and k.dwdr[d](s * 1.0001, h) == 0.0


@pytest.mark.parametrize("name", list(KERNELS))
def test_derivatives(name):
    k = KERNELS[name]
    h, e = 0.5, 1e-7
    for d in (2, 3):
        r = np.linspace(1e-3, k.support(h) - 1e-3, 101)
        num = np.array([(k.w[d](x + e, h) - k.w[d](x - e, h)) / (2 * e) for x in r])
        ana = np.array([k.dwdr[d](x, h) for x in r])
        fac = np.array([k.fac[d](x, h) * x for x in r])
        assert np.abs(num - ana).max() < 1e-6 * np.abs(ana).max()
        assert np.abs(fac - ana).max() < 1e-12 * np.abs(ana).max()
        assert np.isfinite(k.fac[d](0.0, h)) and k.fac[d](0.0, h) < 0


def test_morris_sigma():
    # VALIDATION.md: sigma = 7/(478 pi h^2) (2D), 1/(120 pi h^3) (3D); W(0) = sigma (243 - 6*32 + 15)
    k = KERNELS["morris_quintic"]
    assert k.w[2](0.0, 1.0) == pytest.approx(7 / (478 * math.pi) * 66)
    assert k.w[3](0.0, 1.0) == pytest.approx(1 / (120 * math.pi) * 66)


@njit(cache=True)
def _loop_code(code, r, h):
    s = 0.0
    inv = 1.0 / h
    for i in range(r.size):
        s += shape_fac(code, r[i] * inv)
    return s


@njit(cache=True)
def _loop_direct(r, h):
    s = 0.0
    for i in range(r.size):
        s += wc2_fac3(r[i], h)
    return s


def test_kernel_by_code_matches_functions():
    for name, k in KERNELS.items():
        for dim in (2, 3):
            ws, fs = k.scales(dim, 0.37)
            for r in (0.0, 0.1, 0.37, 0.6, 0.9, 1.2):
                assert ws * shape_w(k.code, r / 0.37) == pytest.approx(k.w[dim](r, 0.37), rel=1e-12, abs=1e-300)
                assert fs * shape_fac(k.code, r / 0.37) == pytest.approx(k.fac[dim](r, 0.37), rel=1e-12, abs=1e-300)


def test_kernel_choice_costs_nothing():
    """A loop branching on the kernel code runs as fast as one calling the kernel directly."""
    r = np.random.default_rng(1).random(2_000_000) * 2.0
    code = KERNELS["wendland_c2"].code
    _loop_code(code, r, 1.0), _loop_direct(r, 1.0)
    # Interleaved, best of many: the machine is shared, single timings are noise.
    best = {"code": np.inf, "direct": np.inf}
    for _ in range(15):
        for name, f in (("code", lambda: _loop_code(code, r, 1.0)), ("direct", lambda: _loop_direct(r, 1.0))):
            t = time.perf_counter()
            f()
            best[name] = min(best[name], time.perf_counter() - t)
    print("kernel by code / direct call:", best["code"] / best["direct"])
    assert best["code"] < 1.15 * best["direct"]


_FIRST_STEP = """
import time
from particle_code.program import Simulation
sim = Simulation.from_file({case!r}, ["time.end=1e-3"])
t = time.perf_counter()
sim.advance()
print(time.perf_counter() - t)
"""


@pytest.mark.parametrize("case", ["sph_hydrostatic_box.toml", "sph_poiseuille.toml"])
def test_first_step_is_cached(case):
    """A new process finds every SPH kernel in numba's cache: its first step costs well under 1 s.

    The first run warms the cache (the slow one if the cache is cold); the second is timed."""
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    code = _FIRST_STEP.format(case=str(root / "cases" / case))
    times = [float(subprocess.run([sys.executable, "-c", code], cwd=root, check=True, capture_output=True,
                                  text=True).stdout.split()[-1]) for _ in range(2)]
    print(f"{case}: first step {times[0]:.2f} s, then in a fresh process {times[1]:.2f} s")
    assert times[1] < 1.0
