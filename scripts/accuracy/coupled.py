"""Coupled cases of the accuracy/cost study: the two programs under mpiexec, as ``scripts/run`` starts them.

=============  ==========================================  ============================================
case           methods                                     error (target), resolution
=============  ==========================================  ============================================
coupled_panel  staggered (explicit) coupling, implicit     |u_c / u_static - 1|: the panel centre's
               (IQN-ILS); dt_c = 2.5e-4 s (the case's)     deflection, time mean over the last half of
               (cases/fsi_water_box_panel.toml)            the run, against the FEM program alone under
                                                           rho0 g (z_s - z) at the same mesh (5 %);
                                                           fluid spacing dp
coupled_tank   staggered, implicit; dt_c = 1e-3 s          the same for the tank wall's mid-height
               (cases/fsi_hydrostatic_tank.toml)           point (5 %)
=============  ==========================================  ============================================

Every spacing divides the water's extent (a spacing that does not fills it short by up to one
spacing, which the case check warns about). The wall time is the launcher's whole run (both programs, start-up included: numba's cached
kernels load in a few seconds of it); the peak memory is the largest resident set of the
run's processes (``os.wait4`` on the launcher, which waits for its ranks).
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

from tests.sph.harness import CASES, load

from . import Study

G = 9.81
SETTLED = 0.5           # the last half of the run is averaged, as the tests do
METHODS = {"staggered": [], "implicit IQN-ILS": ["coupling.scheme=implicit", "coupling.acceleration=iqn-ils"]}
CASE_OF = {"coupled_panel": ("fsi_water_box_panel.toml", "panel_centre", 2),
           "coupled_tank": ("fsi_hydrostatic_tank.toml", "wall_mid", 0)}


def launch(case: Path, out: Path, sets: list[str]) -> tuple[int, float, float, str]:
    """(exit code, wall time s, peak RSS MB of the run's processes, its error message) of ``scripts/run case``."""
    line = [sys.executable, "-m", "scene.launcher", str(case), "--out", str(out), "--progress", "none"]
    for s in sets:
        line += ["--set", s]
    env = dict(os.environ, NUMBA_THREADING_LAYER=os.environ.get("NUMBA_THREADING_LAYER", "omp"))
    with open(out / "stderr.txt", "w") as err, open(out / "stdout.txt", "w") as log:
        start = time.perf_counter()
        proc = subprocess.Popen(line, cwd=Path(__file__).resolve().parents[2], env=env, stdout=log, stderr=err)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - start
    proc.returncode = os.waitstatus_to_exitcode(status)
    lines = (out / "stderr.txt").read_text().splitlines()
    said = [ln for ln in lines if ln.startswith("error:")] or lines[-3:]     # the program's own message first
    return proc.returncode, wall, usage.ru_maxrss / 1024, " ".join(said)[:600]


def static_displacement(path: Path, monitor: str, sets: list[str]) -> np.ndarray:
    """The monitor's displacement (3,) m from the FEM program alone under rho0 g (z_s - z), same mesh."""
    from fem_code.model import StructuralModel

    case = load(path, sets + ["structure.analysis=static"])
    region = case["fluid"]["regions"][0]
    surface = region["max"][2] if "max" in region else region["base_center"][2] + region["height"]
    case["structure"]["loads"] = [{"kind": "hydrostatic", "region": "wetted", "ramp": 0.0,
                                   "specific_weight": case["fluid"]["rest_density"] * G, "surface_level": surface}]
    model = StructuralModel(case)
    return model.static().reshape(-1, 3)[model.monitors[monitor]]


def coupled(name: str):
    file, monitor, axis = CASE_OF[name]

    def run(method: str, res: str) -> dict:
        path = CASES / file
        dp = float(res.split("=")[1])
        sets = [f"fluid.spacing={dp}", "output.plots=false", "structure.snapshots=false"] + METHODS[method]
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp)
            code, wall, rss, stderr = launch(path, out, sets)
            if code != 0:
                raise RuntimeError(f"exit {code}: {stderr}")
            import json

            summary = json.loads((out / "summary.json").read_text())
            with h5py.File(out / "timeseries.h5") as f:
                t = f["structure/time"][()]
                u = f[f"structure/{monitor}_displacement"][()]
        late = u[t >= t[-1] * (1 - SETTLED)].mean(axis=0)
        ref = static_displacement(path, monitor, [f"fluid.spacing={dp}"])
        fem = summary.get("fem", {}).get("structure", {})
        return {"error": float(abs(late[axis] / ref[axis] - 1)), "size": summary["particles"].get("fluid"),
                "size_kind": "particles", "dof": fem.get("dof"), "steps": summary["steps"], "wall_s": wall,
                "peak_rss_mb": rss, "displacement_m": float(late[axis]), "static_m": float(ref[axis])}
    return run


STUDIES = [
    Study("coupled_panel", "Water box on an elastic floor panel (coupled, at rest)",
          "|u_centre / u_FEM static - 1|, time mean over the last half", 0.05, list(METHODS),
          [(f"dp={dp}", dp) for dp in (0.04, 0.02, 0.016)], coupled("coupled_panel"),
          quick=["dp=0.04"]),
    Study("coupled_tank", "Water at rest in an elastic tank (coupled vertical slice)",
          "|u_wall mid / u_FEM static - 1|, time mean over the last half", 0.05, list(METHODS),
          [(f"dp={dp}", dp) for dp in (0.05, 0.03125, 0.025)], coupled("coupled_tank"),
          quick=["dp=0.05"]),
]
