"""Sand-cushion drop-weight study: peak impact force vs the Japan Road Association formula.

    scripts/study_sand_cushion.py [--case cases/dem_sand_cushion.toml] [--quick]

JRA rockfall handbook (VALIDATION.md): P = 2.108 (m g)^(2/3) lambda^(2/5) H^(3/5)
with P in kN, m in t, g in m/s^2, lambda = 1000 kN/m^2 (the Lame constant of the
cushion), H in m.  The DEM has one free stiffness (the sand's normal_stiffness k):
it is calibrated at the reference drop (m0, H0) so that the peak contact force on
the weight equals the formula there (secant iteration on log P vs log k), then three
heights and two masses are run with that k and compared.  The formula's trend is
P ~ m^(2/3) H^(3/5); the table shows how far the DEM follows it.

The weight starts 0.5 mm above the highest grain with the impact speed sqrt(2 g H) (the
free fall is not simulated); the run covers the impact until the force has passed its
peak.  Before the drops at a stiffness k the bed is relaxed at k (``relaxed_bed``).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

G = 9.81
LAMBDA = 1000.0  # kN/m^2


def jra_force(m, H, lam=LAMBDA):
    """P (N) = 2.108 (m g)^(2/3) lambda^(2/5) H^(3/5) kN, m in t (JRA rockfall handbook)."""
    return 1e3 * 2.108 * (m * 1e-3 * G) ** (2.0 / 3.0) * lam ** 0.4 * H ** 0.6


RELAXED = {}


def relaxed_bed(case_path, k, work=Path("results/study_sand_cushion")):
    """The bed settled again with sand stiffness k (s): the deposited packing holds the overlaps of
    its own (softer) stiffness, which a stiffer k would turn into a burst of forces at t = 0.
    5 ms with the weight held far above are enough (the bed's wave speed is ~2 r sqrt(k/m))."""
    import numpy as np

    from particle_code.dem.packing import save_packing
    from particle_code.program import Simulation

    if k in RELAXED:
        return RELAXED[k]
    work = work.resolve()
    work.mkdir(parents=True, exist_ok=True)
    sim = Simulation.from_file(case_path, [f"granular.materials[0].normal_stiffness={k}",
                                           f"granular.materials[1].normal_stiffness={k}",
                                           "granular.clumps[0].position=[0.06, 0.06, 0.3]",
                                           "granular.clumps[0].velocity=[0.0, 0.0, 0.0]", "time.end=0.005"])
    sim.run()
    g = sim.state.grains
    free = g["body"] < 0
    f = work / f"bed_k{k:.4g}.npz"
    vmax = float(np.linalg.norm(g["velocity"][free], axis=1).max())
    save_packing(f, g["position"][free], g["radius"][free], max_speed=vmax)
    RELAXED[k] = (str(f), vmax)
    return RELAXED[k]


def drop(case_path, k, m, H, end=None):
    """Peak contact force (N) on the weight, and on the floor, of one drop."""
    import numpy as np

    from particle_code.program import Simulation

    bed, vmax = relaxed_bed(case_path, k)
    v = math.sqrt(2 * G * H)
    over = [f"granular.materials[0].normal_stiffness={k}", f"granular.materials[1].normal_stiffness={k}",
            f"granular.clumps[0].mass={m}", f"granular.clumps[0].velocity=[0.0, 0.0, {-v}]",
            f'granular.packing[0].file="{bed}"']
    if end:
        over.append(f"time.end={end}")
    sim = Simulation.from_file(case_path, over)
    t0 = time.perf_counter()
    sim.run()
    wall = time.perf_counter() - t0
    ts = sim.timeseries
    fw = np.array(ts.values["weight_force"])[:, 2]
    ff = -np.array(ts.values["floor_force"])[:, 2]  # the floor pushes up: the grains push down
    i = int(np.argmax(fw))
    return {"k": k, "m": m, "H": H, "P_weight": float(fw.max()), "t_peak": float(ts.time[i]),
            "P_floor": float(np.abs(ff).max()), "steps": sim.state.steps, "wall_s": round(wall, 1),
            "peak_at_end": bool(i >= len(fw) - 2), "bed_max_speed_after_relaxing": vmax}


def calibrate(case_path, m0, H0, k0, tol=0.02, runs=5, log=print):
    target = jra_force(m0, H0)
    k, hist = k0, []
    for _ in range(runs):
        r = drop(case_path, k, m0, H0)
        hist.append(r)
        log(f"calibration: k = {k:.4g} N/m -> P = {r['P_weight']:.4g} N (target {target:.4g} N); "
            f"bed speed after relaxing {r['bed_max_speed_after_relaxing']:.2e} m/s, {r['wall_s']} s")
        if abs(r["P_weight"] / target - 1) < tol:
            break
        if len(hist) >= 2:
            a, b = hist[-2], hist[-1]
            slope = math.log(b["P_weight"] / a["P_weight"]) / math.log(b["k"] / a["k"])
            slope = min(max(slope, 0.1), 1.0)
        else:
            slope = 0.5  # P ~ sqrt(m K) v for a linear cushion
        k = k * (target / r["P_weight"]) ** (1.0 / slope)
    return hist[-1]["k"], hist


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--case", default=str(Path(__file__).resolve().parents[1] / "cases" / "dem_sand_cushion.toml"))
    ap.add_argument("--masses", type=float, nargs="+", default=[2.0, 6.0])
    ap.add_argument("--heights", type=float, nargs="+", default=[0.1, 0.25, 0.5])
    ap.add_argument("--m0", type=float, default=2.0)
    ap.add_argument("--H0", type=float, default=0.25)
    ap.add_argument("--k0", type=float, default=1e5)
    ap.add_argument("--out", default="results/study_sand_cushion.json")
    a = ap.parse_args(argv)
    k, hist = calibrate(a.case, a.m0, a.H0, a.k0)
    rows = []
    for m in a.masses:
        for H in a.heights:
            same = [r for r in hist if r["k"] == k and r["m"] == m and r["H"] == H]
            r = same[-1] if same else drop(a.case, k, m, H)
            r["P_jra"] = jra_force(m, H)
            rows.append(r)
            print(f"m = {m} kg, H = {H} m: P_DEM = {r['P_weight']:.4g} N, P_JRA = {r['P_jra']:.4g} N "
                  f"({r['P_weight'] / r['P_jra'] - 1:+.1%}), floor {r['P_floor']:.4g} N, {r['wall_s']} s")
    print(f"\ncalibrated sand stiffness k = {k:.4g} N/m at m0 = {a.m0} kg, H0 = {a.H0} m\n")
    print("| m (kg) | H (m) | P_DEM weight (N) | P_JRA (N) | DEM/JRA | P_DEM floor (N) | t_peak (ms) |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['m']:g} | {r['H']:g} | {r['P_weight']:.4g} | {r['P_jra']:.4g} | "
              f"{r['P_weight'] / r['P_jra']:.3f} | {r['P_floor']:.4g} | {1e3 * r['t_peak']:.2f} |")
    # trend exponents fitted to the DEM peaks
    import numpy as np

    P = np.array([r["P_weight"] for r in rows])
    A = np.column_stack([np.ones(len(rows)), np.log([r["m"] for r in rows]), np.log([r["H"] for r in rows])])
    c, *_ = np.linalg.lstsq(A, np.log(P), rcond=None)
    print(f"\nDEM trend: P ~ m^{c[1]:.3f} H^{c[2]:.3f}  (JRA: m^0.667 H^0.600)")
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps({"k": k, "calibration": hist, "rows": rows,
                                       "exponents": {"m": c[1], "H": c[2]}}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
