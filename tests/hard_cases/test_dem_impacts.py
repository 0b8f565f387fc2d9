"""Hard DEM cases (issue 21): violent impacts stay stable, read from the runs' own output.

Every run goes through scripts/run's entry point (``stability.run``) and is made twice; each test
asserts no NaN/Inf, no grain outside the walls (the run's watch), granular energy (kinetic +
potential + elastic, ``granular_energy`` probe) not above its start by more than the stated
fraction of its scale, and the same time series twice, bit for bit; then the physical bounds of
its case.  Measured values (one core, December 2026) next to each bound.

``cases/hard/dem_drop_weight_30ms.toml``: the sand-cushion drop weight (2 kg steel clump, radius
0.03 m) into the deposited bed at 30 m/s, sand springs 1e6 N/m, closed box.
- default: the bed cut to its grains below 0.03 m (3262 grains), 2.5 ms (impact, force peak at
  0.64 ms, rebound at 1.6 m/s from 1.9 ms, contact over by 2.4 ms).  Energy growth <= 1e-4 of the
  scale (measured 6.1e-6: leapfrog's contact-energy error; the scale is the 901 J at the start);
  the weight's base (its lowest member) >= one mean grain diameter (5.0 mm) above the floor
  (measured 10.5 mm: 1.95 cm into the 3 cm bed);
  peak force on the weight between half the impact-impedance force P_w = rho_b c v A and the
  rigid-column spring force P_s = v sqrt(M rho_b c^2 A / d) (rho_b the bed's bulk density,
  c = 2 r sqrt(k / m) the long-wave speed of a chain of the mean grain, A the weight's base,
  d the bed depth) (measured P = 69.4 kN, P/P_w = 1.63, P/P_s = 0.39);
  rebound speed <= the grains' restitution 0.3 x the impact speed (measured 1.60 m/s = 0.053 v).
- slow: the full bed (5415 grains, 0.051 m), 12 ms, the same bounds (measured: energy 6.6e-6,
  base 7.5 mm above the floor, P = 51.6 kN = 1.24 P_w = 0.38 P_s, rebound 2.18 m/s = 0.073 v).
- expected failure (xfail strict): the base case's own springs (1e5 N/m, calibrated at 2.2 m/s)
  at 30 m/s: the weight squeezes a grain through the floor (centre at z = -59 um at t = 0.47 ms
  in the 3 cm bed; 0.94 ms in the full bed; still at 2.8e5 N/m).  A linear spring holds at most
  k r = 200 N on a grain before its centre reaches the wall; stopping the weight's 900 J
  within the 5 cm bed takes ~2e4 N.
  Not a defect of the contact code (the centre behind the wall is still pushed back, from the
  nearest feature): the stiffness must grow with the impact speed (overlap ~ v sqrt(m / k)).

``cases/hard/dem_edge_vertex_drops.toml``: two clumps (three spheres, r 10/8/7 mm) and two
polyhedral blocks (40 x 30 x 20 mm) dropped at 3 m/s onto the top edge and the top corner of a
box pedestal (triangle patches), 10 ms (the clumps strike at 0.36 ms, the blocks at 0.2 ms, and all
bounce off outwards; slow: 0.3 s, to where they land on the floor).  Energy growth <= 1e-4
(measured 3.5e-5; slow 3.5e-5).  Per body:
- clumps: each member's centre never closer to the pedestal than its radius less the spring's
  overlap bound v0 sqrt(M / k) = 0.42 mm (M <= 0.0194 kg, the members' volumes without overlap)
  (measured: least gap -0.27 mm on the edge, -0.26 mm on the corner), and clear of it at the end
  (measured 12.9 mm); translational energy 1/2 V^2 + g z never above its start by more than 1e-4
  of it (measured: the start is the largest);
- blocks: the centre never closer to the pedestal than the half thickness 10 mm less
  v0 sqrt(M / k) = 0.73 mm (M = 0.06 kg) (measured 9.74 mm from the edge, 9.68 mm from the
  corner).  Before the blocks touched the walls' convex edges and corners
  (``particle_code/dem/block_wall_edges.py``) they touched walls only through their corner
  spheres, and the edge and the corner passed 9 mm into them (0.99 and 0.52 mm from the centre).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from scene.case import load_case
from tests.conftest import CASES
from tests.hard_cases import stability

SAND = CASES / "hard" / "dem_drop_weight_30ms.toml"
DROPS = CASES / "hard" / "dem_edge_vertex_drops.toml"
G = 9.81
ENERGY_REL = 1e-4

# the default sand run: the bed's grains below 0.03 m, the weight 0.5 mm above them, 2.5 ms
SMALL_BED = ("granular.packing[0].below=0.03", "granular.clumps[0].position=[0.06, 0.06, 0.0305]",
             "time.end=0.0025")


# -- reading the runs ------------------------------------------------------------------------
def first_grains(run: stability.HardRun) -> dict:
    """The grains' fields of the run's first snapshot (particles.h5)."""
    import h5py

    with h5py.File(run.folder / "particles.h5") as f:
        group = f["grains"][sorted(k for k in f["grains"] if k.isdigit())[0]]
        return {k: group[k][()] for k in group}


def rotations(q: np.ndarray) -> np.ndarray:
    """(T, 3, 3) rotation matrices of unit quaternions (T, 4) (w, x, y, z), body -> world."""
    w, x, y, z = q.T
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                     np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                     np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], 1)


def member_centres(run: stability.HardRun, grains: dict, body: int, name: str):
    """World centres (T, M, 3) m of body ``body``'s member spheres at every sample, from its
    position and orientation probes and the members' body-frame offsets; their radii (M,)."""
    rows = np.flatnonzero(grains["body"] == body)
    x = run.series[f"{name}_position"]
    r = rotations(run.series[f"{name}_orientation"])
    return x[:, None, :] + np.einsum("tij,mj->tmi", r, grains["body_offset"][rows]), grains["radius"][rows]


def box_signed_distance(p: np.ndarray, lo, hi) -> np.ndarray:
    """Signed distance (m) of points p (..., 3) to the solid box [lo, hi]: < 0 inside."""
    lo, hi = np.asarray(lo), np.asarray(hi)
    out = np.linalg.norm(np.maximum(np.maximum(lo - p, p - hi), 0.0), axis=-1)
    depth = np.minimum(p - lo, hi - p).min(axis=-1)
    return np.where(depth > 0.0, -depth, out)


def stable(one: stability.HardRun, two: stability.HardRun) -> float:
    """The checks every hard DEM case passes; the energy growth (of its scale)."""
    stability.finite(one)
    stability.inside(one)
    stability.energy_not_growing(one, ENERGY_REL)
    stability.repeatable(one, two)
    return stability.energy_growth(one)


# -- the drop weight at 30 m/s -----------------------------------------------------------------
def check_drop_weight(tmp_path, sets=()):
    one, two = (stability.run(SAND, tmp_path / k, *sets) for k in ("a", "b"))
    growth = stable(one, two)
    case = load_case(SAND, list(sets))
    g = first_grains(one)
    free = g["body"] < 0
    r, m = g["radius"][free], g["mass"][free]
    lo, hi = np.asarray(case["walls"][0]["lo"]), np.asarray(case["walls"][0]["hi"])
    depth = float((g["position"][free, 2] + r).max())
    rho_b = float(m.sum()) / ((hi[0] - lo[0]) * (hi[1] - lo[1]) * depth)
    k = case["granular"]["materials"][0]["normal_stiffness"]
    c = 2.0 * r.mean() * math.sqrt(k / m.mean())     # long-wave speed of a chain of mean grains
    weight = case["granular"]["clumps"][0]
    v0, mass = -weight["velocity"][2], weight["mass"]
    area = math.pi * weight["size_radius"] ** 2
    p_wave = rho_b * c * v0 * area                     # impact impedance force
    p_column = v0 * math.sqrt(mass * rho_b * c * c * area / depth)  # weight on a rigid bed column
    peak = stability.peak(one, "weight_force")
    centres, radii = member_centres(one, g, 0, "weight")
    base = float((centres[..., 2] - radii).min(axis=1).min())
    rebound = float(one.series["weight_velocity"][:, 2].max())
    print(stability.bounds(one, energy_growth=growth, bed_depth_m=depth, base_min_m=base, peak_force_N=peak,
                           P_over_Pwave=peak / p_wave, P_over_Pcolumn=peak / p_column, rebound_m_s=rebound,
                           rebound_over_v0=rebound / v0))
    assert base >= 2.0 * r.mean(), f"the weight's base came within {base * 1e3:.2f} mm of the floor"
    assert 0.5 * p_wave <= peak <= p_column, (
        f"peak force {peak:.4g} N outside [P_wave / 2 = {0.5 * p_wave:.4g}, P_column = {p_column:.4g}] N")
    assert rebound <= 0.3 * v0, f"rebound {rebound:.3g} m/s above 0.3 x {v0:g} m/s"


def test_drop_weight_30ms_small_bed(tmp_path):
    check_drop_weight(tmp_path, SMALL_BED)


@pytest.mark.slow
def test_drop_weight_30ms_full_bed(tmp_path):
    check_drop_weight(tmp_path)


@pytest.mark.xfail(strict=True, raises=AssertionError, reason=(
    "measured: with the base case's sand springs (1e5 N/m, calibrated at 2.2 m/s) the 30 m/s weight "
    "squeezes a grain through the floor at t = 0.47 ms (its centre at z = -59 um; the run stops on the "
    "leak): a linear spring holds at most k r = 200 N on a grain before its centre reaches the wall; "
    "the stiffness must grow with the impact speed"))
def test_drop_weight_30ms_with_the_base_case_springs(tmp_path):
    soft = ("granular.materials[0].normal_stiffness=1e5", "granular.materials[1].normal_stiffness=1e5")
    run = stability.run(SAND, tmp_path / "a", *SMALL_BED, *soft)
    stability.finite(run)
    stability.inside(run)


# -- clumps and blocks onto a wall's edge and vertex --------------------------------------------
PEDESTAL = ([-0.1, -0.1, 0.0], [0.1, 0.1, 0.1])
BODIES = {"clump_edge": 0, "clump_vertex": 1, "block_edge": 2, "block_vertex": 3}
# the pedestal's feature under each body: its top edge (a segment) or top corner (a point)
FEATURES = {"clump_edge": ([0.1, -0.1, 0.1], [0.1, 0.1, 0.1]), "clump_vertex": ([-0.1, 0.1, 0.1], [-0.1, 0.1, 0.1]),
            "block_edge": ([-0.1, -0.1, 0.1], [-0.1, 0.1, 0.1]), "block_vertex": ([0.1, 0.1, 0.1], [0.1, 0.1, 0.1])}


@pytest.fixture(scope="module")
def drops(tmp_path_factory):
    base = tmp_path_factory.mktemp("edge_vertex_drops")
    return [stability.run(DROPS, base / k) for k in ("a", "b")]


def segment_distance(p: np.ndarray, a, b) -> np.ndarray:
    """Distance (m) of points p (..., 3) to the segment [a, b] (a point when a == b)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    s = np.clip(((p - a) @ d) / max(d @ d, 1e-300), 0.0, 1.0) if d @ d > 0 else np.zeros(p.shape[:-1])
    return np.linalg.norm(p - (a + s[..., None] * d), axis=-1)


def spring_overlap_bound(drops_case: dict, body: dict, mass: float) -> float:
    """v0 sqrt(M / k) (m): the largest overlap of a spring-dashpot hit at the body's speed v0 by a
    mass <= M (the 0.5 mm of fall before the impact add 0.05 % to v0)."""
    k = drops_case["granular"]["materials"][0]["normal_stiffness"]
    return float(np.linalg.norm(body["velocity"])) * math.sqrt(mass / k)


def translational_energy_excess(run: stability.HardRun, name: str) -> float:
    """Largest 1/2 V^2 + g z of the body above its start, over the start (J/kg over J/kg)."""
    v, x = run.series[f"{name}_velocity"], run.series[f"{name}_position"]
    e = 0.5 * np.einsum("ij,ij->i", v, v) + G * x[:, 2]
    return float((e - e[0]).max() / e[0])


def test_edge_vertex_drops_stable(drops):
    growth = stable(*drops)
    print(stability.bounds(drops[0], energy_growth=growth))


def check_clump(run: stability.HardRun, name: str):
    case = load_case(DROPS)
    clump = case["granular"]["clumps"][BODIES[name]]
    rho = case["granular"]["materials"][0]["density"]
    mass_bound = rho * sum(4.0 / 3.0 * math.pi * m["radius"] ** 3 for m in clump["members"])
    tol = spring_overlap_bound(case, clump, mass_bound)
    centres, radii = member_centres(run, first_grains(run), BODIES[name], name)
    gap = box_signed_distance(centres, *PEDESTAL) - radii           # (T, M): < 0 overlapping the pedestal
    near = (segment_distance(centres, *FEATURES[name]) - radii).min()
    excess = translational_energy_excess(run, name)
    end = run.series[f"{name}_position"][-1]
    print(stability.bounds(run, body=name, least_gap_mm=1e3 * gap.min(), gap_bound_mm=-1e3 * tol,
                           least_gap_to_feature_mm=1e3 * near, end_gap_mm=1e3 * gap[-1].min(), energy_excess=excess,
                           end_position=np.round(end, 4).tolist()))
    assert gap.min() >= -tol, f"{name}: a member {-gap.min() * 1e3:.3f} mm into the pedestal (bound {tol * 1e3:.3f})"
    assert gap[-1].min() > 0.0, f"{name}: still touching the pedestal at the end (bounced off: expected)"
    assert excess <= 1e-4, f"{name}: 1/2 V^2 + g z rose by {excess:.3g} of its start"


def check_block(run: stability.HardRun, name: str):
    case = load_case(DROPS)
    block = case["granular"]["blocks"][BODIES[name] - len(case["granular"]["clumps"])]
    size = np.asarray(block["size"])
    tol = spring_overlap_bound(case, block, case["granular"]["materials"][0]["density"] * float(np.prod(size)))
    x = run.series[f"{name}_position"]
    gap = box_signed_distance(x, *PEDESTAL)              # any pedestal point this close is inside the block
    near = segment_distance(x, *FEATURES[name]).min()
    excess = translational_energy_excess(run, name)
    print(stability.bounds(run, body=name, least_centre_distance_mm=1e3 * gap.min(),
                           bound_mm=1e3 * (0.5 * size.min() - tol), least_distance_to_feature_mm=1e3 * near,
                           energy_excess=excess, end_position=np.round(x[-1], 4).tolist()))
    assert gap.min() >= 0.5 * size.min() - tol, (
        f"{name}: centre {gap.min() * 1e3:.2f} mm from the pedestal, the half thickness is {500 * size.min():.1f} mm")
    assert excess <= 1e-4


@pytest.mark.parametrize("feature", ["edge", "vertex"])
def test_clump_dropped_on_wall(drops, feature):
    check_clump(drops[0], f"clump_{feature}")


@pytest.mark.parametrize("feature", ["edge", "vertex"])
def test_block_dropped_on_wall(drops, feature):
    check_block(drops[0], f"block_{feature}")


@pytest.mark.slow
def test_edge_vertex_drops_to_the_floor(tmp_path):
    """0.3 s: every body bounces off its edge or corner, flies outwards and lands on the floor."""
    one, two = (stability.run(DROPS, tmp_path / k, "time.end=0.3") for k in ("a", "b"))
    growth = stable(one, two)
    print(stability.bounds(one, energy_growth=growth))
    for name in BODIES:
        (check_clump if name.startswith("clump") else check_block)(one, name)
        end = one.series[f"{name}_position"][-1]
        assert end[2] < 0.5 * PEDESTAL[1][2] and box_signed_distance(end, *PEDESTAL) > 0.0, (
            f"{name}: ends at {end}, not on the floor beside the pedestal")
