"""Roof impact in the seismic tank: fill, amplitude, resolution, flexible against rigid tank.

    source scripts/_venv.sh
    python scripts/roof_impact_study.py [--quick] [--out results/roof_impact_study] [--only NAME]
                                        [--dry-run] [--timeout SECONDS]

Every run is ``cases/roof_impact_tank.toml`` started through ``scripts/run`` with
``--set`` overrides, into ``OUT/runs/<name>/``.  The sweep is a star around the
base point (fill 0.8 m, 100 gal, fluid spacing 0.05 m, flexible tank): each fill
(0.7, 0.75, 0.8 m) and each amplitude (50, 100, 150 gal) with the flexible tank,
the rigid tank (``structure.response=rigid``: the particle program alone against
the same wet surface held fixed) at each amplitude, and the finer spacing
0.035 m at the base point with both tanks; 10 runs to the case's own end time.
``--quick``: the base point with both tanks and 50 and 150 gal flexible, at the
coarse default spacing ``QUICK_SPACING_M`` to ``QUICK_END_S`` (the names then end
in ``_t2.5s``, so quick and full runs never share a folder).  Amplitudes in gal follow the case file's convention,
100 gal = 0.1 g = 0.981 m/s^2.

The queue resumes: a run whose ``summary.json`` says ok is skipped, one with a
checkpoint (``checkpoint/particle.h5``, and ``fem.npz`` for the flexible tank)
is continued with ``--restart`` from the overrides recorded in its
``study_run.json``, any other starts afresh.  Each run's output goes to its
``run.log``.  ``--dry-run`` prints the queue with each run's status (done,
partial, pending) and its command line.

Afterwards (also when runs failed) the table of every run of the sweep is
written to ``OUT/study.csv`` and ``OUT/study.md`` and printed, and the
comparison plots ``peak_pressure_vs_amplitude.png``, ``impulse_vs_fill.png``,
``flexible_vs_rigid.png`` and ``cost.png`` go to ``OUT``.  Exit code 0 when
every run of the queue ended ok, 1 otherwise, 2 for an unknown ``--only``.
"""
from __future__ import annotations

import argparse
import csv
import json
import shlex
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "cases" / "roof_impact_tank.toml"
RUN = ROOT / "scripts" / "run"

G = 9.81                            # m/s^2: the gal -> m/s^2 convention of the case file
FILLS_M = (0.7, 0.75, 0.8)
AMPLITUDES_GAL = (50, 100, 150)
FINE_SPACING_M = 0.035
TANKS = ("flexible", "rigid")
QUICK_END_S = 2.5                   # s: past the base point's first roof impact (second excitation period)
QUICK_SPACING_M = 0.0625            # m: the coarse default case's (R/dp = 8)

COLUMNS = ["name", "fill_m", "amplitude_gal", "spacing_m", "tank", "status", "first_impact_s", "impacts",
           "peak_roof_pressure_kPa", "max_impulse_Pa_s", "max_wall_stress_MPa", "max_base_shear_N",
           "max_overturning_moment_N_m", "max_wave_height_m", "particles", "dof", "wall_time_s",
           "wall_s_per_sim_s"]


@dataclass(frozen=True)
class Run:
    """One point of the sweep; the base point by default."""

    fill_m: float = 0.8
    amplitude_gal: int = 100
    spacing_m: float = 0.05
    tank: str = "flexible"
    end_s: float | None = None      # s; None: the case's own end time

    @property
    def name(self) -> str:
        name = f"fill{self.fill_m:.2f}_a{self.amplitude_gal}gal_dp{self.spacing_m:.3f}_{self.tank}"
        return name if self.end_s is None else f"{name}_t{self.end_s:g}s"

    def overrides(self) -> list[str]:
        a = self.amplitude_gal * G / 1000
        sets = [f"fluid.regions[0].height={self.fill_m:g}",
                f"effects.base_excitation.amplitude=[{a:.6g}, 0.0, 0.0]",
                f"fluid.spacing={self.spacing_m:g}"]
        if self.tank == "rigid":
            sets.append("structure.response=rigid")
        if self.end_s is not None:
            sets.append(f"time.end={self.end_s:g}")
        return sets


BASE = Run()


def sweep(quick: bool = False) -> list[Run]:
    """The runs of the study, without duplicates, in the order they are run."""
    if quick:
        runs = ([Run(tank=t, spacing_m=QUICK_SPACING_M, end_s=QUICK_END_S) for t in TANKS]
                + [Run(amplitude_gal=a, spacing_m=QUICK_SPACING_M, end_s=QUICK_END_S) for a in (50, 150)])
    else:
        # the base point first, the fine (costliest) runs last
        runs = ([Run(tank=t) for t in TANKS]
                + [Run(amplitude_gal=a, tank=t) for t in TANKS for a in AMPLITUDES_GAL]
                + [Run(fill_m=h) for h in FILLS_M]
                + [Run(spacing_m=FINE_SPACING_M, tank=t) for t in TANKS])
    return list(dict.fromkeys(runs))


# ----------------------------------------------------------------------------- the queue
def read_summary(folder: Path) -> dict | None:
    try:
        return json.loads((folder / "summary.json").read_text())
    except (OSError, json.JSONDecodeError):
        return None     # not run, or the launcher was killed while writing it


def has_checkpoint(run: Run, folder: Path) -> bool:
    # a rigid run has no FEM side, so no fem.npz to restart from
    files = ["particle.h5"] + (["fem.npz"] if run.tank == "flexible" else [])
    return all((folder / "checkpoint" / f).is_file() for f in files)


def queue_status(run: Run, folder: Path) -> str:
    """done (summary ok), partial (a checkpoint to resume from) or pending (start afresh)."""
    summary = read_summary(folder)
    if summary is not None and summary.get("status") == "ok":
        return "done"
    return "partial" if has_checkpoint(run, folder) else "pending"


def recorded_overrides(run: Run, folder: Path) -> list[str]:
    """The overrides a run was started with (``study_run.json``), else the sweep's."""
    try:
        return json.loads((folder / "study_run.json").read_text())["overrides"]
    except (OSError, json.JSONDecodeError, KeyError):
        return run.overrides()


def plan(runs: list[Run], out: Path, timeout: float | None = None) -> list[tuple[Run, str, list[str] | None]]:
    """(run, status, command line) of each run; the command is None for a done run."""
    rows = []
    for run in runs:
        folder = out / "runs" / run.name
        status = queue_status(run, folder)
        command = None
        if status != "done":
            sets = recorded_overrides(run, folder) if status == "partial" else run.overrides()
            command = [str(RUN), str(CASE), "--out", str(folder)]
            for s in sets:
                command += ["--set", s]
            if status == "partial":
                command += ["--restart", str(folder)]
            if timeout is not None:
                command += ["--timeout", f"{timeout:g}"]
        rows.append((run, status, command))
    return rows


def run_queue(queue: list[tuple[Run, str, list[str] | None]], out: Path) -> dict[str, str]:
    """Run every command of the queue; {name: "ok" | "failed"} of the runs started."""
    from tqdm import tqdm

    todo = [(run, status, command) for run, status, command in queue if command is not None]
    results = {}
    bar = tqdm(todo, desc="roof impact study", unit="run")
    for run, status, command in bar:
        bar.set_postfix_str(run.name)
        folder = out / "runs" / run.name
        folder.mkdir(parents=True, exist_ok=True)
        if status != "partial" or not (folder / "study_run.json").is_file():  # a resume keeps its record
            (folder / "study_run.json").write_text(json.dumps(
                {"name": run.name, "case": str(CASE), "overrides": run.overrides()}, indent=2))
        start = time.perf_counter()
        with open(folder / "run.log", "a") as log:   # a resumed run keeps its first legs' log
            log.write(f"\n$ {shlex.join(command)}\n")
            log.flush()
            code = subprocess.run(command, stdout=log, stderr=subprocess.STDOUT).returncode
        ok = code == 0 and queue_status(run, folder) == "done"
        results[run.name] = "ok" if ok else "failed"
        outcome = "ok" if ok else f"failed (exit {code}, see {folder / 'run.log'})"
        tqdm.write(f"{run.name}: {outcome} after {time.perf_counter() - start:.0f} s"
                   + (" (resumed)" if status == "partial" else ""))
    return results


# ----------------------------------------------------------------------------- the table
def _in(value, unit: float):
    """``value`` (SI) in multiples of ``unit`` (1e3: kPa from Pa); None when not a number."""
    return value / unit if isinstance(value, (int, float)) else None


def row(run: Run, folder: Path, failed: bool = False) -> dict:
    """The table row of a run: its settings, its status and, when ok, what its summary.json reports.

    status: ok, failed (its summary says so, or ``failed``: it just failed, maybe before
    writing one, as on bad input), partial (a checkpoint, no summary) or pending.  The
    wall time of a resumed run is its last leg's, and wall_s_per_sim_s that leg's cost.
    """
    summary = read_summary(folder)
    if summary is not None and not failed:
        status = "ok" if summary.get("status") == "ok" else "failed"
    else:
        status = "failed" if failed else "partial" if has_checkpoint(run, folder) else "pending"
    r = {"name": run.name, "fill_m": run.fill_m, "amplitude_gal": run.amplitude_gal,
         "spacing_m": run.spacing_m, "tank": run.tank, "status": status}
    if status != "ok":
        return r
    impact = summary.get("impacts") or {}  # scene/report.py, from the roof's pressure map
    peak = impact.get("peak_pressure_Pa")
    first = (impact.get("impacts") or [{}])[0].get("start_s")
    design = summary.get("design") or {}
    coupling = (summary.get("particle") or {}).get("coupling") or {}
    wall = summary.get("wall_time_s")
    sim_s = summary.get("t_end")
    if {"steps", "first_step", "dt"} <= coupling.keys():  # a resumed leg starts at first_step
        sim_s = (coupling["steps"] - coupling["first_step"]) * coupling["dt"]
    r.update({
        "first_impact_s": first,
        "impacts": impact.get("impact_count"),
        "peak_roof_pressure_kPa": _in(peak, 1e3),
        "max_impulse_Pa_s": impact.get("max_impulse_Pa_s"),
        "max_wall_stress_MPa": _in(design.get("max_von_mises_Pa"), 1e6),
        "max_base_shear_N": design.get("max_base_shear_N"),
        "max_overturning_moment_N_m": design.get("max_overturning_moment_N_m"),
        "max_wave_height_m": design.get("max_wave_height_m"),
        "particles": (summary.get("particles") or {}).get("fluid"),
        "dof": ((summary.get("fem") or {}).get("structure") or {}).get("dof"),
        "wall_time_s": wall,
        "wall_s_per_sim_s": wall / sim_s if isinstance(wall, (int, float)) and sim_s else None,
    })
    return r


def _cell(value) -> str:
    if value is None:
        return ""
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def markdown(rows: list[dict]) -> str:
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(_cell(r.get(c)) for c in COLUMNS) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def write_table(rows: list[dict], out: Path) -> str:
    """Write ``study.csv`` (full precision) and ``study.md`` into ``out``; return the Markdown table."""
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "study.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS, extrasaction="ignore")
        w.writeheader()
        w.writerows({c: "" if r.get(c) is None else r.get(c) for c in COLUMNS} for r in rows)
    table = markdown(rows)
    (out / "study.md").write_text(table)
    return table


# ----------------------------------------------------------------------------- the plots
def _ok(rows: list[dict], key: str, **where) -> list[dict]:
    return [r for r in rows if r.get("status") == "ok" and r.get(key) is not None
            and all(r.get(k) == v for k, v in where.items())]


def _line_plot(rows: list[dict], x: str, y: str, where: dict, xlabel: str, ylabel: str, title: str,
               path: Path) -> Path | None:
    """One line per tank of ``y`` against ``x`` over the ok rows matching ``where``."""
    import matplotlib.pyplot as plt

    lines = {t: sorted(_ok(rows, y, tank=t, **where), key=lambda r: r[x]) for t in TANKS}
    if not any(lines.values()):
        return None
    fig, ax = plt.subplots(figsize=(5.5, 4.0), layout="constrained")
    for tank, pts in lines.items():
        if pts:
            ax.plot([r[x] for r in pts], [r[y] for r in pts], "o-", label=tank)
    ax.set(xlabel=xlabel, ylabel=ylabel, title=title)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _flexible_vs_rigid(rows: list[dict], path: Path) -> Path | None:
    import matplotlib.pyplot as plt
    import numpy as np

    def point(r):
        return r["fill_m"], r["amplitude_gal"], r["spacing_m"]

    by_tank = {t: {point(r): r for r in rows if r.get("tank") == t and r.get("status") == "ok"} for t in TANKS}
    points = sorted(by_tank["flexible"].keys() & by_tank["rigid"].keys())
    if not points:
        return None
    x = np.arange(len(points))
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.2), layout="constrained")
    for ax, key, label in zip(axes, ("peak_roof_pressure_kPa", "max_impulse_Pa_s"),
                              ("peak roof pressure (kPa)", "max impulse (Pa s)")):
        for k, tank in enumerate(TANKS):
            values = [by_tank[tank][p].get(key) for p in points]
            ax.bar(x + (k - 0.5) * 0.38, [np.nan if v is None else v for v in values], 0.38, label=tank)
        ax.set_xticks(x, [f"{h:.2f} m\n{a} gal\ndp {dp:.3f}" for h, a, dp in points], fontsize="small")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, axis="y")
        ax.legend()
    fig.suptitle("flexible against rigid tank")
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _cost(rows: list[dict], path: Path) -> Path | None:
    import matplotlib.pyplot as plt

    pts = {t: [r for r in _ok(rows, "wall_s_per_sim_s", tank=t) if r.get("particles")] for t in TANKS}
    if not any(pts.values()):
        return None
    fig, ax = plt.subplots(figsize=(5.5, 4.0), layout="constrained")
    for tank, rs in pts.items():
        if rs:
            ax.plot([r["particles"] for r in rs], [r["wall_s_per_sim_s"] for r in rs], "o", label=tank)
    ax.set(xlabel="fluid particles", ylabel="wall time per simulated second (s/s)", title="cost")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_study(rows: list[dict], out: Path) -> list[Path]:
    """The comparison plots of the ok rows into ``out``; a plot without data is not written."""
    import matplotlib

    matplotlib.use("Agg")
    out.mkdir(parents=True, exist_ok=True)
    base = {"fill_m": BASE.fill_m, "spacing_m": BASE.spacing_m}
    written = [
        _line_plot(rows, "amplitude_gal", "peak_roof_pressure_kPa", base, "amplitude (gal)",
                   "peak roof pressure (kPa)", f"fill {BASE.fill_m} m, dp {BASE.spacing_m} m",
                   out / "peak_pressure_vs_amplitude.png"),
        _line_plot(rows, "fill_m", "max_impulse_Pa_s",
                   {"amplitude_gal": BASE.amplitude_gal, "spacing_m": BASE.spacing_m}, "fill level (m)",
                   "max impulse (Pa s)", f"{BASE.amplitude_gal} gal, dp {BASE.spacing_m} m",
                   out / "impulse_vs_fill.png"),
        _flexible_vs_rigid(rows, out / "flexible_vs_rigid.png"),
        _cost(rows, out / "cost.png"),
    ]
    return [p for p in written if p is not None]


# ----------------------------------------------------------------------------- main
def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=ROOT / "results" / "roof_impact_study")
    p.add_argument("--quick", action="store_true", help=f"4 runs to t = {QUICK_END_S} s")
    p.add_argument("--only", metavar="NAME", help="run only this run of the sweep")
    p.add_argument("--dry-run", action="store_true", help="print the queue and each run's status, run nothing")
    p.add_argument("--timeout", type=float, default=None, help="seconds per run (scripts/run --timeout)")
    a = p.parse_args(argv)
    out = a.out.resolve()   # the command lines and records name the folders absolutely
    runs = sweep(a.quick)
    selected = [r for r in runs if a.only in (None, r.name)]
    if not selected:
        print(f"error: --only {a.only}: not a run of the {'quick' if a.quick else 'full'} sweep; its runs are:\n  "
              + "\n  ".join(r.name for r in runs), file=sys.stderr)
        return 2
    queue = plan(selected, out, a.timeout)
    if a.dry_run:
        for run, status, command in queue:
            print(f"{status:8s} {run.name}" + (f"\n         {shlex.join(command)}" if command else ""))
        return 0
    results = run_queue(queue, out)
    rows = [row(r, out / "runs" / r.name, results.get(r.name) == "failed") for r in runs]
    print(write_table(rows, out))
    for path in plot_study(rows, out):
        print(path)
    print(f"wrote {out / 'study.csv'}, {out / 'study.md'}")
    return 0 if all(v == "ok" for v in results.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
