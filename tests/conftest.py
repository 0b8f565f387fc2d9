"""Shared test helpers: paths, running the programs as a user would, with timeouts."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

# scripts/test runs the suite on one pytest-xdist worker per core; each worker then
# keeps to one numba thread so that workers x threads stay within the cores (set
# before any test module imports numba, which reads it once).
if os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")

ROOT = Path(__file__).resolve().parent.parent
CASES = ROOT / "cases"
SHARED = ROOT.parent / "shared"


def run_command(args: list[str], timeout: float = 300, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    """Run a command with a timeout (a hang fails the test instead of blocking CI)."""
    env = dict(os.environ)
    env.setdefault("NUMBA_THREADING_LAYER", "omp")
    try:
        return subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired as err:
        pytest.fail(f"{' '.join(map(str, args))} did not finish within {timeout} s\n"
                    f"stdout: {err.stdout}\nstderr: {err.stderr}")


def run_case(case: Path | str, out: Path, *options: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """scripts/run's entry point in this interpreter (the venv scripts/test already uses)."""
    return run_command([sys.executable, "-m", "scene.launcher", str(case), "--out", str(out), *options],
                       timeout=timeout)


def assert_same_histories(run_a: Path, run_b: Path, names, rel: float = 1e-9, prefix: bool = False) -> None:
    """The ``timeseries.h5`` datasets ``names`` of two runs agree to ``rel`` of their range (printed);
    with ``prefix`` the shorter run's samples against the same first samples of the longer one."""
    import h5py
    import numpy as np

    with h5py.File(run_a / "timeseries.h5") as one, h5py.File(run_b / "timeseries.h5") as two:
        for name in names:
            a, b = one[name][()], two[name][()]
            if prefix:
                n = min(len(a), len(b))
                assert n > 1, name
                a, b = a[:n], b[:n]
            assert a.shape == b.shape, name
            scale = max(np.abs(a).max(), 1e-300)
            print(f"{name}: max |1 rank - 2 ranks| = {np.abs(a - b).max():.3g} of {scale:.3g}")
            assert np.abs(a - b).max() <= rel * scale, name


@pytest.fixture
def cases_dir() -> Path:
    return CASES
