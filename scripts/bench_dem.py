"""DEM benchmark: a settling packing of spheres (radius 2 mm, 0.1 m box, dt 1e-5 s).

    scripts/bench_dem.py [--sizes 20000 100000 300000] [--steps 200] [--law linear|hertz]

A packing of ~2e4 spheres (radii 1.8-2.2 mm, 0.1 m box) is made once by gravity
deposition and cached; the larger sizes tile it side by side (a wider bed of the
same depth and the same contacts per sphere).  For each size: the settled bed in
an open box of triangle walls, gravity, dt = 1e-5 s and ``--law`` contacts:
``linear`` (``linear_spring_dashpot``, the deposition's stiffness k) or
``hertz`` (``hertz_mindlin``, nu = 0.3 and the Young's modulus whose Hertz force
equals k delta at delta = 1e-3 r_mean, about the bed's mean overlap under k, so
that the bed stays settled).  After a warm-up (compilation, first
settling) it times ``--steps`` steps and reports particle-steps per second,
contacts per particle, the split between neighbour search (``grain_neighbours``)
and contacts (the law's effect + ``sphere_wall_contact``) and the integrator, the
pair-list rebuilds and the wall candidates (per sphere near a wall, rebuilds).
The number of threads is numba's (``NUMBA_NUM_THREADS``).  Floor (issue 7): 2e6
particle-steps/s on 2 threads at 2e4 spheres (LIGGGHTS: 0.2-0.3 us per
particle-step).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def settled_packing(work, log=print):
    """A settled packing of ~2e4 spheres (radii 1.8-2.2 mm) in a 0.1 m box, made once by gravity
    deposition (``particle_code.dem.packing``) and cached in ``work``."""
    from particle_code.dem.packing import deposit, load_packing, save_packing

    f = work / "packing_20000.npz"
    if not f.exists():
        pos, radii, info = deposit([0, 0, 0], [0.1, 0.1, 0.1], 0.0018, 0.0022, 0.215, seed=7, progress=log,
                                   max_time=1.0, workdir=work / "deposit")
        save_packing(f, pos, radii, **info)
        log(f"deposited {len(radii)} spheres: {info}")
    with __import__("numpy").load(f) as d:
        k = float(d["stiffness"])
    pos, radii = load_packing(f)
    return pos, radii, k


def tiled(pos, radii, n, width=0.1):
    """The packing repeated side by side in x and y until it holds >= n spheres (the first n kept
    in whole tiles): a settled bed of the same depth and contacts, wider."""
    import numpy as np

    tiles = int(np.ceil(n / len(radii)))
    nx = int(np.ceil(np.sqrt(tiles)))
    ny = int(np.ceil(tiles / nx))
    P, R = [], []
    for t in range(tiles):
        ix, iy = t % nx, t // nx
        P.append(pos + [ix * width, iy * width, 0.0])
        R.append(radii)
    return np.concatenate(P), np.concatenate(R), (nx * width, ny * width)


LAWS = {"linear": "linear_spring_dashpot", "hertz": "hertz_mindlin"}
POISSON = 0.3


def hertz_modulus(k, r_mean, poisson=POISSON, overlap=1e-3):
    """Young's modulus E (Pa) whose Hertz force 4/3 E* sqrt(R*) delta^1.5 between like spheres of radius
    r_mean (R* = r/2, E* = E / (2 (1 - nu^2))) equals k delta at delta = ``overlap`` r_mean (k in N/m)."""
    delta = overlap * r_mean
    e_star = 0.75 * k / (0.5 * r_mean * delta) ** 0.5
    return 2.0 * (1.0 - poisson ** 2) * e_star


def run(n, steps, warm, law="linear"):
    import numpy as np

    from particle_code.dem.packing import save_packing, toml_text
    from particle_code.program import Simulation
    from scene.case import load_case

    work = Path("results/bench_dem").resolve()
    work.mkdir(parents=True, exist_ok=True)
    pos, radii, k = settled_packing(work)
    pos, radii, (lx, ly) = tiled(pos, radii, n)
    n = len(radii)
    save_packing(work / f"bed_{n}.npz", pos, radii)
    height = float(pos[:, 2].max() + 0.02)
    material = {"name": "sand", "density": 2650.0, "restitution": 0.3, "friction": 0.5}
    if law == "linear":
        material["normal_stiffness"] = k
    else:
        material.update(young_modulus=hertz_modulus(k, float(radii.mean())), poisson_ratio=POISSON)
    case = {
        "case": {"name": f"bench_dem_{n}_{law}", "dimension": 3},
        "time": {"end": 1.0, "dt": 1e-5},
        "granular": {"materials": [material],
                     "packing": [{"file": str(work / f"bed_{n}.npz"), "material": "sand"}]},
        "walls": [{"name": "box", "shape": "box", "lo": [0.0, 0.0, 0.0], "hi": [lx, ly, height],
                   "open_top": True, "spacing": 0.02}],
        "effects": {"grain_neighbours": {}, LAWS[law]: {}, "sphere_wall_contact": {},
                    "gravity": {}, "dem_integrator": {}},
    }
    path = work / f"bench_{n}_{law}.toml"
    path.write_text(toml_text(case))
    sim = Simulation(load_case(path))
    for _ in range(warm):
        sim.advance()
    dem = sim.state.grains.dem
    calls0 = dict(sim.step.wall_time)
    builds0 = dem.pairs.builds
    cand0 = dem.walls.candidates.builds
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.advance()
    wall = time.perf_counter() - t0
    p = dem.pairs
    cand = dem.walls.candidates
    contacts = int(np.count_nonzero(p.normal_force != 0.0)) * 2 + len(dem.walls.contacts.keys)
    cost = {k: sim.step.wall_time[k] - calls0[k] for k in calls0}
    import numba

    return {
        "spheres": n, "law": law, "effect": LAWS[law], "material": material, "threads": numba.get_num_threads(),
        "steps": steps,
        "particle_steps_per_s": n * steps / wall, "us_per_particle_step": wall / (n * steps) * 1e6,
        "contacts_per_particle": contacts / n, "pairs_listed_per_particle": p.pairs / n,
        "rebuilds": p.builds - builds0,
        "wall_contacts": len(dem.walls.contacts.keys), "spheres_near_walls": len(cand.lists.sphere),
        "wall_candidates_per_sphere": cand.lists.per_sphere, "candidate_rebuilds": cand.builds - cand0,
        "share": {k: round(v / wall, 3) for k, v in cost.items()},
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[20000, 100000, 300000])
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--warm", type=int, default=20)
    ap.add_argument("--law", choices=sorted(LAWS), default="linear",
                    help="sphere-sphere and sphere-wall contact law (default linear)")
    a = ap.parse_args(argv)
    print(f"law: {a.law} ({LAWS[a.law]})")
    rows = [run(n, a.steps, a.warm, a.law) for n in a.sizes]
    print("| spheres | law | threads | particle-steps/s | us/particle-step | contacts/particle | neighbours | "
          "contacts (pairs + walls) | integrator | pair-list rebuilds | wall candidates |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        s = r["share"]
        pairs = s[r["effect"]]
        print(f"| {r['spheres']} | {r['law']} | {r['threads']} | {r['particle_steps_per_s']:.3g} | "
              f"{r['us_per_particle_step']:.3f} | {r['contacts_per_particle']:.2f} | "
              f"{s['grain_neighbours']:.0%} | {pairs + s['sphere_wall_contact']:.0%} "
              f"({pairs:.0%} + {s['sphere_wall_contact']:.0%}) | {s['dem_integrator']:.0%} | "
              f"{r['rebuilds']} in {r['steps']} steps | {r['wall_candidates_per_sphere']:.1f} cells for "
              f"{r['spheres_near_walls']} spheres ({r['wall_contacts']} contacts), "
              f"{r['candidate_rebuilds']} rebuilds |")
    for r in rows:
        m = r["material"]
        what = (f"k_n = {m['normal_stiffness']:.4g} N/m" if r["law"] == "linear" else
                f"E = {m['young_modulus']:.4g} Pa, nu = {m['poisson_ratio']}")
        print(f"{r['spheres']} spheres: {r['law']} law ({r['effect']}), {what}, e = {m['restitution']}, "
              f"mu = {m['friction']}")
    Path("results/bench_dem/bench.json").write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
