"""Faults end the whole coupled job quickly with a clear message, never a hang.

Each test launches a real two-program mpiexec job (1 + 1 ranks) with a timeout.
"""
from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.conftest import CASES, ROOT, run_case

CASE = CASES / "coupled_tank_prescribed_load.toml"
pytestmark = pytest.mark.mpi
LIMIT = 30.0  # s: every rank must be gone this long after the fault


def _run_with_fault(tmp_path, spec, *options):
    env_before = os.environ.get("SLAMSIM_INJECT_FAULT")
    os.environ["SLAMSIM_INJECT_FAULT"] = spec
    try:
        start = time.monotonic()
        proc = run_case(CASE, tmp_path / "out", *options, timeout=120)
        return proc, time.monotonic() - start
    finally:
        if env_before is None:
            del os.environ["SLAMSIM_INJECT_FAULT"]
        else:
            os.environ["SLAMSIM_INJECT_FAULT"] = env_before


@pytest.mark.parametrize("spec,side,cause", [
    ("fem:exception:3", "fem", "fault injected on purpose"),
    ("particle:exception:3", "particle", "fault injected on purpose"),
    ("fem:nan:2", "fem", "non-finite"),
    ("particle:nan:2", "particle", "non-finite"),
])
def test_fault_ends_job_with_message(tmp_path, spec, side, cause):
    proc, _ = _run_with_fault(tmp_path, spec)
    assert proc.returncode == 1, proc.stderr[-2000:]
    assert f"{side} side" in proc.stderr and cause in proc.stderr
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["status"] == "failed"
    assert cause in summary["error"] and side in summary["error"]


def test_impossible_value_mid_run_ends_job_with_message(tmp_path):
    """A fluid particle's density set negative at coupling step 5 (the run itself is sound): the
    particle program's own check finds it within its check interval and ends the job, naming the
    side, the value, the step and the time."""
    env_before = os.environ.get("SLAMSIM_INJECT_FAULT")
    os.environ["SLAMSIM_INJECT_FAULT"] = "particle:density:5"
    try:
        start = time.monotonic()
        proc = run_case(CASES / "fsi_water_box_panel.toml", tmp_path / "out", "--set", "time.end=0.05",
                        timeout=300)
    finally:
        if env_before is None:
            del os.environ["SLAMSIM_INJECT_FAULT"]
        else:
            os.environ["SLAMSIM_INJECT_FAULT"] = env_before
    assert proc.returncode == 1, proc.stderr[-2000:]
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    error = summary["particle"]["error"]
    print(error, f"({time.monotonic() - start:.1f} s)")
    # found at the next check (every 20 particle steps); continuity has moved the value on by then
    assert re.match(r"particle side: SimulationFailed: 1 fluid particles have a density that is not positive "
                    r"\(e\.g\. -[0-9.]+ kg/m\^3\) at step \d+, t = [0-9.e-]+ s", error), error
    assert error in proc.stderr
    assert "fem side" in summary["fem"]["error"]  # the partner ended too, saying why


def test_handshake_mismatch_is_refused_on_both_sides(tmp_path):
    other = tmp_path / "other.toml"
    other.write_text(CASE.read_text().replace("dt = 1e-3", "dt = 2e-3"))
    out = tmp_path / "out"
    mpiexec = os.path.join(os.path.dirname(sys.executable), "mpiexec")
    line = [mpiexec, "-n", "1", sys.executable, "-m", "mpi4py", "-m", "particle_code", str(CASE), "--out", str(out),
            ":", "-n", "1", sys.executable, "-m", "mpi4py", "-m", "fem_code", str(other), "--out", str(out)]
    proc = subprocess.run(line, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0
    assert "handshake mismatch" in proc.stderr
    assert "dt" in proc.stderr and "coupling_hash" in proc.stderr


@pytest.mark.parametrize("victim", ["fem_code", "particle_code"])
def test_killed_rank_ends_job(tmp_path, victim):
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "scene.launcher", str(CASE), "--out", str(out),
                             "--set", "time.end=5.0", "--progress", "log"],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        # wait until the coupled loop runs (a progress line), then kill one program's rank
        deadline = time.monotonic() + 90
        for line in proc.stdout:
            if "[fem" in line and "step" in line or time.monotonic() > deadline:
                break
        time.sleep(1.5)  # a heartbeat after the first steps
        # the rank itself, not the mpiexec whose command line names it too
        pids = [pid for pid in subprocess.run(["pgrep", "-f", f"mpi4py -m {victim} .*{out}"], capture_output=True,
                                              text=True).stdout.split()
                if "mpiexec" not in Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")[0].decode()]
        assert len(pids) == 1, f"expected one {victim} rank, found {pids}"
        killed = time.monotonic()
        os.kill(int(pids[0]), signal.SIGKILL)
        rest, _ = proc.communicate(timeout=LIMIT + 30)
        assert time.monotonic() - killed < LIMIT
        assert proc.returncode != 0
        summary = json.loads((out / "summary.json").read_text())
        print(summary.get("error"), "\n---\n", rest[-1500:])
        assert summary["status"] == "failed"
        # the side that died, its pid, the cause and how far it got; the partner stopped with it
        side, other = ("fem", "particle") if victim == "fem_code" else ("particle", "fem")
        died = summary[side]["error"]
        assert f"{side} side: rank 0 (pid {pids[0]}) died (Killed (signal 9)) after step" in died, died
        assert f"stopped by mpiexec" in summary[other]["error"] and f"when the {side} program" in summary[other]["error"]
        assert died in rest  # also on stderr
    finally:
        if proc.poll() is None:
            proc.kill()
            subprocess.run(["pkill", "-9", "-f", str(out)])
