"""Command-line entry shared by the two programs: arguments, case checking, exit codes.

Exit codes (the run contract): 0 ok, 2 bad input (nothing written), 1 failure
during the run (``summary.json`` says ``failed`` and why).
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from .case import coupled, load_case
from .records import default_out_dir
from .schema import CaseError


def program_arguments(prog: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog)
    p.add_argument("case", help="case file (TOML)")
    p.add_argument("--out", default=None, help="results folder (default results/<case name>)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a case value, e.g. --set fluid.spacing=0.01 (repeatable)")
    p.add_argument("--progress", default=None, choices=("auto", "bar", "log", "none"),
                   help="progress display (default: output.progress of the case)")
    p.add_argument("--restart", default=None, metavar="DIR",
                   help="continue a coupled run from the checkpoint in DIR/checkpoint/")
    return p


def checked_case(path: str, overrides: list[str]) -> dict:
    """The checked case, or exit 2 with the message on stderr."""
    try:
        return load_case(path, overrides)
    except CaseError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)


def mpi_world():
    """MPI.COMM_WORLD when this process is one of several ranks of an mpiexec job, else None
    (so a one-rank run never initialises MPI)."""
    size = os.environ.get("PMI_SIZE") or os.environ.get("OMPI_COMM_WORLD_SIZE") or "1"
    if int(size) <= 1:
        return None
    from mpi4py import MPI

    return MPI.COMM_WORLD


def program_main(program: str, run_case, argv=None) -> int:
    args = program_arguments(f"python -m {program}_code").parse_args(argv)
    case = checked_case(args.case, args.overrides)
    out_dir = Path(args.out) if args.out else default_out_dir(case)
    out_dir.mkdir(parents=True, exist_ok=True)
    progress = args.progress or case["output"]["progress"]
    if args.restart and not coupled(case) and program != "particle":
        print(f"error: --restart continues coupled runs and the particle program alone, not the {program} "
              "program alone", file=sys.stderr)
        return 2
    world = mpi_world()
    try:
        code = run_case(case, out_dir, progress, Path(args.restart) if args.restart else None)
    except CaseError as err:  # bad input only the set-up could see (a time step above the stability limit)
        print(f"error: {err}", file=sys.stderr, flush=True)
        if world is not None and world.size > 1:
            world.Abort(2)  # the partner program and the other ranks end too
        return 2
    if not coupled(case) and (world is None or world.rank == 0):
        # run alone (not through scripts/run): the program's results are the run's
        from .records import merge_summaries, merge_timeseries

        merge_timeseries(out_dir, [program])
        merge_summaries(out_dir, [program], case)
    return code
