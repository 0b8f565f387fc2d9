"""Benchmark of the coupling layer: cost of one exchange and its share of a coupled step.

    scripts/run is not needed:  .venv/bin/python scripts/bench_coupling.py [--case CASE]

1. Time per exchange (FORCES 3V values one way, MOTION 6V values back, headers,
   finiteness checks: exactly what a coupling step sends) against the number of
   interface vertices V = 1e2 .. 1e5, between two programs of one MPMD job.
2. The coupled case (default: cases/coupled_tank_prescribed_load.toml) run
   through the launcher: wall time per coupling step, and the share of it that
   the exchange of its interface size costs.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SIZES = (100, 1000, 10_000, 100_000)
REPEAT = 200


def exchange_loop(role: str) -> None:
    """One side of the ping-pong (run under mpiexec by ``main``)."""
    from coupling.link import FORCES, MOTION, connect

    link = connect("particle" if role == "particle" else "fem", timeout=60.0)
    results = []
    for nv in SIZES:
        link.payload_size = {FORCES: 3 * nv, MOTION: 6 * nv}
        forces, motion = np.random.rand(3 * nv), np.random.rand(6 * nv)
        repeat = max(20, REPEAT * 1000 // max(nv, 1000))
        start = 0.0
        for step in range(repeat + 5):
            if step == 5:  # warm-up done
                start = time.perf_counter()
            t = (step + 1) * 1e-3
            if role == "particle":
                link.send(FORCES, step, t, forces)
                link.receive(MOTION, step, t, motion)
            else:
                link.receive(FORCES, step, t, forces)
                link.send(MOTION, step, t, motion)
        results.append((nv, (time.perf_counter() - start) / repeat))
    if role == "particle":
        print(json.dumps(results))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--role", choices=("particle", "fem"))
    ap.add_argument("--case", default=str(ROOT / "cases" / "coupled_tank_prescribed_load.toml"))
    args = ap.parse_args()
    if args.role:
        exchange_loop(args.role)
        return
    mpiexec = str(Path(sys.executable).parent / "mpiexec")
    me = [sys.executable, "-m", "mpi4py", __file__]
    line = [mpiexec, "-n", "1", *me, "--role", "particle", ":", "-n", "1", *me, "--role", "fem"]
    out = subprocess.run(line, capture_output=True, text=True, cwd=ROOT, timeout=600, check=True)
    per_exchange = dict(json.loads(out.stdout.strip().splitlines()[-1]))
    print("exchange between the two programs (FORCES 3V out, MOTION 6V back)")
    print(f"{'vertices':>10} {'floats':>10} {'time/exchange ms':>18} {'MB/s':>10}")
    for nv, sec in per_exchange.items():
        mb = 9 * nv * 8 / 1e6
        print(f"{nv:>10d} {9 * nv:>10d} {sec * 1e3:>18.3f} {mb / sec:>10.0f}")

    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_THREADING_LAYER="omp")
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "scene.launcher", args.case, "--out", tmp, "--progress", "none"],
                       cwd=ROOT, env=env, check=True, capture_output=True, timeout=1800)
        total = time.perf_counter() - start
        s = json.loads((Path(tmp) / "summary.json").read_text())
    steps = s["particle"]["coupling"]["steps"]
    nv = s["particle"]["coupling"]["interface_vertices"]
    sizes = np.array(list(per_exchange))
    cost = float(np.interp(np.log(nv), np.log(sizes), list(per_exchange.values())))
    fem = s["fem"]["structure"]
    # staggered: the particle side's loop time holds both programs' work and the exchanges
    step_time = s["particle"]["wall_time_s"] / steps
    print()
    print(f"coupled case {s['case']}: {steps} coupling steps, {nv} interface vertices, "
          f"{fem['dof']} structural DOF, job wall time {total:.1f} s (with start-up)")
    print(f"{'per coupling step':>28}: {step_time * 1e3:.2f} ms "
          f"(structure solve {fem['solve_wall_time_s'] / steps * 1e3:.2f} ms)")
    print(f"{'exchange of that size':>28}: {cost * 1e3:.3f} ms = {100 * cost / step_time:.2f} % of the step")


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    main()
