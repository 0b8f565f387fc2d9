"""SPHERIC Test 2 (Kleefsman et al. 2005): the 3D dam break against the box, computed against measured.

    source scripts/_venv.sh
    python scripts/spheric_dam_break.py [--spacing 0.04 0.03 0.02] [--end 6.0 [...]] [--out results/spheric_dam_break]
                                        [--timeout SECONDS]

Runs ``cases/spheric_dam_break.toml`` through ``scripts/run`` once per fluid spacing
(the box's triangles at half of it, the transducers' radius 3 spacings; the tank's
flat faces keep the case's 0.5 m triangles), into ``OUT/dp<spacing>/``; a run whose
``summary.json`` says ok for the same end time is not run again.  Then:

- ``OUT/spheric_dam_break.png``: P1, P3, P5, P7 and H1-H4 computed (one line per
  spacing) against the measurement (``data/spheric_test2``);
- the errors of VALIDATION.md per spacing (``scene.spheric``: P1 peak time and value,
  H2 and H4 RMS over 0-2 s), next to the cost (particles, steps, wall time,
  microseconds per particle-step) and the stability monitors (particles outside the
  walls, density range), printed and written to ``OUT/spheric_dam_break.csv`` and
  ``.md``: one row per spacing, what each digit of accuracy costs.

Exit code 0 when every run ended ok, 1 otherwise.
"""
from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from scene import spheric  # noqa: E402

CASE = ROOT / "cases" / "spheric_dam_break.toml"
RUN = ROOT / "scripts" / "run"
PLOTTED = ("P1", "P3", "P5", "P7", "H1", "H2", "H3", "H4")
COLUMNS = ["spacing_m", "status", "fluid_particles", "wall_cells", "steps", "t_end_s", "wall_time_s",
           "us_per_particle_step", "P1_arrival_error_s", "P1_peak_time_s", "P1_peak_time_error_s", "P1_peak_Pa",
           "P1_peak_relative_error", "H2_rms_m", "H4_rms_m", "targets_met", "max_particles_outside",
           "density_min", "density_max"]


TRANSDUCERS = 8          # probes[0..7] are P1..P8 (kind wall_pressure)
TRANSDUCER_RADIUS = 3.0  # in fluid spacings: what averages the particles' lattice out on the vertices


def overrides(spacing: float, end: float) -> list[str]:
    return ([f"fluid.spacing={spacing:g}", f"walls[1].spacing={spacing / 2:g}",
             f"time.end={end:g}"]
            + [f"probes[{k}].radius={TRANSDUCER_RADIUS * spacing:g}" for k in range(TRANSDUCERS)])


def folder_of(out: Path, spacing: float) -> Path:
    return out / f"dp{spacing:g}"


def finished(folder: Path, end: float) -> bool:
    path = folder / "summary.json"
    if not path.is_file():
        return False
    summary = json.loads(path.read_text())
    return summary.get("status") == "ok" and abs(summary.get("t_end", -1.0) - end) < 1e-9


def run(spacing: float, end: float, out: Path, timeout: float | None) -> bool:
    folder = folder_of(out, spacing)
    if finished(folder, end):
        print(f"dp {spacing:g} m: done before, not run again ({folder})")
        return True
    folder.mkdir(parents=True, exist_ok=True)
    command = [str(RUN), str(CASE), "--out", str(folder), "--progress", "log"]
    for item in overrides(spacing, end):
        command += ["--set", item]
    if timeout is not None:
        command += ["--timeout", f"{timeout:g}"]
    start = time.perf_counter()
    with open(folder / "run.log", "w") as log:
        code = subprocess.run(command, stdout=log, stderr=subprocess.STDOUT).returncode
    ok = code == 0 and finished(folder, end)
    outcome = "ok" if ok else f"failed (exit {code}, see {folder / 'run.log'})"
    print(f"dp {spacing:g} m: {outcome} after {time.perf_counter() - start:.0f} s")
    return ok


def series(folder: Path) -> dict[str, np.ndarray]:
    with h5py.File(folder / "timeseries.h5", "r") as f:
        return {name: f[name][...] for name in ("time",) + PLOTTED + ("watch/outside_walls/fluid", "watch/density_ratio_min",
                                                                     "watch/density_ratio_max")}


def row(spacing: float, folder: Path, measured: dict) -> dict:
    out = {"spacing_m": spacing, "status": "missing"}
    path = folder / "summary.json"
    if not path.is_file():
        return out
    summary = json.loads(path.read_text())
    out["status"] = summary.get("status")
    if out["status"] != "ok":
        return out
    s = series(folder)
    n = summary["particles"]["fluid"]
    errs = spheric.errors(s, measured)
    met = spheric.met(errs)
    out.update({"fluid_particles": n, "wall_cells": summary["particles"].get("wall_cells"),
                "steps": summary["steps"], "t_end_s": summary["t_end"], "wall_time_s": summary["wall_time_s"],
                "us_per_particle_step": 1e6 * summary["wall_time_s"] / (n * summary["steps"]),
                "targets_met": f"{sum(met.values())}/{len(met)}",
                "max_particles_outside": int(np.max(s["watch/outside_walls/fluid"])),
                "density_min": float(np.min(s["watch/density_ratio_min"])),
                "density_max": float(np.max(s["watch/density_ratio_max"]))})
    out.update({k: v for k, v in errs.items() if k in COLUMNS})
    return out


def _cell(value) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return "" if value is None else str(value)


def write_table(rows: list[dict], out: Path) -> str:
    with open(out / "spheric_dam_break.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k) for k in COLUMNS})
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(_cell(r.get(k)) for k in COLUMNS) + " |" for r in rows]
    text = "\n".join(lines) + "\n"
    (out / "spheric_dam_break.md").write_text(
        f"Targets (VALIDATION.md): {', '.join(f'{k} <= {v:g}' for k, v in spheric.TARGETS.items())}\n\n" + text)
    return text


def plot(spacings: list[float], out: Path, measured: dict) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 2, figsize=(12, 12), sharex=True)
    for ax, name in zip(axes.T.ravel(), PLOTTED):
        ax.plot(measured["t"], measured[name], color="k", lw=0.8, label="experiment (Kleefsman et al. 2005)")
        for spacing in spacings:
            folder = folder_of(out, spacing)
            if finished_any(folder):
                s = series(folder)
                ax.plot(s["time"], s[name], lw=0.9, label=f"SPH dp = {spacing:g} m")
        unit = spheric.UNITS[name[0]]
        ax.set_ylabel(f"{name} ({unit})")
        ax.set_xlim(0.0, 6.0)
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("SPHERIC Test 2: pressure on the box (P1, P3 front face; P5, P7 top) and water heights")
    fig.tight_layout()
    path = out / "spheric_dam_break.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def finished_any(folder: Path) -> bool:
    path = folder / "summary.json"
    return path.is_file() and json.loads(path.read_text()).get("status") == "ok"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--spacing", type=float, nargs="+", default=[0.04, 0.03, 0.02], metavar="M",
                   help="fluid spacings (m), one run each")
    p.add_argument("--end", type=float, nargs="+", default=[6.0], metavar="S",
                   help="simulated time (s): one for every run, or one per spacing (in the order given)")
    p.add_argument("--out", type=Path, default=ROOT / "results" / "spheric_dam_break")
    p.add_argument("--timeout", type=float, default=None, help="end a run after this many seconds")
    args = p.parse_args(argv)
    if len(args.end) not in (1, len(args.spacing)):
        p.error(f"--end takes one time or one per spacing ({len(args.spacing)}); got {len(args.end)}")
    ends = dict(zip(args.spacing, args.end * len(args.spacing) if len(args.end) == 1 else args.end))
    if min(ends.values()) < spheric.FIRST_IMPACT[1]:
        p.error(f"--end must reach the first impact on the box ({spheric.FIRST_IMPACT[1]} s); got {min(ends.values()):g}")
    args.out.mkdir(parents=True, exist_ok=True)
    spacings = sorted(args.spacing, reverse=True)
    ok = [run(dp, ends[dp], args.out, args.timeout) for dp in spacings]
    measured = spheric.experiment()
    rows = [row(dp, folder_of(args.out, dp), measured) for dp in spacings]
    print(write_table(rows, args.out))
    print(f"plot: {plot(spacings, args.out, measured)}")
    return 0 if all(ok) else 1


if __name__ == "__main__":
    sys.exit(main())
