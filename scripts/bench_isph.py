"""Benchmark of projection ISPH against WCSPH: the 2D dam break of ``cases/dam_break_2d.toml``, three sizes.

    NUMBA_NUM_THREADS=1 python scripts/bench_isph.py [--sizes 1e4 3e4 1e5] [--steps 20] [--start 0.3]
                                                     [--schemes wcsph isph/jacobi isph/amg]

Each run is a fresh process on the dam break with ``fluid.spacing`` set for the size,
advanced to ``--start`` seconds (the collapsing column, past the first 0.1 s of the
start at rest; not timed) and then timed over ``--steps`` steps.  Per run: particles
(fluid + wall), ms per step, the ISPH split into predictor (free-surface sums and
source term), assembly, solve and corrector, solves per step (a step solves again while
its dry wall set changes), Krylov iterations per solve, the mean step, and the time per
simulated second (ms/step / dt).  ISPH runs with the Jacobi and the multigrid (pyamg)
preconditioner; WCSPH is ``cases/dam_break_2d.toml`` itself.  Compilation is not timed
(the numba cache is warmed by a first short run).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

WCSPH = ROOT / "cases" / "dam_break_2d.toml"
ISPH = ROOT / "cases" / "isph_dam_break_2d.toml"
COLUMN_AREA = 0.3 * 0.6          # m^2: the dam break's water column


def run(scheme: str, n_target: float, steps: int, start: float, preconditioner: str) -> dict:
    from tests.sph import harness

    dp = (COLUMN_AREA / n_target) ** 0.5
    overrides = [f"fluid.spacing={dp:.6g}", "output.probe_interval=1.0"]
    if scheme == "isph":
        overrides.append(f"effects.projection.preconditioner={preconditioner}")
    sim = harness.simulation(ISPH if scheme == "isph" else WCSPH, overrides)
    harness.run_until(sim, start)
    rec = sim.state.pressure_solve
    before = (dict(rec.seconds), rec.solves, rec.total_iterations) if rec is not None else None
    t0, s0 = sim.state.t, sim.state.steps
    clock = time.perf_counter()
    for _ in range(steps):
        sim.advance()
    wall = time.perf_counter() - clock
    n_steps = sim.state.steps - s0
    dt = (sim.state.t - t0) / n_steps
    out = {"scheme": scheme if scheme == "wcsph" else f"isph/{preconditioner}", "fluid": sim.state.fluid.count,
           "walls": sim.state.boundary.count, "ms_step": 1e3 * wall / n_steps, "dt": dt,
           "s_per_sim_s": wall / n_steps / dt}
    if rec is not None:
        out.update({part: 1e3 * (rec.seconds[part] - before[0][part]) / n_steps for part in rec.seconds})
        solves = rec.solves - before[1]
        out["solves_step"] = solves / n_steps
        out["its_solve"] = (rec.total_iterations - before[2]) / max(solves, 1)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=float, nargs="+", default=[1e4, 3e4, 1e5])
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--start", type=float, default=0.3, help="s of flow before the timed steps")
    ap.add_argument("--schemes", nargs="+", default=["wcsph", "isph/jacobi", "isph/amg"],
                    help="wcsph, isph/jacobi, isph/amg")
    ap.add_argument("--one", nargs=3, help=argparse.SUPPRESS)   # scheme size preconditioner: one run, JSON out
    args = ap.parse_args()
    if args.one:
        scheme, size, pre = args.one
        print(json.dumps(run(scheme, float(size), args.steps, args.start, pre)))
        return
    rows = []
    configs = [(name.split("/")[0], (name.split("/") + ["jacobi"])[1]) for name in args.schemes]
    for size in args.sizes:
        for scheme, pre in configs:
            cmd = [sys.executable, __file__, "--one", scheme, str(size), pre, "--steps", str(args.steps),
                   "--start", str(args.start)]
            done = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
            if done.returncode != 0:
                print(f"{scheme}/{pre} at {size:g}: failed\n{done.stderr[-2000:]}", file=sys.stderr)
                continue
            rows.append(json.loads(done.stdout.strip().splitlines()[-1]))
            r = rows[-1]
            print(f"{r['scheme']:12s} {r['fluid']:7d} fluid {r['ms_step']:8.1f} ms/step  dt {r['dt']:.2e} s  "
                  f"{r['s_per_sim_s']:8.1f} s per simulated s", flush=True)
    print()
    print("| scheme | fluid | walls | ms/step | predictor | assembly | solve | corrector | solves/step | "
          "iterations/solve | dt (s) | s per simulated s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        isph = "predictor" in r
        parts = " | ".join(f"{r[k]:.1f}" if isph else "-" for k in ("predictor", "assembly", "solve", "corrector"))
        extra = f"{r['solves_step']:.2f} | {r['its_solve']:.0f}" if isph else "- | -"
        print(f"| {r['scheme']} | {r['fluid']} | {r['walls']} | {r['ms_step']:.1f} | {parts} | {extra} | "
              f"{r['dt']:.2e} | {r['s_per_sim_s']:.1f} |")


if __name__ == "__main__":
    main()
