"""Benchmark of the coupling layer: cost of one exchange and its share of a coupled step.

    scripts/run is not needed:  .venv/bin/python scripts/bench_coupling.py [--case CASE]

1. Time per exchange (FORCES 3V values one way, MOTION 6V values back, headers,
   finiteness checks: exactly what a coupling step sends) against the number of
   interface vertices V = 1e2 .. 1e5, between two programs of one MPMD job.
2. The coupled case (default: cases/coupled_tank_prescribed_load.toml) run
   through the launcher: wall time per coupling step, and the share of it that
   the exchange of its interface size costs.
3. ``--schemes``: the staggered and the implicit schemes (Aitken, IQN-ILS) on
   the water-box panel (3200 particles at the case's dt_c and at 1 ms with the
   steel panel; 1.1e5 particles at 1 ms) and on the default roof-impact tank:
   time per coupling step split into fluid, structure, save/restore, the
   quasi-Newton algebra and the messages (exchanges x the measured cost of one
   at that interface size), and the coupling layer's share (messages +
   save/restore + algebra) of the step.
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


PANEL = ROOT / "cases" / "fsi_water_box_panel.toml"
SCHEME_RUNS = [  # (label, case, --set overrides)
    ("panel 3200 p., dt_c 0.25 ms", PANEL, ["time.end=0.05"]),
    ("panel 3200 p., dt_c 1 ms", PANEL, ["time.end=0.1", "coupling.dt=1e-3", "output.probe_interval=1e-3"]),
    ("panel 1.1e5 p., dt_c 1 ms", PANEL, ["time.end=0.003", "coupling.dt=1e-3", "output.probe_interval=1e-3",
                                          "fluid.spacing=0.006", "walls[1].spacing=0.006"]),
    ("tank (default case)", ROOT / "cases" / "default.toml", ["time.end=0.08"]),
]
SCHEME_SETS = {"staggered": [], "aitken": ["coupling.scheme=implicit", "coupling.acceleration=aitken"],
               "iqn-ils": ["coupling.scheme=implicit", "coupling.acceleration=iqn-ils"]}


def scheme_costs(per_exchange: dict) -> None:
    """Part 3 of the module doc: one table row per run."""
    from scene.launcher import run_child

    sizes = np.array(list(per_exchange))
    print()
    print("coupled step by scheme (ms per coupling step; coupling = messages + save/restore + algebra)")
    print(f"{'case':>28} {'scheme':>9} {'passes':>6} {'step':>9} {'fluid':>9} {'structure':>9} "
          f"{'save/rest':>9} {'algebra':>8} {'messages':>8} {'coupling %':>10}")
    for label, case, sets in SCHEME_RUNS:
        for scheme, extra in SCHEME_SETS.items():
            with tempfile.TemporaryDirectory() as tmp:
                run_child(case, tmp, ["structure.snapshots=false", *sets, *extra], timeout=3600)
                s = json.loads((Path(tmp) / "summary.json").read_text())
            if s.get("status") != "ok":
                print(f"{label:>28} {scheme:>9} failed: {s.get('error', '')[:80]}")
                continue
            pc, fc = s["particle"]["coupling"], s["fem"]["coupling"]
            steps = pc["steps"]
            passes = fc.get("total_iterations", steps)
            cost = float(np.interp(np.log(pc["interface_vertices"]), np.log(sizes), list(per_exchange.values())))
            step = s["particle"]["wall_time_s"] / steps
            fluid = (s["particle"]["wall_time_s"] - pc["exchange_wall_time_s"] - pc["rollback_wall_time_s"]) / steps
            structure = s["fem"]["structure"]["solve_wall_time_s"] / steps
            rollback = (pc["rollback_wall_time_s"] + s["fem"]["structure"]["rollback_wall_time_s"]) / steps
            algebra = fc.get("algebra_wall_time_s", 0.0) / steps
            messages = cost * passes / steps
            share = 100 * (messages + rollback + algebra) / step
            print(f"{label:>28} {scheme:>9} {passes / steps:6.2f} {step * 1e3:9.2f} {fluid * 1e3:9.2f} "
                  f"{structure * 1e3:9.2f} {rollback * 1e3:9.3f} {algebra * 1e3:8.3f} {messages * 1e3:8.3f} "
                  f"{share:10.2f}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--role", choices=("particle", "fem"))
    ap.add_argument("--case", default=str(ROOT / "cases" / "coupled_tank_prescribed_load.toml"))
    ap.add_argument("--schemes", action="store_true", help="part 3: the cost of the implicit schemes")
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
    if args.schemes:
        scheme_costs(per_exchange)


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    main()
