"""Benchmark of the weakly compressible SPH core: 3D dam break, both kernels, three sizes.

    NUMBA_NUM_THREADS=2 python scripts/bench_sph.py [--sizes 2e4 1e5 3e5] [--steps 20]

Prints per run: particles (fluid + wall), neighbours per particle, time per step,
particle-steps/s, pair interactions/s, peak memory per particle (peak resident size
of the run's own process: each run is a fresh process) and the split
between neighbour search, density, pressure, forces, walls and integration.
Every size runs on all of numba's threads (NUMBA_NUM_THREADS), also below the
one-thread threshold of small production runs (``particle_code.sph.pairs.SERIAL_BELOW``).
The first steps (compilation) are excluded from the timings.  The run starts at
rest, so the Verlet pair lists are rebuilt in few of the timed steps ("builds");
"ms/build" is the cost of one rebuild (neighbour search), which a developed flow
pays every few steps (``--skin 0`` rebuilds every step).
"""
from __future__ import annotations

import argparse
import resource
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))



def case_text(n_target: float, kernel: str) -> tuple[str, float]:
    # SPHERIC-like tank 3.22 x 1.0 x 1.0 (scaled down), water column 1.228 x 1.0 x 0.55.
    vol = 1.228 * 1.0 * 0.55
    dp = (vol / n_target) ** (1 / 3)
    return f"""
[case]
dimension = 3
[time]
end = 10.0
[fluid]
spacing = {dp}
smoothing_ratio = 1.3
kernel = "{kernel}"
expected_max_speed = 4.0
[[fluid.regions]]
shape = "box"
min = [1.992, 0.0, 0.0]
max = [3.22, 1.0, 0.55]
[effects.gravity]
[effects.fluid_neighbours]
[effects.continuity_density]
[effects.delta_sph]
[effects.tait_eos]
[effects.pressure_gradient]
[effects.artificial_viscosity]
[effects.leapfrog]
[effects.particle_walls]
[[effects.particle_walls.regions]]
shape = "container"
min = [0.0, 0.0, 0.0]
max = [3.22, 1.0, 1.0]
""", dp


def run(n_target: float, kernel: str, steps: int, warm: int = 3, skin: float | None = None) -> dict:
    import tempfile

    import numba

    from particle_code.program import Simulation

    text, dp = case_text(n_target, kernel)
    with tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False) as fh:
        fh.write(text)
    sim = Simulation.from_file(fh.name, [] if skin is None else [f"effects.fluid_neighbours.skin={skin}"])
    # all threads at every size (a run below pairs.SERIAL_BELOW would use one), so the sizes compare
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    for _ in range(warm):
        sim.advance()
    base = dict(sim.step.wall_time)
    wall0 = sim.state.sph.boundary.wall_time
    builds0, build_t0 = sim.state.sph.builds, sim.state.sph.build_time
    t0 = time.perf_counter()
    pairs = 0
    for _ in range(steps):
        sim.advance()
        ctx = sim.state.sph
        pairs += ctx.ff.count + ctx.fb.count
    el = time.perf_counter() - t0
    n = sim.state.fluid.count
    nb = sim.state.boundary.count
    split = {}
    for name, w in sim.step.wall_time.items():
        phase = "walls" if name == "particle_walls" else sim.step.entry_phase[name]
        split[phase] = split.get(phase, 0.0) + (w - base[name]) / steps
    walls_extra = (ctx.boundary.wall_time - wall0) / steps
    split["walls"] = split.get("walls", 0.0) + walls_extra
    split["forces"] -= walls_extra  # the extrapolation ran inside the first force effect
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    ctx = sim.state.sph
    builds = ctx.builds - builds0
    # The run starts at rest, so the Verlet lists are rarely rebuilt in these steps;
    # the cost of one build is reported apart so a developed flow can be judged.
    ctx_build = (ctx.build_time - build_t0) / builds if builds else float("nan")
    if not builds:
        t = time.perf_counter()
        sim.step.by_phase["neighbours"][0].build(ctx, sim.state.fluid, ctx.boundary)
        ctx_build = time.perf_counter() - t
    return {"kernel": kernel, "fluid": n, "builds": builds, "build_s": ctx_build, "wall": nb, "nbrs": pairs / steps / n,
            "step_s": el / steps,
            "pps": n * steps / el, "pairs_s": pairs / el, "mem_B": peak / (n + nb), "split": split}


def main() -> None:
    import json
    import subprocess

    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=float, nargs="+", default=[2e4, 1e5, 3e5])
    ap.add_argument("--kernels", nargs="+", default=["wendland_c2", "morris_quintic"])
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--skin", type=float, default=None,
                    help="Verlet skin (fraction of the support); 0 = rebuild every step")
    ap.add_argument("--one", action="store_true", help=argparse.SUPPRESS)   # a single run, JSON out
    a = ap.parse_args()
    if a.one:
        print(json.dumps(run(a.sizes[0], a.kernels[0], a.steps, skin=a.skin)))
        return
    print(f"{'kernel':15s} {'fluid':>8s} {'wall':>7s} {'nbr/p':>6s} {'s/step':>8s} {'p-steps/s':>10s} "
          f"{'pairs/s':>9s} {'B/part':>7s} {'builds':>6s} {'ms/build':>8s}  split ms/step")
    for kernel in a.kernels:
        for size in a.sizes:
            line = [sys.executable, __file__, "--one", "--sizes", str(size), "--kernels", kernel,
                    "--steps", str(a.steps)] + ([] if a.skin is None else ["--skin", str(a.skin)])
            r = json.loads(subprocess.run(line, check=True, capture_output=True, text=True).stdout.splitlines()[-1])
            sp = " ".join(f"{k}={1e3 * v:.1f}" for k, v in r["split"].items())
            print(f"{r['kernel']:15s} {r['fluid']:8d} {r['wall']:7d} {r['nbrs']:6.1f} {r['step_s']:8.4f} "
                  f"{r['pps']:10.3g} {r['pairs_s']:9.3g} {r['mem_B']:7.0f} {r['builds']:6d} "
                  f"{1e3 * r['build_s']:8.1f}  {sp}",
                  flush=True)


if __name__ == "__main__":
    main()
