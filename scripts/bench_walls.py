"""Timing of the wall queries (not a test): python scripts/bench_walls.py [threads [bin_size/cutoff]]

1e5 particles filling an upright cylindrical tank of ~1e4 triangles, cutoff 3h
(h = 1.3 dp), as the SPH wall terms would query it every step; and DEM spheres
of radius dp/2 against the same walls.  The nearest-wall query runs over the
bins and over each particle's wall candidates (the cells within the cutoff + a
skin, ``walls.query.candidates``; listing them costs one bin scan), for the
skins the SPH wall weights may use.
"""
import sys
import time

import numba
import numpy as np

from particle_code.walls import shapes
from particle_code.walls.query import build_wall_bins, nearest_wall, sphere_contacts, wall_candidates


def best_of(f, n=5):
    f()
    t = []
    for _ in range(n):
        t0 = time.perf_counter()
        f()
        t.append(time.perf_counter() - t0)
    return min(t)


def main():
    if len(sys.argv) > 1:
        numba.set_num_threads(int(sys.argv[1]))
    tank = shapes.cylinder(0.5, 1.0, 0.0265, base=True, roof=False)
    rng = np.random.default_rng(0)
    n = 100_000
    volume = np.pi * 0.25 * 1.0
    dp = (volume / n) ** (1 / 3)
    r = 0.5 * np.sqrt(rng.uniform(0, 1, n))
    a = rng.uniform(0, 2 * np.pi, n)
    pos = np.stack([r * np.cos(a), r * np.sin(a), rng.uniform(0, 1, n)], 1)
    cutoff = 3 * 1.3 * dp
    frac = float(sys.argv[2]) if len(sys.argv) > 2 else 0.5
    t_bins = best_of(lambda: build_wall_bins(tank, cutoff, bin_size=frac * cutoff))
    bins = build_wall_bins(tank, cutoff, bin_size=frac * cutoff)
    t_nw = best_of(lambda: nearest_wall(pos, tank, bins))
    hits = nearest_wall(pos, tank, bins)
    radii = np.full(n, 0.5 * dp)
    dem_bins = build_wall_bins(tank, 0.5 * dp)       # DEM bins: cutoff = largest radius
    t_sc = best_of(lambda: sphere_contacts(pos, radii, tank, dem_bins))
    c = sphere_contacts(pos, radii, tank, dem_bins)
    print(f"threads {numba.get_num_threads()}; {tank.n_cells} triangles, {n} particles, "
          f"cutoff {cutoff:.4f} m, bins {bins.n_bins.tolist()}, {bins.entries_per_cell:.1f} bin entries/cell")
    print(f"build_wall_bins {t_bins * 1e3:.1f} ms; nearest_wall {t_nw * 1e3:.1f} ms "
          f"({n / t_nw:.3g} particles/s, {np.mean(hits.cell >= 0):.1%} within cutoff); "
          f"sphere_contacts {t_sc * 1e3:.1f} ms ({len(c.sphere)} contacts)")
    print("| candidate skin / cutoff | cells per particle | listing (ms) | nearest_wall (ms) | vs the bins |")
    print("|---|---|---|---|---|")
    for skin in (0.1, 0.25, 0.5):
        reach = np.full(n, (1 + skin) * cutoff)
        cbins = build_wall_bins(tank, (1 + skin) * cutoff, bin_size=frac * (1 + skin) * cutoff)
        t_list = best_of(lambda: wall_candidates(pos, reach, tank, cbins))
        cand = wall_candidates(pos, reach, tank, cbins)
        t_c = best_of(lambda: nearest_wall(pos, tank, cbins, cutoff, cand))
        print(f"| {skin:g} | {cand.per_sphere:.1f} | {t_list * 1e3:.1f} | {t_c * 1e3:.1f} | {t_nw / t_c:.2f}x |")


if __name__ == "__main__":
    main()
