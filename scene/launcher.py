"""scripts/run: check a case, build the mpiexec line from it, run it, gather the results.

    scripts/run [CASE] [--out DIR] [--set key=value ...] [--particle-ranks P] [--fem-ranks F]

The case is checked before anything starts (bad input: exit 2, nothing written).
A case with particles starts the particle program, a case with a ``[structure]``
starts the FEM program; both together run side by side as one MPMD job
(``mpiexec -n P python -m mpi4py -m particle_code CASE : -n F python -m mpi4py -m fem_code CASE``),
``python -m mpi4py`` making an uncaught exception on any rank abort the whole job.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

from .cli import checked_case
from .case import coupled, programs
from .records import default_out_dir, merge_summaries, merge_timeseries
from .report import report

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_CASE = ROOT / "cases" / "default.toml"
MODULES = {"particle": "particle_code", "fem": "fem_code"}


def arguments() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="scripts/run", description=__doc__.split("\n\n")[0])
    p.add_argument("case", nargs="?", default=str(DEFAULT_CASE), help=f"case file (default {DEFAULT_CASE.name})")
    p.add_argument("--out", default=None, help="results folder (default results/<case name>)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a case value (repeatable), e.g. --set fluid.spacing=0.01")
    p.add_argument("--particle-ranks", type=int, default=1, metavar="P")
    p.add_argument("--fem-ranks", type=int, default=1, metavar="F")
    p.add_argument("--progress", default=None, choices=("auto", "bar", "log", "none"))
    p.add_argument("--restart", default=None, metavar="DIR",
                   help="continue a coupled run from the checkpoint in DIR/checkpoint/")
    p.add_argument("--timeout", type=float, default=None, help="end the job after this many seconds")
    return p


def mpiexec() -> str:
    exe = Path(sys.executable).parent / "mpiexec"
    found = str(exe) if exe.exists() else shutil.which("mpiexec")
    if not found:
        sys.exit("error: mpiexec not found; run through scripts/run so that the project's venv provides it")
    return found


def command(case_file: str, out_dir: Path, args, progs: list[str], progress: str) -> list[str]:
    ranks = {"particle": args.particle_ranks, "fem": args.fem_ranks}
    line = [mpiexec()]
    for i, prog in enumerate(progs):
        if i:
            line.append(":")
        line += ["-n", str(ranks[prog]), sys.executable, "-m", "mpi4py", "-m", MODULES[prog], case_file,
                 "--out", str(out_dir), "--progress", progress]
        for o in args.overrides:
            line += ["--set", o]
        if args.restart:
            line += ["--restart", str(args.restart)]
    return line


def main(argv=None) -> int:
    args = arguments().parse_args(argv)
    case = checked_case(args.case, args.overrides)
    progs = programs(case)
    if not progs:
        print(f"error: {args.case}: the case has neither particles ([fluid], [granular]) nor a [structure]",
              file=sys.stderr)
        return 2
    for flag, value in (("--particle-ranks", args.particle_ranks), ("--fem-ranks", args.fem_ranks)):
        if value < 1:
            print(f"error: {flag} must be >= 1, got {value}", file=sys.stderr)
            return 2
    if args.particle_ranks > 1 and case.get("granular") is not None:
        print("error: --particle-ranks > 1: DEM grains run on one rank (numba threads); only the fluid is "
              "split among ranks", file=sys.stderr)
        return 2
    if args.particle_ranks > 1 and case.get("fluid") is None and case.get("coupling") is None:
        print("error: --particle-ranks > 1: this case has no fluid to split among ranks", file=sys.stderr)
        return 2
    if args.restart and not coupled(case):
        print("error: --restart continues coupled runs; this case has no [coupling] (or a rigid structure)",
              file=sys.stderr)
        return 2
    if args.fem_ranks > 1 and "fem" in progs:
        print("error: --fem-ranks > 1: the FEM program runs on one rank so far", file=sys.stderr)
        return 2
    out_dir = Path(args.out) if args.out else default_out_dir(case)
    out_dir.mkdir(parents=True, exist_ok=True)
    for stale in list(out_dir.glob(".summary.*.json")) + list(out_dir.glob(".timeseries.*.h5")):
        stale.unlink()
    progress = args.progress or case["output"]["progress"]
    if progress == "auto":
        # mpiexec pipes the ranks' output, so the ranks cannot see our terminal.
        progress = "bar" if sys.stderr.isatty() else "log"
    line = command(args.case, out_dir, args, progs, progress)
    print(" ".join(line), file=sys.stderr, flush=True)
    env = dict(os.environ)
    env.setdefault("NUMBA_THREADING_LAYER", "omp")
    if args.particle_ranks > 1:  # ranks x threads within the cores
        env.setdefault("NUMBA_NUM_THREADS", str(max(1, (os.cpu_count() or 1) // args.particle_ranks)))
    try:
        code = subprocess.run(line, env=env, timeout=args.timeout).returncode
    except subprocess.TimeoutExpired:
        code = 1
        print(f"error: the job did not end within {args.timeout} s and was stopped", file=sys.stderr)
    merge_timeseries(out_dir, progs)
    summary = merge_summaries(out_dir, progs, case, {
        "ranks": {"particle": args.particle_ranks if "particle" in progs else 0,
                  "fem": args.fem_ranks if "fem" in progs else 0},
        "command": line})
    if summary["status"] == "ok":
        summary = report(out_dir, case, summary)
        (out_dir / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
        if summary.get("plots"):
            print(f"plots: {out_dir / 'plots'}/ ({len(summary['plots'])} PNG)", file=sys.stderr)
    print(f"{summary['case']}: {summary['status']}"
          + (f" ({summary.get('error')})" if summary["status"] != "ok" else "")
          + f", {summary['steps']} steps, t = {summary['t_end']:.4g} s, wall {summary['wall_time_s']:.1f} s"
          + f"; results in {out_dir}/", file=sys.stderr)
    if summary["status"] != "ok":
        return 1
    return 0 if code == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
