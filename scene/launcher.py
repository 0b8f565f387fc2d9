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
import re
import shutil
import subprocess
import sys
from pathlib import Path

from .cli import checked_case
from .case import coupled, programs
from .effects import one_rank_effects
from .parts import program_parts
from .records import default_out_dir, merge_summaries, merge_timeseries
from .report import report

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_CASE = ROOT / "cases" / "default.toml"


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
        module = program_parts()[prog].program
        line += ["-n", str(ranks[prog]), sys.executable, "-m", "mpi4py", "-m", module, case_file,
                 "--out", str(out_dir), "--progress", progress]
        for o in args.overrides:
            line += ["--set", o]
        if args.restart:
            line += ["--restart", str(args.restart)]
    return line


# hydra's report of a rank that ended badly (killed, or exited without MPI_Finalize)
BAD_TERMINATION = re.compile(r"PID (\d+) RUNNING AT \S+\s*\n=\s*EXIT CODE: (\d+)")
EXIT_STRING = re.compile(r"EXIT STRING: (.+)")


def run_passing_through(line: list[str], env: dict, timeout: float | None) -> tuple[int | None, str]:
    """Run mpiexec with its output passed through as it comes; (exit code or None on timeout,
    the last 64 kB of its output, for ``explain_dead_rank``)."""
    import threading

    proc = subprocess.Popen(line, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    tail = bytearray()
    lock = threading.Lock()

    def pump(pipe, sink):
        for chunk in iter(lambda: os.read(pipe.fileno(), 65536), b""):
            sink.write(chunk)
            sink.flush()
            with lock:
                tail.extend(chunk)
                del tail[:-65536]

    threads = [threading.Thread(target=pump, args=(proc.stdout, sys.stdout.buffer), daemon=True),
               threading.Thread(target=pump, args=(proc.stderr, sys.stderr.buffer), daemon=True)]
    for t in threads:
        t.start()
    try:
        code = proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        code = None
    for t in threads:
        t.join(timeout=5)
    return code, tail.decode(errors="replace")


def explain_dead_rank(out_dir: Path, progs: list[str], tail: str) -> None:
    """Summary fragments for the programs that ended without one: stopped by the job's abort.

    When a program failed with a message (its fragment written), the others were
    stopped by its abort.  When a rank died without a word, mpiexec names its pid
    and exit code, and every rank's heartbeat (``scene.records.Heartbeat``) names
    its program and the last step it reached: the dead rank's program is told as
    dead, the others as stopped by mpiexec."""
    from .records import fragment_path, write_fragment

    missing = [p for p in progs if not fragment_path(out_dir, p).is_file()]
    if not missing:
        return
    beats = {}
    for path in Path(out_dir).glob(".alive.*.json"):
        try:
            beat = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
        program, rank = path.name.split(".")[2:4]
        beats[int(beat["pid"])] = (program, int(rank), beat)

    def reached(beat) -> str:
        return "before its first step" if beat["step"] < 0 else \
            f"after step {beat['step']} (t = {beat['t']:.6g} s)"

    def where(program) -> str:
        mine = [b for prog, _, b in beats.values() if prog == program]
        return f" {reached(mine[0])}" if mine else ""

    ended = [p for p in progs if p not in missing]  # those wrote why they failed; the job was aborted
    if ended:
        for program in missing:
            write_fragment(out_dir, program, {"program": program, "status": "failed", "error": (
                f"{program} side: stopped{where(program)} when the {ended[0]} program ended the job "
                "(its message says why)")})
        return
    found = BAD_TERMINATION.search(tail)
    if found is None:
        return
    pid, exit_code = int(found.group(1)), int(found.group(2))
    how = EXIT_STRING.search(tail)
    cause = how.group(1).strip() if how else f"exit code {exit_code}"
    victim = beats.get(pid)
    for program in missing:
        if victim is None:
            error = f"a rank of the job (pid {pid}) died ({cause}); the {program} program was stopped with it"
        elif victim[0] == program:
            error = (f"{program} side: rank {victim[1]} (pid {pid}) died ({cause}) {reached(victim[2])}, "
                     "without a message of its own (killed, or out of memory)")
        else:
            error = (f"{program} side: stopped by mpiexec{where(program)} when the {victim[0]} program's rank "
                     f"{victim[1]} died ({cause})")
        write_fragment(out_dir, program, {"program": program, "status": "failed", "error": error})


def remove_run_files(out_dir: Path) -> None:
    """The programs' per-rank files of a run (summary fragments, time-series parts, heartbeats)."""
    for stale in [*out_dir.glob(".summary.*.json"), *out_dir.glob(".timeseries.*.h5"), *out_dir.glob(".alive.*.json")]:
        stale.unlink()


def run_child(case_file, out_dir, sets=(), timeout: float | None = None) -> tuple[subprocess.CompletedProcess, float]:
    """Run a case as ``scripts/run`` does, in a child process, with ``--set`` overrides ``sets``
    and no progress bar (for study and benchmark scripts): (the finished process, wall time s)."""
    import time

    line = [sys.executable, "-m", "scene.launcher", str(case_file), "--out", str(out_dir), "--progress", "none"]
    for s in sets:
        line += ["--set", s]
    env = dict(os.environ)
    env.setdefault("NUMBA_THREADING_LAYER", "omp")
    start = time.monotonic()
    proc = subprocess.run(line, cwd=Path(__file__).resolve().parent.parent, env=env, capture_output=True,
                          text=True, timeout=timeout)
    return proc, time.monotonic() - start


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
    global_solves = one_rank_effects(case) if args.particle_ranks > 1 else []
    if global_solves:
        print(f"error: --particle-ranks > 1: effects.{global_solves[0]} solves one linear system over the whole "
              "fluid and runs on one rank; run with --particle-ranks 1", file=sys.stderr)
        return 2
    if args.particle_ranks > 1 and case.get("fluid") is None and case.get("coupling") is None:
        print("error: --particle-ranks > 1: this case has no fluid to split among ranks", file=sys.stderr)
        return 2
    if args.restart and not coupled(case) and progs != ["particle"]:
        print("error: --restart continues coupled runs and runs of the particle program alone; this case "
              "runs the FEM program alone", file=sys.stderr)
        return 2
    if args.fem_ranks > 1 and "fem" in progs:
        print("error: --fem-ranks > 1: the FEM program runs on one rank so far", file=sys.stderr)
        return 2
    out_dir = Path(args.out) if args.out else default_out_dir(case)
    created = not out_dir.exists()
    out_dir.mkdir(parents=True, exist_ok=True)
    remove_run_files(out_dir)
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
    code, tail = run_passing_through(line, env, args.timeout)
    if code == 2:  # a program refused the case at set-up (it said why): nothing written
        if created:
            shutil.rmtree(out_dir, ignore_errors=True)
        else:                  # an existing folder: the heartbeats the ranks wrote before refusing go
            remove_run_files(out_dir)
        return 2
    if code is None:
        code = 1
        print(f"error: the job did not end within {args.timeout} s and was stopped", file=sys.stderr)
    elif code != 0:
        explain_dead_rank(out_dir, progs, tail)
    merge_timeseries(out_dir, progs)
    summary = merge_summaries(out_dir, progs, case, {
        "ranks": {"particle": args.particle_ranks if "particle" in progs else 0,
                  "fem": args.fem_ranks if "fem" in progs else 0},
        "command": line})
    if summary["status"] in ("ok", "leaked"):
        summary = report(out_dir, case, summary)
        (out_dir / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
        if summary.get("plots"):
            print(f"plots: {out_dir / 'plots'}/ ({len(summary['plots'])} PNG)", file=sys.stderr)
    print(f"{summary['case']}: {summary['status']}"
          + (f" ({summary.get('error')})" if summary["status"] == "failed" else "")
          + (f" ({leak_line(summary)})" if summary["status"] == "leaked" else "")
          + f", {summary['steps']} steps, t = {summary['t_end']:.4g} s, wall {summary['wall_time_s']:.1f} s"
          + f"; results in {out_dir}/", file=sys.stderr)
    if summary["status"] == "leaked":
        return LEAKED if code == 0 else 1
    if summary["status"] != "ok":
        return 1
    return 0 if code == 0 else 1


LEAKED = 3  # the exit code of a run that went on past a leak ([watch] leak = "report")


def leak_line(summary: dict) -> str:
    leak = summary["particle"]["watch"]["outside_walls"]["first_leak"]
    return (f"{leak['count']} {leak['set']} particles outside the walls from t = {leak['time_s']:.4g} s on, "
            f"at most {max(summary['particle']['watch']['outside_walls']['max'].values())}; see particle.watch")


if __name__ == "__main__":
    sys.exit(main())
