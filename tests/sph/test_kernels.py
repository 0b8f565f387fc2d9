"""Kernels: normalisation, derivatives, support, and that a new process compiles none of them."""
import math

import numpy as np
import pytest
from scipy import integrate

from particle_code.sph.kernels import KERNELS, shape_fac, shape_w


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


def test_kernel_by_code_matches_functions():
    for name, k in KERNELS.items():
        for dim in (2, 3):
            ws, fs = k.scales(dim, 0.37)
            for r in (0.0, 0.1, 0.37, 0.6, 0.9, 1.2):
                assert ws * shape_w(k.code, r / 0.37) == pytest.approx(k.w[dim](r, 0.37), rel=1e-12, abs=1e-300)
                assert fs * shape_fac(k.code, r / 0.37) == pytest.approx(k.fac[dim](r, 0.37), rel=1e-12, abs=1e-300)


_FIRST_STEP = """
import numba.core.registry
from particle_code.program import Simulation
sim = Simulation.from_file({case!r}, ["time.end=1e-3"])
sim.advance()
hits = misses = 0
import sys
for module in [m for name, m in sys.modules.items() if name.startswith(("particle_code", "scene"))]:
    for f in vars(module).values():
        if isinstance(f, numba.core.registry.CPUDispatcher) and f.signatures:
            stats = f.stats
            hits += sum(stats.cache_hits.values())
            misses += sum(stats.cache_misses.values())
print(hits, misses)
"""


@pytest.mark.parametrize("case", ["sph_hydrostatic_box.toml", "sph_poiseuille.toml", "dem_block_incline.toml",
                                  "dem_sand_cushion.toml"])
def test_first_step_is_cached(case):
    """A new process finds every kernel its first step runs in numba's cache (the SPH pair engine's
    generated passes, the DEM drivers with their law by code): numba's own statistics count no
    cache miss (a compilation) in it.  The first process warms the cache (it compiles if the
    cache is cold); the second is counted."""
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    code = _FIRST_STEP.format(case=str(root / "cases" / case))
    runs = [subprocess.run([sys.executable, "-c", code], cwd=root, check=True, capture_output=True,
                           text=True).stdout.split()[-2:] for _ in range(2)]
    hits, misses = (int(v) for v in runs[1])
    print(f"{case}: second process: {hits} kernels loaded from the cache, {misses} compiled")
    assert hits > 0 and misses == 0
