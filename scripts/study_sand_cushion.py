"""Sand-cushion drop-weight study: peak impact force vs the Japan Road Association formula.

    scripts/study_sand_cushion.py [--variant flat round_scaled ...] [--heights ...] [--masses ...]
                                  [--set KEY=VALUE ...] [--out results/sand_cushion_exponents]

JRA rockfall handbook (VALIDATION.md): P = 2.108 (m g)^(2/3) lambda^(2/5) H^(3/5)
with P in kN, m in t, g in m/s^2, lambda = 1000 kN/m^2 (the Lame constant of the
cushion), H in m.  The DEM has one free stiffness (the sand's ``normal_stiffness`` k,
or its ``young_modulus`` E with Hertz contacts): it is calibrated at the reference drop
(m0, H0) so that the peak contact force on the weight equals the formula there (secant
iteration on log P vs log k), then every (m, H) of the grid is run with that stiffness.
The exponents of P ~ m^a H^b are fitted by least squares in log-log over the grid, and
each point's error against the calibrated formula is listed.

The formula is Hertz's sphere on an elastic half-space with the rock's radius growing as
m^(1/3) (constant density): P_max = 4/3 (15/16)^(3/5) E*^(2/5) R^(1/5) (m v^2)^(3/5),
so m^(3/5 + 1/15) = m^(2/3) and H^(3/5).  A weight of fixed size gives m^(3/5) at best;
the variants ``*_scaled`` grow the weight's radius as (m/m0)^(1/3) as the formula assumes.

Variants (``VARIANTS``): the weight (flat cylinder of the case, round-bottom cylinder,
one big sphere; fixed or scaled size), the contact law (linear or Hertz), rolling
resistance on/off, the bed (the 5 cm deposited bed of the case or a deeper one made by
``particle_code.dem.packing``).  Every drop records three force measures: the peak of the
contact force on the weight every step (``P_weight``, calibrated), its 1 ms moving
average (``P_weight_1ms``, what an accelerometer behind a low-pass sees) and the peak of
the floor force (``P_floor``); the exponents of all three are fitted.

The weight starts 0.5 mm above the highest grain with the impact speed sqrt(2 g H) (the
free fall is not simulated); a drop ends 0.5 ms after the weight has stopped.  Before the
drops at a stiffness the bed is relaxed at that stiffness (``relaxed_bed``).
"""
from __future__ import annotations

import argparse
import copy
import json
import math
import sys
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

G = 9.81
LAMBDA = 1000.0  # kN/m^2
CASES = ROOT / "cases"
DEEP_BED = "results/sand_cushion_exponents/bed_deep.npz"
DEEP_BED_CMD = ("python -m particle_code.dem.packing results/sand_cushion_exponents/bed_deep.npz "
                "--box 0 0 0 0.12 0.12 0.3 --fill 0.285 --rmin 0.002 --rmax 0.003")

# name: weight shape (flat / round_bottom / sphere), law, size scaled with m^(1/3), bed, extra overrides
VARIANTS = {
    "flat": dict(weight="flat", doc="the case: flat cylinder r 3 cm, linear, rolling 0.1, 5 cm bed"),
    "flat_norolling": dict(weight="flat", set=["granular.materials[0].rolling_friction=0.0"],
                           doc="flat, no rolling resistance"),
    "flat_hertz": dict(weight="flat", law="hertz", doc="flat, Hertz-Mindlin contacts"),
    "round_bottom": dict(weight="round_bottom", doc="the thesis's round-bottom cylinder r 3 cm"),
    "sphere": dict(weight="sphere", doc="one sphere r 3 cm (dem_sand_cushion_sphere)"),
    "sphere_scaled": dict(weight="sphere", scaled=True, doc="sphere, r = 3 cm (m/2 kg)^(1/3)"),
    "sphere_scaled_hertz": dict(weight="sphere", scaled=True, law="hertz", doc="sphere scaled, Hertz"),
    "round_scaled": dict(weight="round_bottom", scaled=True, doc="round bottom, r = 3 cm (m/2 kg)^(1/3)"),
    "flat_deep": dict(weight="flat", bed=DEEP_BED, doc="flat, 15 cm deep bed"),
    "sphere_scaled_deep": dict(weight="sphere", scaled=True, bed=DEEP_BED, doc="sphere scaled, 15 cm bed"),
}
STIFFNESS = {"linear": ("normal_stiffness", 3.9e5), "hertz": ("young_modulus", 2.0e9)}


def jra_force(m, H, lam=LAMBDA):
    """P (N) = 2.108 (m g)^(2/3) lambda^(2/5) H^(3/5) kN, m in t (JRA rockfall handbook)."""
    return 1e3 * 2.108 * (m * 1e-3 * G) ** (2.0 / 3.0) * lam ** 0.4 * H ** 0.6


def variant_case(name, s, extra=()):
    """Case data of variant ``name`` at sand stiffness s (k N/m or E Pa), before the drop's own settings."""
    import numpy as np

    v = VARIANTS[name]
    law = v.get("law", "linear")
    src = CASES / ("dem_sand_cushion_sphere.toml" if v["weight"] == "sphere" else "dem_sand_cushion.toml")
    data = tomllib.loads(src.read_text())
    gran = data["granular"]
    key = STIFFNESS[law][0]
    for mat in gran["materials"]:
        mat.pop("normal_stiffness", None)
        mat[key] = s
    if law == "hertz":
        data["effects"] = {("hertz_mindlin" if k == "linear_spring_dashpot" else k): e
                           for k, e in data["effects"].items()}
    w = gran["clumps"][0]
    if v["weight"] == "round_bottom":
        w["shape"] = "round_bottom"
        w["size_height"] = 0.05
    bed = Path(v.get("bed") or CASES / gran["packing"][0]["file"]).resolve()
    gran["packing"][0]["file"] = str(bed)
    with np.load(bed) as d:
        top = float((d["positions"][:, 2] + d["radii"]).max())
    data["walls"][0]["hi"][2] = max(data["walls"][0]["hi"][2], top + 0.25)  # splashed grains stay in
    data["probes"].append({"name": "weight_velocity", "kind": "body_force", "body": "weight",
                           "quantity": "velocity"})
    data["output"]["probe_interval"] = 1e-5  # ~1/10 of a grain contact period
    return data, list(v.get("set", [])) + list(extra), bed, top


def _write(data, path):
    from particle_code.dem.packing import toml_text

    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(toml_text(data))
    return path


RELAXED = {}


def relaxed_bed(name, s, work, extra=()):
    """The bed of variant ``name`` settled again at stiffness s: the deposited packing holds the overlaps
    of its own (softer) stiffness, which a stiffer one would turn into a burst of forces at t = 0.
    5 ms with the weight held far above are enough (the bed's wave speed is ~2 r sqrt(k/m))."""
    import numpy as np

    from particle_code.dem.packing import save_packing
    from particle_code.program import Simulation

    data, over, bed, top = variant_case(name, s, extra)
    key = (str(bed), VARIANTS[name].get("law", "linear"), tuple(over), s)
    if key in RELAXED:
        return RELAXED[key]
    data["granular"]["clumps"][0]["position"] = [0.06, 0.06, top + 0.3]
    data["granular"]["clumps"][0]["velocity"] = [0.0, 0.0, 0.0]
    data["time"]["end"] = 0.005
    data["output"]["probe_interval"] = 1e-3
    sim = Simulation.from_file(_write(data, work / f"relax_{name}.toml"), over)
    sim.run()
    g = sim.state.grains
    free = g["body"] < 0
    f = work / f"bed_{bed.stem}_{len(RELAXED)}_s{s:.4g}.npz"
    vmax = float(np.linalg.norm(g["velocity"][free], axis=1).max())
    top = float((g["position"][free, 2] + g["radius"][free]).max())
    save_packing(f, g["position"][free], g["radius"][free], max_speed=vmax)
    RELAXED[key] = (str(f), vmax, top)
    return RELAXED[key]


def moving_average_peak(t, f, window):
    """Peak of the centred moving average of f(t) over ``window`` (s), on a uniform resampling."""
    import numpy as np

    dt = float(np.min(np.diff(t)))
    tu = np.arange(t[0], t[-1], dt)
    fu = np.interp(tu, t, f)
    n = max(1, int(round(window / dt)))
    c = np.concatenate([[0.0], np.cumsum(fu)])
    return float(((c[n:] - c[:-n]) / n).max())


def drop(name, s, m, H, work, m0=2.0, extra=(), end=0.04):
    """Peak forces (N) of one drop of variant ``name`` at stiffness s, mass m (kg), height H (m)."""
    import numpy as np

    from particle_code.program import Simulation

    v = VARIANTS[name]
    bed, vmax, top = relaxed_bed(name, s, work, extra)
    data, over, _, _ = variant_case(name, s, extra)
    gran = data["granular"]
    gran["packing"][0]["file"] = bed
    w = gran["clumps"][0]
    scale = (m / m0) ** (1.0 / 3.0) if v.get("scaled") else 1.0
    if v["weight"] == "sphere":
        w["members"][0]["radius"] *= scale
        z = top + 0.0005 + w["members"][0]["radius"]
    else:
        for k in ("size_radius", "size_height", "member_radius"):
            w[k] *= scale
        z = top + 0.0005
    w["position"] = [0.06, 0.06, z]
    w["mass"] = m
    w["velocity"] = [0.0, 0.0, -math.sqrt(2 * G * H)]
    data["time"]["end"] = end
    sim = Simulation.from_file(_write(data, work / f"drop_{name}.toml"), over)
    stop = {}

    def on_step(sim):
        b = sim.state.grains.bodies
        if b.velocity[0][2] >= 0.0 and "t" not in stop:
            stop["t"] = sim.state.t
        if "t" in stop and sim.state.t > stop["t"] + 5e-4:
            sim.case["time"]["end"] = sim.state.t

    t0 = time.perf_counter()
    sim.run(on_step=on_step)
    wall = time.perf_counter() - t0
    ts = sim.timeseries
    t = np.asarray(ts.time)
    fw = np.array(ts.values["weight_force"])[:, 2]
    ff = -np.array(ts.values["floor_force"])[:, 2]  # the floor pushes up: the grains push down
    zw = np.array(ts.values["weight_position"])[:, 2]
    i = int(np.argmax(fw))
    return {"variant": name, "s": s, "m": m, "H": H, "P_weight": float(fw.max()), "t_peak": float(t[i]),
            "P_weight_1ms": moving_average_peak(t, fw, 1e-3), "P_floor": float(np.abs(ff).max()),
            "t_floor": float(t[int(np.argmax(np.abs(ff)))]), "penetration": float(zw[0] - zw.min()),
            "bed_depth": top, "stopped": "t" in stop, "steps": sim.state.steps, "wall_s": round(wall, 1),
            "bed_max_speed_after_relaxing": vmax}


def calibrate(name, m0, H0, s0, work, extra=(), tol=0.02, runs=6, log=print):
    """Stiffness s at which the peak force on the weight at (m0, H0) is the formula's (secant in log-log)."""
    target = jra_force(m0, H0)
    s, hist = s0, []
    for _ in range(runs):
        r = drop(name, s, m0, H0, work, m0, extra)
        hist.append(r)
        log(f"  calibration {name}: s = {s:.4g} -> P = {r['P_weight']:.4g} N (target {target:.4g} N), "
            f"{r['wall_s']} s")
        if abs(r["P_weight"] / target - 1) < tol:
            break
        slope = 0.25  # measured on the flat weight (0.21-0.25; 0.5 for a single linear spring)
        if len(hist) >= 2:
            a, b = hist[-2], hist[-1]
            slope = min(max(math.log(b["P_weight"] / a["P_weight"]) / math.log(b["s"] / a["s"]), 0.1), 1.0)
        s = s * (target / r["P_weight"]) ** (1.0 / slope)
    return hist[-1]["s"], hist


def fit(rows, key):
    """(c, a, b) of log P = c + a log m + b log H, least squares."""
    import numpy as np

    A = np.column_stack([np.ones(len(rows)), np.log([r["m"] for r in rows]), np.log([r["H"] for r in rows])])
    c, *_ = np.linalg.lstsq(A, np.log([r[key] for r in rows]), rcond=None)
    return float(c[0]), float(c[1]), float(c[2])


def errors(rows, key, m0, H0):
    """Each point against the formula calibrated at (m0, H0) on measure ``key`` (its value there = JRA's)."""
    ref = [r for r in rows if r["m"] == m0 and r["H"] == H0][0]
    norm = ref[key] / jra_force(m0, H0)
    return [r[key] / norm / jra_force(r["m"], r["H"]) - 1 for r in rows]


MEASURES = ("P_weight", "P_weight_1ms", "P_floor")


def study(name, masses, heights, m0, H0, work, extra=(), log=print, stiffness=None):
    """Calibrate (or take ``stiffness``: then the formula is calibrated on the prefactor only, through the
    drop at (m0, H0)), run the grid, fit the exponents of every force measure."""
    law = VARIANTS[name].get("law", "linear")
    if stiffness:
        s, hist = stiffness, []
    else:
        s, hist = calibrate(name, m0, H0, VARIANTS[name].get("s0", STIFFNESS[law][1]), work, extra, log=log)
    grid = sorted(set(heights) | {H0})
    rows = []
    for m in masses:
        for H in grid:
            same = [r for r in hist if r["s"] == s and r["m"] == m and r["H"] == H]
            r = same[-1] if same else drop(name, s, m, H, work, m0, extra)
            r["P_jra"] = jra_force(m, H)
            rows.append(r)
            log(f"  {name} m = {m} kg, H = {H} m: P = {r['P_weight']:.4g} N ({r['P_weight'] / r['P_jra'] - 1:+.1%}), "
                f"1 ms {r['P_weight_1ms']:.4g} N, floor {r['P_floor']:.4g} N, penetration "
                f"{1e3 * r['penetration']:.1f} mm of {1e3 * r['bed_depth']:.0f}, {r['wall_s']} s")
    out = {"variant": name, "doc": VARIANTS[name]["doc"], "set": list(extra), "s": s, "law": law,
           "calibration": hist, "rows": rows}
    for key in MEASURES:
        c, a, b = fit(rows, key)
        e = errors(rows, key, m0, H0)
        out[key] = {"a_m": a, "b_H": b, "errors": e, "worst": max(e, key=abs)}
    return out


def table(results):
    lines = ["| variant | stiffness | measure | a (m) | b (H) | worst point | max penetration / bed |",
             "|---|---|---|---|---|---|---|"]
    for res in results:
        pen = max(r["penetration"] / r["bed_depth"] for r in res["rows"])
        for key in MEASURES:
            q = res[key]
            lines.append(f"| {res['variant']} | {res['s']:.3g} | {key} | {q['a_m']:.3f} | {q['b_H']:.3f} | "
                         f"{q['worst']:+.1%} | {pen:.2f} |")
    return "\n".join(lines)


def plot(res, path):
    """log-log P against H per mass, with the formula through the calibration point."""
    import numpy as np

    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    fig, ax = plt.subplots(figsize=(5, 4))
    for m in sorted({r["m"] for r in res["rows"]}):
        rs = [r for r in res["rows"] if r["m"] == m]
        H = np.array([r["H"] for r in rs])
        ax.loglog(H, [r["P_weight"] for r in rs], "o-", label=f"DEM m = {m:g} kg")
        ax.loglog(H, [r["P_floor"] for r in rs], "x:", label=f"DEM floor m = {m:g} kg")
        ax.loglog(H, jra_force(m, H), "k--", lw=0.8)
    ax.set_xlabel("H (m)")
    ax.set_ylabel("peak force (N)")
    ax.set_title(f"{res['variant']}: m^{res['P_weight']['a_m']:.2f} H^{res['P_weight']['b_H']:.2f} "
                 "(JRA m^0.67 H^0.60, dashed)", fontsize=8)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--variant", nargs="+", default=["flat"], choices=sorted(VARIANTS))
    ap.add_argument("--masses", type=float, nargs="+", default=[2.0, 6.0])
    ap.add_argument("--heights", type=float, nargs="+", default=[0.1, 0.32, 1.0])
    ap.add_argument("--m0", type=float, default=2.0)
    ap.add_argument("--H0", type=float, default=0.25)
    ap.add_argument("--stiffness", type=float, default=None,
                    help="skip the calibration: this sand stiffness (the prefactor is matched at (m0, H0))")
    ap.add_argument("--set", nargs="*", default=[], help="case overrides (section.key=value) for every run")
    ap.add_argument("--out", default="results/sand_cushion_exponents")
    a = ap.parse_args(argv)
    work = Path(a.out).resolve()
    work.mkdir(parents=True, exist_ok=True)
    results = []
    for name in a.variant:
        bed = VARIANTS[name].get("bed")
        if bed and not Path(bed).exists():
            print(f"{name}: the bed {bed} is missing; make it with\n  {DEEP_BED_CMD}")
            continue
        t0 = time.perf_counter()
        res = study(name, a.masses, a.heights, a.m0, a.H0, work, a.set, stiffness=a.stiffness)
        res["wall_s"] = round(time.perf_counter() - t0, 1)
        results.append(res)
        tag = name + ("_" + "_".join(s.replace("=", "").replace(".", "")[-24:] for s in a.set) if a.set else "")
        (work / f"{tag}.json").write_text(json.dumps(res, indent=1))
        plot(res, work / f"{tag}.png")
        print(f"\n{name}: calibrated {STIFFNESS[res['law']][0]} = {res['s']:.4g}, {res['wall_s']} s")
        print("| m (kg) | H (m) | P weight (N) | P JRA (N) | error | P 1 ms (N) | P floor (N) | t_peak (ms) |"
              " penetration (mm) |")
        print("|---|---|---|---|---|---|---|---|---|")
        for r, e in zip(res["rows"], res["P_weight"]["errors"]):
            print(f"| {r['m']:g} | {r['H']:g} | {r['P_weight']:.4g} | {r['P_jra']:.4g} | {e:+.1%} | "
                  f"{r['P_weight_1ms']:.4g} | {r['P_floor']:.4g} | {1e3 * r['t_peak']:.2f} | "
                  f"{1e3 * r['penetration']:.1f} |")
        print()
    print(table(results))
    print("JRA: a = 0.667, b = 0.600")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
