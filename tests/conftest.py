"""Shared test helpers: paths, running the programs as a user would, with timeouts."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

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


@pytest.fixture
def cases_dir() -> Path:
    return CASES
