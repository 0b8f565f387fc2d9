"""What SPH accuracy costs: error against wall time on the validation cases, per method.

    NUMBA_NUM_THREADS=2 python scripts/study_sph_accuracy.py [--cases poiseuille couette hydrostatic sloshing]
                                                             [--quick] [--out results/study_sph_accuracy]

Each case file of VALIDATION.md is run to its end at several resolutions with each
method that can run it, and scored by its own VALIDATION.md metric:

==============  ==========================================  =========================================
case            methods                                     error (target)
==============  ==========================================  =========================================
poiseuille      Morris quintic h = dp; Wendland C2 h = 1.3, max |u - u_Morris eq. 21| / u_max at
couette         1.5 dp (the quintic's 3 dp support) and     t = 0.6 s (1 %); plate speed for Couette
                2 dp; L/dp = 20, 30, 40, 60
hydrostatic     2D box as its case files: particle walls    pressure L2 over particles deeper than
                (Adami) or wall weights (triangle-patch     3 dp / (rho0 g H) at the end, 2 s (2 %);
                walls); dp = 0.02, 0.01, 0.005 m            and max speed / sqrt(g H) (1e-3)
sloshing        2D tank L = 0.2 m, the four kernels above;  |T1 / T1_linear - 1| of the free first
                L/dp = 20, 40                               mode (2 %)
==============  ==========================================  =========================================

The channels are 16 dp long (periodic) with 4 dp thick plates at every resolution.
Prints one row per run (particles, steps, wall time, microseconds per
particle-step, error, target met) and writes ``study.json``, ``study.csv`` and
``error_vs_time.png`` (log-log, one panel per case, one line per method) to
``--out``.  The wall time is the stepping loop of one process on all numba
threads (runs below ``sph.pairs.SERIAL_BELOW`` particles use one, as in
production) after a first, untimed step (kernels loaded from numba's cache, wall
tables built); microseconds per particle-step count fluid and wall particles.
``--quick`` drops the finest resolution of each case.
"""
from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.sph import analytic, harness, wall_cases  # noqa: E402  (the references the tests use)

G = 9.81
CHANNEL_L, CHANNEL_NU, POISEUILLE_F, COUETTE_V0 = 1e-3, 1e-6, 1e-4, 1.25e-5
KERNELS = {"Morris quintic h=dp": ("morris_quintic", 1.0),
           "Wendland C2 h=1.3dp": ("wendland_c2", 1.3),
           "Wendland C2 h=1.5dp": ("wendland_c2", 1.5),
           "Wendland C2 h=2dp": ("wendland_c2", 2.0)}
TARGET = {"poiseuille": 0.01, "couette": 0.01, "hydrostatic": 0.02, "sloshing": 0.02}
SPEED_TARGET = 1e-3          # hydrostatic: max speed / sqrt(g H) after settling


def kernel_overrides(method: str) -> list[str]:
    kernel, ratio = KERNELS[method]
    return [f'fluid.kernel="{kernel}"', f"fluid.smoothing_ratio={ratio}"]


def channel(which: str, method: str, n_across: int):
    """([case file, overrides], probes to record, error(sim, recorded)) of Poiseuille or Couette flow."""
    L = CHANNEL_L
    dp = L / n_across
    length, plate = 16 * dp, 4 * dp           # 16 dp: 3 cut-offs of the widest support (4.4 dp with the skin)
    sets = kernel_overrides(method) + [
        f"fluid.spacing={dp}", f"fluid.periodic_length=[{length}, 0.0]", f"fluid.regions[0].max=[{length}, {L}]",
        f"effects.particle_walls.regions[0].min=[0.0, {-plate}]",
        f"effects.particle_walls.regions[0].max=[{length}, 0.0]",
        f"effects.particle_walls.regions[1].max=[{length}, {L + plate}]"]

    def error(sim, _):
        f = sim.state.fluid
        y, u, t = f["position"][:, 1], f["velocity"][:, 0], sim.state.t
        if which == "poiseuille":
            ref, scale = analytic.poiseuille(y, t, POISEUILLE_F, CHANNEL_NU, L), POISEUILLE_F * L * L / (8 * CHANNEL_NU)
        else:
            ref, scale = analytic.couette(y, t, COUETTE_V0, CHANNEL_NU, L), COUETTE_V0
        return float(np.abs(u - ref).max() / scale), {}

    return [harness.CASES / f"sph_{which}.toml", sets], [], error


def hydrostatic(method: str, dp: float):
    """The 2D box at rest (H = 0.2 m) with particle walls or wall weights, scored at its end (2 s)."""
    H = 0.2
    sets = [f"fluid.spacing={dp}"]
    if method == "particle walls":
        path = harness.CASES / "sph_hydrostatic_box.toml"
    else:
        path = harness.CASES / "sph_ww_hydrostatic_box.toml"
        sets.append(f"walls[0].spacing={dp}")

    def error(sim, _):
        err, vmax = wall_cases.hydrostatic_errors(sim.state, H, 3 * dp)
        return err, {"max_speed_sqrt_gH": vmax}

    return [path, sets], [], error


def sloshing(method: str, n_along: int):
    """The 2D tank (L = 0.2 m, depth 0.1 m) after one cycle of base excitation, period of the free mode."""
    dp = 0.2 / n_along
    sets = kernel_overrides(method) + [f"fluid.spacing={dp}"]
    def error(sim, recorded):
        t, eta = recorded[0], recorded[1]["eta_left"]
        free = t > 0.8                      # the excitation cycle ends at 0.53 s
        period, crossings = harness.zero_crossing_period(t[free], eta[free])
        return abs(period / analytic.sloshing_period(0.2, 0.1) - 1), {"period_s": period, "crossings": crossings}

    return [harness.CASES / "sph_sloshing_rect.toml", sets], ["eta_left"], error


def plan(cases: list[str], quick: bool) -> list[tuple]:
    """(case, method, resolution label, builder) of every run, coarse first."""
    runs = []
    channel_n = [20, 30, 40] if quick else [20, 30, 40, 60]
    for which in ("poiseuille", "couette"):
        if which in cases:
            for method in KERNELS:
                for n in channel_n:
                    runs.append((which, method, f"L/{n}", lambda w=which, m=method, n=n: channel(w, m, n)))
    if "hydrostatic" in cases:
        for method in ("particle walls", "wall weights"):
            for dp in ([0.02, 0.01] if quick else [0.02, 0.01, 0.005]):
                runs.append(("hydrostatic", method, f"dp={dp}", lambda m=method, dp=dp: hydrostatic(m, dp)))
    if "sloshing" in cases:
        for method in KERNELS:
            for n in ([20] if quick else [20, 40]):
                runs.append(("sloshing", method, f"L/{n}", lambda m=method, n=n: sloshing(m, n)))
    return runs


def run_one(builder) -> dict:
    from particle_code.program import Simulation

    (path, sets), probes, error = builder()
    sim = Simulation(harness.load(path, sets))
    sim.advance(sim.time_step())    # untimed: loads the kernels from numba's cache, builds the wall tables
    first = sim.state.steps
    start = time.perf_counter()
    recorded = harness.record_probes(sim, probes)      # runs to the case's end
    wall = time.perf_counter() - start
    st = sim.state
    err, extra = error(sim, recorded)
    n_wall = st.boundary.count if getattr(st, "boundary", None) is not None else 0
    return {"fluid": st.fluid.count, "wall_particles": n_wall, "steps": st.steps, "wall_s": wall,
            "us_per_particle_step": 1e6 * wall / ((st.steps - first) * (st.fluid.count + n_wall)),
            "error": err, **extra}


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib
    import matplotlib.ticker
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    # one panel per (case, metric): the hydrostatic case is scored on pressure and on rest
    panels = []
    for case in dict.fromkeys(r["case"] for r in rows):
        panels.append((case, "error", TARGET[case], case))
        if case == "hydrostatic":
            panels.append((case, "max_speed_sqrt_gH", SPEED_TARGET, "hydrostatic: max speed / sqrt(gH)"))
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.8), squeeze=False)
    for ax, (case, key, target, title) in zip(axes[0], panels):
        for method in dict.fromkeys(r["method"] for r in rows if r["case"] == case):
            sel = [r for r in rows if r["case"] == case and r["method"] == method]
            ax.loglog([r["wall_s"] for r in sel], [max(r[key], 1e-6) for r in sel], "o-", label=method)
            for r in sel:
                ax.annotate(r["resolution"], (r["wall_s"], max(r[key], 1e-6)), fontsize=7,
                            textcoords="offset points", xytext=(3, 3))
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())   # decades only: short time ranges crowd
        ax.axhline(target, color="k", lw=0.8, ls="--")
        ax.set_title(title)
        ax.set_xlabel("wall time (s)")
        ax.set_ylabel("error (VALIDATION.md metric)" if key == "error" else "max speed / sqrt(g H)")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", nargs="+", default=["poiseuille", "couette", "hydrostatic", "sloshing"],
                    choices=["poiseuille", "couette", "hydrostatic", "sloshing"])
    ap.add_argument("--quick", action="store_true", help="drop the finest resolution of each case")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "study_sph_accuracy")
    a = ap.parse_args()
    import particle_code.catalogue  # noqa: F401  (registers the effects)

    a.out.mkdir(parents=True, exist_ok=True)
    rows = []
    head = (f"{'case':12s} {'method':22s} {'res':>9s} {'fluid':>6s} {'wall':>5s} {'steps':>7s} {'wall s':>8s} "
            f"{'us/p-step':>9s} {'error':>9s}  target")
    print(head, flush=True)
    for case, method, res, builder in tqdm(plan(a.cases, a.quick), desc="runs", leave=False):
        r = {"case": case, "method": method, "resolution": res, **run_one(builder)}
        r["meets_target"] = bool(r["error"] < TARGET[case]
                                 and r.get("max_speed_sqrt_gH", 0.0) < SPEED_TARGET)
        rows.append(r)
        extra = "".join(f"  {k}={v:.3g}" for k, v in r.items() if k in ("max_speed_sqrt_gH", "period_s"))
        tqdm.write(f"{case:12s} {method:22s} {res:>9s} {r['fluid']:6d} {r['wall_particles']:5d} {r['steps']:7d} "
                   f"{r['wall_s']:8.1f} {r['us_per_particle_step']:9.2f} {r['error']:9.2e}  "
                   f"{'met' if r['meets_target'] else 'MISSED'} ({TARGET[case]:g}"
                   f"{f', speed {SPEED_TARGET:g}' if case == 'hydrostatic' else ''}){extra}")
    (a.out / "study.json").write_text(json.dumps(rows, indent=1))
    with open(a.out / "study.csv", "w", newline="") as fh:
        keys = list(dict.fromkeys(k for r in rows for k in r))
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    plot(rows, a.out / "error_vs_time.png")
    print(f"wrote {a.out / 'study.json'}, study.csv, error_vs_time.png")


if __name__ == "__main__":
    main()
