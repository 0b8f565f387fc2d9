"""This project against PySPH on PySPH's own 3D dam break (``dam_break_3d``), same dx, same end time.

    NUMBA_NUM_THREADS=2 python scripts/bench_vs_peers.py [--dx 0.022] [--end 0.1] [--threads 2]
        [--sizes 2e4 1e5 3e5] [--scaling-steps 20] [--with-pysph] [--pysph-venv DIR]

Part 1, the race: ``cases/dam_break_3d.toml`` (PySPH's geometry: tank 3.22 x 1 x 1 m,
column 1.228 x 1 x 0.55 m, obstacle; Wendland C2, h = 1.3 dx, c0 = 32.85 m/s) to
``--end`` in a fresh process, and with ``--with-pysph`` PySPH's example itself
(``python -m pysph.examples.dam_break_3d --openmp``; PySPH installed from PyPI into a
throwaway virtual environment, ``--pysph-venv``, on first use).  Printed per code:
fluid / wall particles, neighbours per fluid particle (within the kernel support),
steps, force evaluations (PySPH's predictor-corrector evaluates twice a step; this
project's symplectic step once), wall time of the time loop (set-up and compilation
excluded for both: PySPH's "Run took", our loop), wall time per simulated second,
us per particle-step (fluid particles), pair interactions per second (fluid-fluid and
fluid-wall pairs within the support, times force evaluations, per second: the count
DualSPHysics reports), and the ratio PySPH / this project.

Part 2, the growth: the same geometry at ``--sizes`` fluid particles (dx from the
column volume), ``--scaling-steps`` steps from rest after three warm-up steps, each
in a fresh process: us per particle-step, listed pairs per second, neighbour-list
build time (a developed flow rebuilds every few steps; a start from rest rarely
does, so one build is timed apart), and memory per particle: the particle fields,
the pair lists, and the growth of the process's peak resident size over its size
before the scene was built (the kernels already loaded by a small scene), all in bytes
per (fluid + wall) particle.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
CASE = ROOT / "cases" / "dam_break_3d.toml"
COLUMN = 1.228 * 1.0 * 0.55      # m^3, the water column of dam_break_3d


def _peak_bytes() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def _resident_bytes() -> int:
    return int(Path("/proc/self/statm").read_text().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def _pairs_within_support(x, ctx) -> int:
    """Listed pairs of the fluid at ``x`` closer than the kernel support (the lists also hold the Verlet skin)."""
    import numpy as np

    from particle_code.sph.probes import _min_image

    total = 0
    for xs, pl in ((x, ctx.ff), (ctx.boundary.pset["position"], ctx.fb)):
        i = np.repeat(np.arange(x.shape[0]), np.diff(pl.start))
        d = _min_image(x[i] - xs[pl.pairs], ctx.period)
        total += int(np.count_nonzero(np.einsum("ij,ij->i", d, d) < ctx.fl.support ** 2))
    return total


def run_ours(overrides: list[str], steps: int | None) -> dict:
    """One run of the dam break in this process: to time.end, or ``steps`` steps after 3 warm-up steps."""
    import numba

    from particle_code.program import Simulation

    # a small scene first loads every kernel, so that the growth below is the scene's own memory
    small = Simulation.from_file(CASE, ["fluid.spacing=0.1", "output.progress=none"])
    small.advance()
    ctx = small.state.sph
    small.step.by_phase["neighbours"][0].build(ctx, small.state.fluid, ctx.boundary)   # a rebuild's kernels too
    del small, ctx
    before = _resident_bytes()
    sim = Simulation.from_file(CASE, overrides + ["output.progress=none"])
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    state = sim.state
    sim.advance()                       # compiles (or loads) every kernel: not timed
    warm = 3 if steps is not None else 1
    for _ in range(warm - 1):
        sim.advance()
    ctx = state.sph
    builds0, build_t0 = ctx.builds, ctx.build_time
    t_start, steps0 = state.t, state.steps
    listed = 0
    t0 = time.perf_counter()
    end = sim.case["time"]["end"]
    while (steps is None and state.t < end * (1 - 1e-12)) or (steps is not None and state.steps - steps0 < steps):
        dt = sim.time_step()
        if steps is None:
            dt = min(dt, end - state.t)
        sim.advance(dt)
        listed += ctx.ff.count + ctx.fb.count
    wall = time.perf_counter() - t0
    peak = _peak_bytes()                # before the diagnostics below, which allocate per pair
    done = state.steps - steps0
    within = _pairs_within_support(state.fluid["position"], ctx)
    n, nb = state.fluid.count, state.boundary.count
    builds = ctx.builds - builds0
    if builds:
        build_s = (ctx.build_time - build_t0) / builds
    else:
        t = time.perf_counter()
        sim.step.by_phase["neighbours"][0].build(ctx, state.fluid, ctx.boundary)
        build_s = time.perf_counter() - t
    fields = sum(a.nbytes for p in (state.fluid, state.boundary) for a in p.arrays.values())
    lists = sum(pl.start.nbytes + pl.pairs.nbytes for pl in (ctx.ff, ctx.fb, ctx.bf))
    return {"code": "this project", "fluid": n, "wall": nb, "nbrs": within / n, "steps": done,
            "evaluations": done, "wall_s": wall, "sim_s": state.t - t_start, "pairs_per_eval": within,
            "listed_pairs_s": listed / wall, "builds": builds, "build_s": build_s,
            "fields_B": fields / (n + nb), "lists_B": lists / (n + nb),
            "rss_growth_B": (peak - before) / (n + nb),
            "threads": numba.get_num_threads()}


def _subprocess_ours(overrides: list[str], steps: int | None, threads: int) -> dict:
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
    line = [sys.executable, __file__, "--one", json.dumps({"overrides": overrides, "steps": steps})]
    out = subprocess.run(line, check=True, capture_output=True, text=True, env=env, cwd=ROOT)
    return json.loads(out.stdout.splitlines()[-1])


def _peer_env(**extra) -> dict:
    """The environment of a peer's process: without this project on the path."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env.update(extra)
    return env


def ensure_pysph(venv: Path) -> Path:
    """A virtual environment with PySPH from PyPI (built on first use; several minutes)."""
    python = venv / "bin" / "python"
    stamp = venv / ".pysph-installed"
    if not stamp.exists():
        print(f"installing PySPH into {venv} (first use) ...", file=sys.stderr, flush=True)
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, env=_peer_env())
        pip = [str(python), "-m", "pip", "install", "--quiet"]
        for packages in (["--upgrade", "pip", "setuptools", "wheel"],
                         ["numpy", "cython", "mako", "pytools", "beaker", "cyarray", "compyle", "h5py"],
                         ["--no-build-isolation", "pysph"]):
            subprocess.run(pip + packages, check=True, env=_peer_env())
        stamp.touch()
    return python


_COUNT = """
import glob, json, sys
from pysph.solver.utils import load
files = sorted(glob.glob(sys.argv[1] + "/*_[0-9]*.hdf5") + glob.glob(sys.argv[1] + "/*_[0-9]*.npz"),
               key=lambda f: int(f.rsplit("_", 1)[1].split(".")[0]))
d = load(files[-1])
a = d["arrays"]
print(json.dumps({"count": int(d["solver_data"]["count"]), "t": float(d["solver_data"]["t"]),
                  "fluid": int(a["fluid"].get_number_of_particles()),
                  "wall": sum(int(a[k].get_number_of_particles()) for k in a if k != "fluid")}))
"""


def run_pysph(python: Path, dx: float, end: float, threads: int) -> dict:
    with tempfile.TemporaryDirectory() as out:
        env = _peer_env(OMP_NUM_THREADS=str(threads))
        cmd = [str(python), "-m", "pysph.examples.dam_break_3d", "--openmp", "--dx", str(dx), "--tf", str(end),
               "--pfreq", "100000000", "-d", out, "-q"]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
        total = time.perf_counter() - t0
        if proc.returncode != 0:
            raise RuntimeError(f"PySPH failed:\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}")
        info = json.loads(next(Path(out).glob("*.info")).read_text())
        run_s = float(info["cpu_time"])
        counted = json.loads(subprocess.run([str(python), "-c", _COUNT, out], check=True, capture_output=True,
                                            text=True, env=_peer_env()).stdout.splitlines()[-1])
    m = re.search(r"Setup took: ([\d.]+)", proc.stdout + proc.stderr)
    return {"code": "PySPH", "fluid": counted["fluid"], "wall": counted["wall"], "nbrs": float("nan"),
            "steps": counted["count"], "evaluations": 2 * counted["count"], "wall_s": run_s,
            "sim_s": counted["t"], "pairs_per_eval": float("nan"), "total_s": total,
            "setup_s": float(m.group(1)) if m else float("nan"), "threads": threads}


def race_table(rows: list[dict]) -> None:
    print(f"\n{'code':14s} {'fluid':>7s} {'wall':>7s} {'nbr/p':>6s} {'steps':>6s} {'evals':>6s} {'wall s':>8s} "
          f"{'s/sim s':>8s} {'us/p-step':>9s} {'pairs/s':>9s}")
    for r in rows:
        ups = r["wall_s"] / (r["fluid"] * r["steps"]) * 1e6
        pairs = r["pairs_per_eval"] * r["evaluations"] / r["wall_s"]
        print(f"{r['code']:14s} {r['fluid']:7d} {r['wall']:7d} {r['nbrs']:6.1f} {r['steps']:6d} {r['evaluations']:6d} "
              f"{r['wall_s']:8.1f} {r['wall_s'] / r['sim_s']:8.0f} {ups:9.2f} {pairs:9.3g}")
    if len(rows) == 2:
        ours, peer = rows
        print(f"PySPH / this project, wall time per simulated second: "
              f"{(peer['wall_s'] / peer['sim_s']) / (ours['wall_s'] / ours['sim_s']):.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dx", type=float, default=0.022, help="particle spacing (m), PySPH's --dx")
    ap.add_argument("--end", type=float, default=0.1, help="simulated time (s)")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--sizes", type=float, nargs="*", default=[2e4, 1e5, 3e5],
                    help="fluid particle counts of the growth runs (none: skip)")
    ap.add_argument("--scaling-steps", type=int, default=20)
    ap.add_argument("--with-pysph", action="store_true", help="also run PySPH (installed on first use)")
    ap.add_argument("--pysph-venv", type=Path, default=Path(tempfile.gettempdir()) / "pysph-venv")
    ap.add_argument("--one", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.one:
        spec = json.loads(a.one)
        print(json.dumps(run_ours(spec["overrides"], spec["steps"])))
        return
    rows = [_subprocess_ours([f"fluid.spacing={a.dx}", f"time.end={a.end}"], None, a.threads)]
    if a.with_pysph:
        rows.append(run_pysph(ensure_pysph(a.pysph_venv), a.dx, a.end, a.threads))
    race_table(rows)
    if a.sizes:
        print(f"\ngrowth: {a.scaling_steps} steps from rest, {a.threads} threads")
        print(f"{'fluid':>8s} {'wall':>7s} {'nbr/p':>6s} {'us/p-step':>9s} {'pairs/s':>9s} {'ms/build':>8s} "
              f"{'fields B/p':>10s} {'lists B/p':>9s} {'RSS B/p':>8s}")
        for size in a.sizes:
            dx = (COLUMN / size) ** (1 / 3)
            r = _subprocess_ours([f"fluid.spacing={dx}"], a.scaling_steps, a.threads)
            ups = r["wall_s"] / (r["fluid"] * r["steps"]) * 1e6
            print(f"{r['fluid']:8d} {r['wall']:7d} {r['nbrs']:6.1f} {ups:9.2f} "
                  f"{r['pairs_per_eval'] * r['steps'] / r['wall_s']:9.3g} {1e3 * r['build_s']:8.1f} "
                  f"{r['fields_B']:10.0f} {r['lists_B']:9.0f} {r['rss_growth_B']:8.0f}", flush=True)


if __name__ == "__main__":
    main()
