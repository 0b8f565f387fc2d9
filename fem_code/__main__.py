"""python -m fem_code CASE [--out DIR] [--set key=value ...]: the structure program.

A case with a [coupling] runs side by side with the particle program
(coupling.sides.run_structure_side); otherwise it is a structure-only run.

Builds the StructuralModel of the case's [structure], then either one static
solve (analysis = "static", loads at time.end) or Newmark steps to time.end
(dt = time.dt, default a twentieth of the first natural period), with the
prescribed loads and, if on, [effects.base_excitation].  Writes the run
contract of scene.records: DIR/summary.json, DIR/timeseries.h5 (time, monitored
displacement/velocity, total support reaction per axis, energies) and
DIR/structure/*.vtu (displacement, velocity, von Mises).
"""
from __future__ import annotations

import math
import sys
import time
import traceback
from pathlib import Path

import numpy as np

from scene import records
from scene.cli import program_main
from scene.schema import CaseError


def run(case: dict, out: Path) -> dict:
    from .model import StructuralModel, StructuralSolver
    from .output import monitor_values, write_fields

    start = time.perf_counter()
    s = case["structure"]
    if s is None:
        raise CaseError(case["_file"], "structure", "missing; fem_code runs a case with a [structure]")
    model = StructuralModel(case)
    t_build = time.perf_counter() - start
    ts = records.TimeSeries()
    for name in model.monitors:
        ts.declare(f"{name}_displacement", "m", f"displacement (x, y, z) of monitor {name}")
        ts.declare(f"{name}_velocity", "m/s", f"velocity (x, y, z) of monitor {name}")
    ts.declare("reaction", "N", "total support force on the structure per axis (x, y, z)")
    ts.declare("energy_kinetic", "J", "1/2 v'Mv")
    ts.declare("energy_strain", "J", "1/2 u'Ku")
    fields_dir = out / "structure"
    t_end = case["time"]["end"]
    details = {"ndof": int(model.ndof), "elements": int(model.mesh.nelements),
               "element_order": model.order, "analysis": s["analysis"], "build_s": t_build}

    def sample(t, u, v, reaction):
        vals = monitor_values(model, u, v)
        vals["reaction"] = reaction
        vals["energy_kinetic"] = 0.5 * v @ (model.M @ v)
        vals["energy_strain"] = 0.5 * u @ (model.K @ u)
        ts.sample(t, vals)

    steps = 0
    if s["analysis"] == "static":
        f = model.loads(t_end)
        u = model.static(f)
        v = np.zeros_like(u)
        R = model.reactions(u, f=f)
        sample(t_end, u, v, R)
        if s["snapshots"]:
            write_fields(fields_dir / "static.vtu", model, u, v)
    else:
        dt = case["time"]["dt"]
        if dt is None:
            f1, _ = model.modes(k=1)
            dt = 1.0 / (20.0 * f1[0])
        solver = StructuralSolver(model, dt)
        solver.init()
        n = math.ceil(t_end / dt - 1e-9)
        if case["time"]["max_steps"]:
            n = min(n, case["time"]["max_steps"])
        snap = case["output"]["snapshot_interval"]
        probe = case["output"]["probe_interval"]
        progress = records.Progress(t_end, case["output"]["progress"], label="fem")
        next_snap = 0.0
        next_probe = 0.0
        k_snap = 0
        for steps in range(0, n + 1):
            if steps:
                solver.step()
            t = solver.state.t
            if probe is None or t >= next_probe - 1e-12 * dt or steps == n:
                sample(t, solver.u, solver.v, solver.reactions())
                next_probe = t + (probe or 0.0)
            if s["snapshots"] and (steps in (0, n) or (snap and t >= next_snap - 1e-12 * dt)):
                write_fields(fields_dir / f"{k_snap:05d}.vtu", model, solver.u, solver.v)
                k_snap += 1
                next_snap = t + (snap or math.inf)
            if not np.all(np.isfinite(solver.state.u)):
                raise FloatingPointError(f"non-finite displacement at t = {t:g} s")
            progress.update(t, steps)
        progress.close()
        u = solver.u
        details.update(dt=dt, factorisations=solver.integrator.factorisations, energy=solver.energy())
        t_end = solver.state.t
    details["max_displacement_m"] = float(np.abs(model.vertex_field(u)).max())
    details["reaction_N"] = ts.values["reaction"][-1].tolist()
    ts.write(out / ".timeseries.fem.h5")
    return {"status": "ok", "effects": [n for n in case["effects"]], "steps": steps, "t_end": t_end,
            "wall_time_s": time.perf_counter() - start, "ranks": {"fem": 1}, "structure": details}


def run_case(case: dict, out: Path, progress: str, restart: Path | None = None) -> int:
    """Run a case as the structure program; write the summary fragment; return the exit code."""
    if case.get("coupling") is not None:
        from coupling.sides import run_structure_side

        return run_structure_side(case, out, progress, restart)
    case["output"]["progress"] = progress
    try:
        summary = run(case, out)
        code = 0
    except Exception as err:  # the run contract: a failed run still writes its summary
        traceback.print_exc()
        summary = {"status": "failed", "error": f"{type(err).__name__}: {err}"}
        code = 1
    records.write_fragment(out, "fem", summary)
    return code


def main(argv=None) -> int:
    return program_main("fem", run_case, argv)


if __name__ == "__main__":
    sys.exit(main())
