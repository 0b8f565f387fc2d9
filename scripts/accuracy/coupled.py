"""Coupled cases of the accuracy/cost study: the two programs under mpiexec, as ``scripts/run`` starts them.

=================  ======================================  ============================================
case               methods                                 error (target), resolution
=================  ======================================  ============================================
coupled_panel      staggered (explicit) and implicit       |u_c / u_static - 1|: the panel centre's
                   (IQN-ILS) coupling at the case's        deflection, time mean over the last half of
                   dt_c = 2.5e-4 s, staggered at 2 and 4   the run, against the FEM program alone under
                   dt_c (the added-mass ratio lam =        rho0 g (z_s - z) at the same mesh (5 %);
                   rho_f c0^2 dt_c^2 / (d rho_s t) 0.004,  fluid spacing dp
                   0.016, 0.065: the limit is ~0.015 to
                   0.03), implicit at 4 dt_c
                   (cases/fsi_water_box_panel.toml)
coupled_tank       staggered, implicit; dt_c = 1e-3 s      the same for the tank wall's mid-height
                   (cases/fsi_hydrostatic_tank.toml)       point (5 %)
roof_tank_linear   the elastic tank, staggered at the      the linear response at 10 gal: |envelope /
                   case's dt_c = 8e-4 s, and implicit at   modal solution - 1| of the gauge difference
                   2 dt_c (lam 0.0082, 0.033; at R/10      eta_east - eta_west in the second excitation
                   only); the rigid tank (the particle     period (``scene.sloshing.gauge_response``,
                   program alone)                          3 modes; 10 %); dp = R/5, R/10, R/15 (the
                   (cases/roof_impact_tank.toml)           spacings that divide both R and the fill)
=================  ======================================  ============================================

Every spacing divides the water's extent (a spacing that does not fills it short by up to one
spacing, which the case check warns about). The wall time is the launcher's whole run (both programs, start-up included: numba's cached
kernels load in a few seconds of it); the peak memory is the largest resident set of the
run's processes (``os.wait4`` on the launcher, which waits for its ranks).  A run the energy
guard stops (``coupling/stability.py``: the staggered scheme beyond its limit) is a failed row
with the program's message.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

from scene import sloshing
from tests.sph.harness import CASES, load

from . import Study

G = 9.81
SETTLED = 0.5           # the last half of the run is averaged, as the tests do
IMPLICIT = ["coupling.scheme=implicit", "coupling.acceleration=iqn-ils"]
PANEL_DT_C = 2.5e-4     # s, cases/fsi_water_box_panel.toml
METHODS = {"staggered": [], "implicit IQN-ILS": IMPLICIT}
PANEL_METHODS = {**METHODS, "staggered, 2 dt_c": [f"coupling.dt={2 * PANEL_DT_C}"],
                 "staggered, 4 dt_c": [f"coupling.dt={4 * PANEL_DT_C}"],
                 "implicit IQN-ILS, 4 dt_c": IMPLICIT + [f"coupling.dt={4 * PANEL_DT_C}"]}
CASE_OF = {"coupled_panel": ("fsi_water_box_panel.toml", "panel_centre", 2, PANEL_METHODS),
           "coupled_tank": ("fsi_hydrostatic_tank.toml", "wall_mid", 0, METHODS)}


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


def launched(case: Path, out: Path, sets: list[str]) -> dict:
    """The cost columns of a study row (particles, DOF, steps, wall time s, peak RSS MB) of a run that
    must end ok (else RuntimeError with its message)."""
    code, wall, rss, said = launch(case, out, sets)
    if code != 0:
        raise RuntimeError(f"exit {code}: {said}")
    summary = json.loads((out / "summary.json").read_text())
    return {"size": summary["particles"].get("fluid"), "size_kind": "particles",
            "dof": summary.get("fem", {}).get("structure", {}).get("dof"), "steps": summary["steps"],
            "wall_s": wall, "peak_rss_mb": rss}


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
    file, monitor, axis, methods = CASE_OF[name]

    def run(method: str, res: str) -> dict:
        path = CASES / file
        dp = float(res.split("=")[1])
        sets = [f"fluid.spacing={dp}", "output.plots=false", "structure.snapshots=false"] + methods[method]
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp)
            cost = launched(path, out, sets)
            with h5py.File(out / "timeseries.h5") as f:
                t = f["structure/time"][()]
                u = f[f"structure/{monitor}_displacement"][()]
        late = u[t >= t[-1] * (1 - SETTLED)].mean(axis=0)
        ref = static_displacement(path, monitor, [f"fluid.spacing={dp}"])
        return {"error": float(abs(late[axis] / ref[axis] - 1)), **cost, "displacement_m": float(late[axis]),
                "static_m": float(ref[axis])}
    return run


# -- the roof-impact tank's linear response ----------------------------------------------------
ROOF_CASE = CASES / "roof_impact_tank.toml"
ROOF_RADIUS, ROOF_FILL, GAUGE_R = 0.5, 0.8, 0.45      # m: the case's tank, fill and gauges (eta_east/west)
LINEAR_AMPLITUDE = 0.0981                             # m/s^2: 10 gal, a tenth of the case's
ROOF_DT_C = 8e-4                                      # s, the case's coupling step
ROOF_METHODS = {"elastic, staggered": [],
                "elastic, IQN-ILS, 2 dt_c": IMPLICIT + [f"coupling.dt={2 * ROOF_DT_C}"],
                "rigid tank": ["structure.response=rigid"]}


def roof_tank_linear(method: str, res: str) -> dict:
    dp = ROOF_RADIUS / int(res.split("/")[1])
    sets = [f"fluid.spacing={dp}", f"effects.base_excitation.amplitude=[{LINEAR_AMPLITUDE}, 0.0, 0.0]"]
    exc = load(ROOF_CASE, sets)["effects"]["base_excitation"]
    end = exc["start"] + 2 * exc["period"]                # through the second excitation period
    sets += [f"time.end={end:.4f}", f"output.snapshot_interval={end:.4f}", "output.plots=false",
             "structure.snapshots=false"] + ROOF_METHODS[method]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        cost = launched(ROOF_CASE, out, sets)
        with h5py.File(out / "timeseries.h5") as f:
            t = f["time"][()]
            difference = f["eta_east"][()] - f["eta_west"][()]
    on = t >= exc["start"]
    read = sloshing.gauge_response(t[on] - exc["start"], difference[on], LINEAR_AMPLITUDE, exc["period"],
                                   ROOF_RADIUS, ROOF_FILL, GAUGE_R, periods=2)
    return {"error": abs(read["envelope"][0] - 1), **cost, "envelope_ratio": read["envelope"][0],
            "phase_lag_periods": read["phase_periods"]}


STUDIES = [
    Study("coupled_panel", "Water box on an elastic floor panel (coupled, at rest)",
          "|u_centre / u_FEM static - 1|, time mean over the last half", 0.05, list(PANEL_METHODS),
          [(f"dp={dp}", dp) for dp in (0.04, 0.02, 0.016)], coupled("coupled_panel"),
          quick=["dp=0.04"]),
    Study("coupled_tank", "Water at rest in an elastic tank (coupled vertical slice)",
          "|u_wall mid / u_FEM static - 1|, time mean over the last half", 0.05, list(METHODS),
          [(f"dp={dp}", dp) for dp in (0.05, 0.03125, 0.025)], coupled("coupled_tank"),
          quick=["dp=0.05"]),
    Study("roof_tank_linear", "Roof-impact tank at 10 gal, linear sloshing (coupled, R = 0.5 m, fill 0.8 m)",
          "|envelope / modal solution - 1| of eta_east - eta_west, 2nd excitation period", 0.10,
          list(ROOF_METHODS), [(f"R/{n}", ROOF_RADIUS / n) for n in (5, 10, 15)], roof_tank_linear,
          quick=["R/5"], skip=lambda method, res: "IQN-ILS" in method and res != "R/10"),
]
