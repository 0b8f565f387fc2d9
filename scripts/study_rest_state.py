"""What keeps a fluid at rest moving: fill order against boundary method, in 3D.

    NUMBA_NUM_THREADS=2 python scripts/study_rest_state.py [--end 0.5] [--jitter 0.1]
                                                           [--out results/study_rest_state]

VALIDATION.md asks a hydrostatic column to come to rest (max speed < 1e-3 sqrt(g H))
in a box and in an upright cylinder of triangle patches.  The wall-weight cylinder
misses it (tests/sph/test_wall_weight.py).  This study separates the two things
that differ between it and the box, the shape of the walls and the order of the
fill, with four runs of the same numerics (Wendland C2, h = 1.5 dp, dp = 0.01 m,
alpha = 0.1, damped start to 0.15 s; H = 0.1 m):

=================================  =======================================================
run                                case
=================================  =======================================================
box, lattice fill, wall weights    cases/sph_ww_hydrostatic_box_3d.toml
box, jittered fill, wall weights   the same, each particle moved by up to +-``--jitter`` dp
                                   at t = 0, then packed by shifting during the damped start
cylinder, rings, wall weights      cases/sph_ww_hydrostatic_cylinder.toml
cylinder, rings, particle walls    cases/sph_hydrostatic_cylinder.toml
=================================  =======================================================

Every run goes to ``--end`` seconds.  Prints one row per run (particles, steps,
wall time, pressure L2 over particles deeper than 3 dp / (rho0 g H), max and rms
speed / sqrt(g H) at the end) and writes ``rest.json``, ``rest.csv`` and
``speed_history.png`` (max speed against time, one line per run, the target
dashed) to ``--out``.  H is the depth holding the water's volume.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.sph import harness, wall_cases  # noqa: E402  (the measures the tests use)

G = 9.81
TARGET = 1e-3
SHIFTING = "[effects.particle_shifting]\nend = 0.15\nsurface_threshold = 0.99\n"
RUNS = {"box, lattice fill, wall weights": ("sph_ww_hydrostatic_box_3d.toml", False),
        "box, jittered fill, wall weights": ("sph_ww_hydrostatic_box_3d.toml", True),
        "cylinder, rings, wall weights": ("sph_ww_hydrostatic_cylinder.toml", False),
        "cylinder, rings, particle walls": ("sph_hydrostatic_cylinder.toml", False)}


def simulation(name: str, end: float, jitter: float, tmp: Path):
    """The run's Simulation; the jittered box gets shifting in its damped start and a jittered fill."""
    from particle_code.program import Simulation

    case_file, jittered = RUNS[name]
    path = harness.CASES / case_file
    if jittered:
        text = path.read_text().replace("[[probes]]", SHIFTING + "\n[[probes]]", 1)
        path = tmp / "box_jittered.toml"
        path.write_text(text)
    sim = Simulation.from_file(path, [f"time.end={end}"])
    if jittered:
        f, dp = sim.state.fluid, sim.state.sph.fl.dp
        region = sim.case["fluid"]["regions"][0]
        x = f["position"]
        x += np.random.default_rng(3).uniform(-jitter, jitter, x.shape) * dp
        lo, hi = np.asarray(region["min"]) + 0.2 * dp, np.asarray(region["max"]) - 0.2 * dp   # off the walls
        x[:, :2] = np.clip(x[:, :2], lo[:2], hi[:2])
        x[:, 2] = np.maximum(x[:, 2], lo[2])
    return sim


def run_one(name: str, end: float, jitter: float, tmp: Path) -> dict:
    sim = simulation(name, end, jitter, tmp)
    st = sim.state
    history = []

    def sample(s):
        v = np.linalg.norm(s.state.fluid["velocity"], axis=1)
        history.append((s.state.t, float(v.max()), float(np.sqrt(np.mean(v ** 2)))))

    start = time.perf_counter()
    harness.run_until(sim, end, every=0.01, callback=sample)
    sim.advance()                                   # this step's pressure at the end time
    wall = time.perf_counter() - start
    H = wall_cases.fill_depth(sim)
    err, vmax = wall_cases.hydrostatic_errors(st, H, 3 * st.sph.fl.dp)
    v = np.linalg.norm(st.fluid["velocity"], axis=1)
    scale = math.sqrt(G * H)
    return {"run": name, "fluid": st.fluid.count, "steps": st.steps, "wall_s": wall, "t_end": st.t,
            "pressure_L2": err, "max_speed_sqrt_gH": vmax, "rms_speed_sqrt_gH": float(np.sqrt(np.mean(v ** 2))) / scale,
            "history": [(t, m / scale, r / scale) for t, m, r in history]}


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for r in rows:
        t, m, _ = np.array(r["history"]).T
        moving = m > 0                                 # the fluid starts at rest
        ax.semilogy(t[moving], m[moving], label=r["run"])
    ax.axhline(TARGET, color="k", lw=0.8, ls="--")
    ax.axvline(0.15, color="0.6", lw=0.8, ls=":")        # end of the damped start
    ax.set_xlabel("t (s)")
    ax.set_ylabel("max speed / sqrt(g H)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--end", type=float, default=0.5, help="end time of every run (s)")
    ap.add_argument("--jitter", type=float, default=0.1, help="fill jitter of the jittered box, in dp")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "study_rest_state")
    a = ap.parse_args()
    if not (a.end > 0.15 and 0 < a.jitter < 0.5):
        ap.error("need --end > 0.15 s (past the damped start) and 0 < --jitter < 0.5 dp")
    import particle_code.catalogue  # noqa: F401  (registers the effects)

    a.out.mkdir(parents=True, exist_ok=True)
    print(f"{'run':34s} {'fluid':>6s} {'steps':>6s} {'wall s':>7s} {'p L2':>7s} {'max v':>9s} {'rms v':>9s}  rest",
          flush=True)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in tqdm(RUNS, desc="runs", leave=False):
            r = run_one(name, a.end, a.jitter, Path(tmp))
            rows.append(r)
            tqdm.write(f"{name:34s} {r['fluid']:6d} {r['steps']:6d} {r['wall_s']:7.1f} {r['pressure_L2']:7.4f} "
                       f"{r['max_speed_sqrt_gH']:9.2e} {r['rms_speed_sqrt_gH']:9.2e}  "
                       f"{'met' if r['max_speed_sqrt_gH'] < TARGET else 'missed'}")
    (a.out / "rest.json").write_text(json.dumps({"end_s": a.end, "jitter_dp": a.jitter, "runs": rows}, indent=1))
    keys = [k for k in rows[0] if k != "history"]
    with open(a.out / "rest.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    plot(rows, a.out / "speed_history.png")
    print(f"written: {a.out / 'rest.json'}, rest.csv, speed_history.png")


if __name__ == "__main__":
    main()
