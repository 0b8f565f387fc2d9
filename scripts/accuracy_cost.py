"""What accuracy costs: error against wall time on every validation case with a reference, per method.

    NUMBA_NUM_THREADS=2 python scripts/accuracy_cost.py [--quick] [--cases hydrostatic fem_static ...]
                                                        [--out results/accuracy_cost] [--list]

Each case of ``scripts/accuracy/`` (SPH, DEM, FEM; their modules' tables say what is run and how
it is scored) is run at every resolution of its ladder with each of its methods.  Per run: the
error against the case's reference (its metric), wall time, particles or DOF, steps and the
peak resident memory of the process during the run.  ``--quick`` keeps three rungs of each
ladder (under 15 minutes on this machine).

Runs are cached in ``--out``/runs/, one JSON file per (case, method, resolution, code version,
numba threads):
the code version is a hash of the tracked sources of the programs, the case files and the study
modules, so a rerun computes only what a change could have changed.

Writes to ``--out``: ``accuracy_cost.csv`` (one row per run), ``accuracy_cost.md`` (the tables:
every run; per case and method the observed convergence order, the slope of log error against
log resolution fitted over the ladder, with the range it was fitted on; per case the cheapest
setting reaching 1 % and 5 %), and ``<case>.png``: error against wall time, log-log, a line per
method, the points labelled with the resolution, the target dashed.
"""
from __future__ import annotations

import argparse
import csv
import hashlib
import json
import platform
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from scripts.accuracy import Study, studies  # noqa: E402

SOURCES = ("particle_code", "fem_code", "coupling", "scene", "cases", "scripts/accuracy", "tests/sph/analytic.py",
           "tests/sph/harness.py", "tests/sph/wall_cases.py", "tests/dem/harness.py", "tests/fem/test_tank.py")
LEVELS = (0.01, 0.05)
ROUND_OFF = 1e-6      # errors all below this are the discretisation's exact answer: no order to fit


def code_version() -> str:
    """Hash of the tracked files that can change a result (their working-tree contents; the hard
    cases' files are no study's)."""
    files = subprocess.run(["git", "ls-files", *SOURCES, ":(exclude)cases/hard"], cwd=ROOT, capture_output=True,
                           text=True, check=True).stdout.split()
    h = hashlib.sha256()
    for name in sorted(files):
        h.update(name.encode())
        h.update((ROOT / name).read_bytes() if (ROOT / name).exists() else b"")
    return h.hexdigest()[:16]


def reset_peak_memory() -> None:
    """Reset the kernel's high-water mark of this process's resident memory (Linux, clear_refs 5)."""
    try:
        Path("/proc/self/clear_refs").write_text("5")
    except OSError:
        pass


def peak_memory_mb() -> float:
    """Peak resident memory of this process since the last reset (MB)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def run_cached(study: Study, method: str, res: str, h: float, folder: Path, version: str) -> dict:
    import numba

    threads = numba.config.NUMBA_NUM_THREADS    # the wall time depends on it
    key = hashlib.sha256(json.dumps([study.name, method, res, version, threads]).encode()).hexdigest()[:20]
    path = folder / f"{study.name}-{key}.json"
    if path.exists():
        return json.loads(path.read_text())
    reset_peak_memory()
    start = time.perf_counter()
    row = {"case": study.name, "method": method, "resolution": res, "h": h}
    try:
        row.update(study.run(method, res))
        row["status"] = "ok"
    except Exception as err:          # a run that fails is a row of the table, not the end of the study
        row.update(status=f"failed: {type(err).__name__}: {err}"[:300], error=float("nan"))
    row["total_s"] = time.perf_counter() - start
    row["peak_rss_mb"] = peak_memory_mb()
    row["code_version"], row["numba_threads"] = version, threads
    if row["status"] == "ok":           # a failed run is tried again next time
        path.write_text(json.dumps(row, indent=1, default=lambda o: o.item()))  # numpy scalars
    return row


def convergence_order(rows: list[dict]) -> tuple[float, float, float] | None:
    """(order, finest h, coarsest h) of error ~ h^order fitted by least squares in log-log."""
    ok = [r for r in rows if r["status"] == "ok" and np.isfinite(r["error"]) and r["error"] > 0]
    if len(ok) < 2:
        return None
    h = np.array([r["h"] for r in ok])
    e = np.array([r["error"] for r in ok])
    return float(np.polyfit(np.log(h), np.log(e), 1)[0]), float(h.min()), float(h.max())


def above_round_off(rows: list[dict]) -> bool:
    """Whether any finished run's error is above round-off (else there is no order to fit)."""
    return any(r["status"] == "ok" and r["error"] > ROUND_OFF for r in rows)


def cheapest(rows: list[dict], level: float) -> dict | None:
    met = [r for r in rows if r["status"] == "ok" and r["error"] <= level]
    return min(met, key=lambda r: r["wall_s"]) if met else None


def markdown(rows: list[dict], cases: dict[str, Study]) -> str:
    out = [f"Measured {time.strftime('%Y-%m-%d')} on {platform.node()} ({platform.processor() or platform.machine()}), "
           f"code version {rows[0]['code_version'] if rows else '-'}.", "",
           "| case | method | resolution | size | steps | wall s | peak RSS MB | error | target |",
           "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        size = f"{r['size']} {r['size_kind']}" if r.get("size") is not None else "-"
        err = f"{r['error']:.3g}" if r["status"] == "ok" else r["status"]
        wall = f"{r['wall_s']:.3g}" if r.get("wall_s") is not None else "-"
        met = "met" if r["status"] == "ok" and r["error"] <= cases[r["case"]].target else "missed"
        out.append(f"| {r['case']} | {r['method']} | {r['resolution']} | {size} | {r.get('steps', '-')} | {wall} | "
                   f"{r['peak_rss_mb']:.0f} | {err} | {met} ({cases[r['case']].target:g}) |")
    out += ["", "Observed convergence order (error ~ resolution^order, least squares over the ladder):", "",
            "| case | method | order | fitted over | errors, coarse to fine |", "|---|---|---|---|---|"]
    for name, study in cases.items():
        for method in study.methods:
            sel = [r for r in rows if r["case"] == name and r["method"] == method]
            fit = convergence_order(sel)
            if fit is not None:
                errors = ", ".join(f"{r['error']:.2g}" for r in sorted(sel, key=lambda r: -r["h"]))
                order = f"{fit[0]:.2f}" if above_round_off(sel) else "exact (round-off)"
                out.append(f"| {name} | {method} | {order} | {fit[1]:.3g} to {fit[2]:.3g} "
                           f"{study.resolution_unit} | {errors} |")
    out += ["", "How to choose a resolution: the cheapest run (wall time) reaching each error level:", "",
            "| case | metric | " + " | ".join(f"{lv:.0%}" for lv in LEVELS) + " |", "|---|---|" + "---|" * len(LEVELS)]
    for name, study in cases.items():
        sel = [r for r in rows if r["case"] == name]
        cells = []
        for lv in LEVELS:
            c = cheapest(sel, lv)
            cells.append("not reached" if c is None else
                         f"{c['method']}, {c['resolution']} ({c['wall_s']:.2g} s, error {c['error']:.2g})")
        out.append(f"| {study.title} | {study.metric.replace('|', chr(92) + '|')} | " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def plot(rows: list[dict], study: Study, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.6, 4.2))
    for method in study.methods:
        sel = [r for r in rows if r["method"] == method and r["status"] == "ok"]
        if not sel:
            continue
        fit = convergence_order(sel)
        label = method + (f" (order {fit[0]:.2f})" if fit and above_round_off(sel) else "")
        err = [max(r["error"], 1e-8) for r in sel]
        ax.loglog([r["wall_s"] for r in sel], err, "o-", label=label)
        for r, e in zip(sel, err):
            ax.annotate(r["resolution"], (r["wall_s"], e), fontsize=7, textcoords="offset points", xytext=(3, 3))
    ax.axhline(study.target, color="k", lw=0.8, ls="--", label=f"target {study.target:g}")
    ax.set_title(study.title, fontsize=9)
    ax.set_xlabel("wall time (s)")
    ax.set_ylabel("\n".join(textwrap.wrap(study.metric, 55)), fontsize=7)   # long metrics: no cut-off
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    every = studies()
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", nargs="+", default=list(every), choices=list(every), metavar="CASE",
                    help=f"cases to run (default all: {' '.join(every)})")
    ap.add_argument("--quick", action="store_true", help="three rungs of each ladder (under 15 minutes here)")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "accuracy_cost")
    ap.add_argument("--list", action="store_true", help="print the planned runs and exit")
    a = ap.parse_args(argv)
    cases = {n: every[n] for n in a.cases}
    plan = [(s, m, res, h) for s in cases.values() for m, res, h in s.runs(a.quick)]
    if a.list:
        for s, m, res, _ in plan:
            print(f"{s.name:16s} {m:26s} {res}")
        return 0
    import particle_code.catalogue  # noqa: F401  (registers the effects)

    runs = a.out / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    version = code_version()
    rows = []
    print(f"{'case':16s} {'method':26s} {'res':>9s} {'size':>14s} {'steps':>7s} {'wall s':>8s} {'MB':>6s} "
          f"{'error':>9s}  target", flush=True)
    for s, m, res, h in tqdm(plan, desc="runs", leave=False):
        r = run_cached(s, m, res, h, runs, version)
        rows.append(r)
        size = f"{r['size']} {'p' if r['size_kind'] == 'particles' else 'DOF'}" if "size" in r else "-"
        ok = r["status"] == "ok"
        tqdm.write(f"{s.name:16s} {m:26s} {res:>9s} {size:>14s} {r.get('steps', 0):7d} {r.get('wall_s', 0):8.3g} "
                   f"{r['peak_rss_mb']:6.0f} {r['error']:9.2e}  "
                   f"{('met' if r['error'] <= s.target else 'MISSED') if ok else r['status']} ({s.target:g})")
    with open(a.out / "accuracy_cost.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(dict.fromkeys(k for r in rows for k in r)))
        w.writeheader()
        w.writerows(rows)
    (a.out / "accuracy_cost.md").write_text(markdown(rows, cases))
    for name, s in cases.items():
        plot([r for r in rows if r["case"] == name], s, a.out / f"{name}.png")
    print(f"wrote {a.out / 'accuracy_cost.csv'}, accuracy_cost.md and one PNG per case")
    failed = [r for r in rows if r["status"] != "ok"]
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
