"""Consistency of the implicit coupling: implicit and staggered runs agree as the coupling step shrinks.

    python scripts/study_implicit_coupling.py [--end 0.1] [--rho 31400] [--out results/study_implicit_coupling]

Runs cases/fsi_water_box_panel.toml with a panel of density ``--rho`` (default
four times steel, so the staggered scheme is stable at every step used: lam =
rho_f c0^2 dt_c^2 / (d rho_s t) = 0.016 at 1 ms) at dt_c = 1, 0.5 and 0.25 ms,
once staggered and once implicit (IQN-ILS), from the start: the panel is
loaded suddenly by the water's weight and rings.  For each dt_c it prints the
largest difference of the panel-centre deflection histories over the run,
relative to the largest deflection, the observed order between successive
steps, and the implicit run's passes per step.  The staggered scheme lags the
structure by one step, so the difference should fall like dt_c^1.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from scene.launcher import run_child  # noqa: E402
CASE = ROOT / "cases" / "fsi_water_box_panel.toml"
STEPS = (1e-3, 5e-4, 2.5e-4)


def run(dt: float, rho: float, end: float, scheme: str, out: Path) -> tuple[np.ndarray, np.ndarray, dict, float]:
    sets = [f"coupling.dt={dt}", f"output.probe_interval={dt}", f"time.end={end}",
            f"structure.material.density={rho}", "structure.snapshots=false"]
    if scheme == "implicit":
        sets += ["coupling.scheme=implicit", "coupling.acceleration=iqn-ils"]
    proc, wall = run_child(CASE, out, sets)
    if proc.returncode != 0:
        raise RuntimeError(f"{scheme} dt_c = {dt:g} failed: {proc.stderr[-2000:]}")
    with h5py.File(out / "timeseries.h5") as f:
        t = f["structure/time"][()]
        u = f["structure/panel_centre_displacement"][()][:, 2]
    report = json.loads((out / "summary.json").read_text())["fem"]["coupling"]
    return t, u, report, wall


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--end", type=float, default=0.1, help="simulated time per run (s)")
    p.add_argument("--rho", type=float, default=31400.0, help="panel density (kg/m^3)")
    p.add_argument("--out", default=str(ROOT / "results" / "study_implicit_coupling"))
    args = p.parse_args()
    out = Path(args.out)
    rows = []
    print(f"{'dt_c s':>8} {'max |u| m':>10} {'max diff m':>10} {'rel diff':>9} {'order':>6} "
          f"{'iter mean/max':>13} {'wall stag s':>11} {'wall impl s':>11}", flush=True)
    for dt in STEPS:
        ts, us, _, ws = run(dt, args.rho, args.end, "staggered", out / f"staggered_dt{dt:g}")
        ti, ui, rep, wi = run(dt, args.rho, args.end, "implicit", out / f"implicit_dt{dt:g}")
        assert np.allclose(ts, ti)
        umax = float(np.abs(ui).max())
        diff = float(np.abs(ui - us).max())
        row = {"dt_c": dt, "max_deflection_m": umax, "max_difference_m": diff, "relative": diff / umax,
               "mean_iterations": rep["mean_iterations"], "max_iterations": rep["max_iterations_taken"],
               "wall_staggered_s": ws, "wall_implicit_s": wi}
        if rows:
            row["order"] = math.log(rows[-1]["max_difference_m"] / diff) / math.log(rows[-1]["dt_c"] / dt)
        rows.append(row)
        order = f"{row['order']:.2f}" if "order" in row else "-"
        print(f"{dt:8.2e} {umax:10.3e} {diff:10.3e} {diff / umax:9.2e} {order:>6} "
              f"{rep['mean_iterations']:>8.2f}/{rep['max_iterations_taken']:<4} {ws:11.0f} {wi:11.0f}", flush=True)
        (out / "table.json").write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
