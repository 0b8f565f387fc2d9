"""What a run's self-watch costs (``particle_code/watch.py``): ms per sample against ms per step.

    .venv/bin/python scripts/bench_watch.py [--repeat 20]

For shipped cases at their own resolution (and the SPHERIC dam break at two): the
particle count, the wall cells, the time of one watch sample (particles outside the
walls by ray parity or the containers, the density range, non-finite values), the
time of one step, and their ratio: what a measurement costs.  A run measures at
most every ``RunWatch.EVERY`` = 20 steps (the probe samples in between hold the last
values), so its cost in a run is at most a twentieth of the ratio; the column lists
are rebuilt only when walls move.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CASES = [("dam_break_2d", []), ("sph_ww_hydrostatic_cylinder", []), ("dam_break_3d", []),
         ("spheric_dam_break", ["fluid.spacing=0.04"]), ("spheric_dam_break", ["fluid.spacing=0.025"]),
         ("dem_sand_cushion", [])]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=20, help="samples and steps timed per case")
    args = ap.parse_args()
    from particle_code.program import Simulation
    from scene.case import load_case

    print("| case | particles | wall cells | against | one measurement (ms) | step (ms) | measurement / step |")
    print("|---|---|---|---|---|---|---|")
    for name, sets in CASES:
        case = load_case(ROOT / "cases" / f"{name}.toml", sets)
        sim = Simulation(case)
        sim.advance()
        sim.watch.measure(sim.state)  # compiled, column lists made
        start = time.perf_counter()
        for _ in range(args.repeat):
            sim.watch.measure(sim.state)
        sample = (time.perf_counter() - start) / args.repeat
        start = time.perf_counter()
        for _ in range(args.repeat):
            sim.advance()
        step = (time.perf_counter() - start) / args.repeat
        count = sum(p.count for p in sim.state.particle_sets())
        cells = 0 if sim.state.walls is None else len(sim.state.walls.cells)
        label = name + (f" ({', '.join(sets)})" if sets else "")
        print(f"| {label} | {count:,} | {cells:,} | {sim.watch.against or 'not checked'} | {sample * 1e3:.2f} | "
              f"{step * 1e3:.1f} | {sample / step:.2%} |", flush=True)


if __name__ == "__main__":
    main()
