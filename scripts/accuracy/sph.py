"""SPH cases of the accuracy/cost study, from their case files with overrides, scored as the tests score them.

==============  ==========================================  =========================================
case            methods                                     error (target)
==============  ==========================================  =========================================
poiseuille      Morris quintic h = dp; Wendland C2 h = 1.3, max |u - u_Morris eq. 21| / u_max at
couette         1.5 dp (the quintic's 3 dp support) and     t = 0.6 s (1 %); plate speed for Couette
                2 dp; L/dp = 20, 30, 40, 60
poiseuille_     wall-weight plates, Wendland C2 h = 1.5 dp,  the same (1 %)
wall_weights    the wall's no-slip mirror moving with it or
                extrapolated; L/dp = 20, 40, 60
hydrostatic     2D box (H = 0.2 m): WCSPH with particle     pressure L2 over particles deeper than
                walls (Adami) or wall weights; projection   3 dp / (rho0 g H) at the end, 2 s (2 %);
                ISPH with wall weights; dp = 0.04 .. 0.005  and max speed / sqrt(g H) (1e-3)
hydrostatic_    3D cylinder R = H = 0.1 m: WCSPH symmetric or   the box's metric at 0.5 s (2 %)
cylinder        consistent pressure gradient, projection;
                dp = 0.02, 0.0125, 0.01 m
squeezed_       sphere R = 0.1 m squeezed and released at     largest |V_fluid / V_enclosed - 1|, most
sphere          2 Hz, wall weights + curvature; R/dp 6-10    squeezed and at the end (1 %)
sloshing        2D tank L = 0.2 m, the four kernels above;  |T1 / T1_linear - 1| of the free first
                L/dp = 20, 30, 40                           mode (2 %)
sloshing_       3D cylinder R = 0.1 m of triangle patches,   the same for the m = 1 mode (2 %)
cylinder        wall weights with and without curvature;
                R/dp = 8, 10, 12
spheric         SPHERIC Test 2 (MARIN), WCSPH with wall      larger of H2, H4 RMS over 0-2 s / 0.55 m
                weights; dp = 0.055, 0.05, 0.04 m           (0.05 m: VALIDATION.md)
==============  ==========================================  =========================================

The channels are 16 dp long (periodic) with 4 dp thick plates at every resolution.  No spacing
divides the SPHERIC column's 1.228 x 1 x 0.55 m: its lattice fills it short by less than a spacing
along each axis (the case check warns): 2.5 %, 2.3 % and 7.6 % of the water at dp = 0.055, 0.05 and
0.04 m (the height 0.52 m instead of 0.55 at 0.04 m, as in ``scripts/spheric_dam_break.py``'s
runs).  Runs below ``sph.pairs.SERIAL_BELOW`` particles use one numba thread, as in production.
"""
from __future__ import annotations

import time

import numpy as np

from tests.sph import analytic, harness, wall_cases  # the references the tests use

from . import Study

CHANNEL_L, CHANNEL_NU, POISEUILLE_F, COUETTE_V0 = 1e-3, 1e-6, 1e-4, 1.25e-5
SLOSH_L, SLOSH_DEPTH, HYDRO_H = 0.2, 0.1, 0.2
KERNELS = {"Morris quintic h=dp": ("morris_quintic", 1.0),
           "Wendland C2 h=1.3dp": ("wendland_c2", 1.3),
           "Wendland C2 h=1.5dp": ("wendland_c2", 1.5),
           "Wendland C2 h=2dp": ("wendland_c2", 2.0)}
CYLINDER_CASES = {"WCSPH symmetric gradient": "sph_ww_hydrostatic_cylinder.toml",
                  "WCSPH consistent gradient": "sph_ww_hydrostatic_cylinder_consistent.toml",
                  "projection": "isph_ww_hydrostatic_cylinder.toml"}
CYLINDER_H, CYLINDER_END = 0.1, 0.5     # s: past the projection case's damped start (0.3 s)
SQUEEZE_R = 0.1
HYDRO_CASES = {"WCSPH particle walls": "sph_hydrostatic_box.toml",
               "WCSPH wall weights": "sph_ww_hydrostatic_box.toml",
               "projection wall weights": "isph_ww_hydrostatic_box.toml"}


def kernel_overrides(method: str) -> list[str]:
    kernel, ratio = KERNELS[method]
    return [f'fluid.kernel="{kernel}"', f"fluid.smoothing_ratio={ratio}"]


def run_case(path, sets, probes=(), every=0.005) -> tuple:
    """(simulation at its end, recorded probes, result fields) of a case file run to its end here."""
    from particle_code.program import Simulation

    sim = Simulation(harness.load(path, sets))
    sim.advance(sim.time_step())    # untimed: loads the kernels from numba's cache, builds the wall tables
    first = sim.state.steps
    start = time.perf_counter()
    recorded = harness.record_probes(sim, list(probes), every)
    wall = time.perf_counter() - start
    st = sim.state
    n_wall = st.boundary.count if getattr(st, "boundary", None) is not None else 0
    out = {"size": st.fluid.count + n_wall, "size_kind": "particles", "steps": st.steps, "wall_s": wall,
           "us_per_particle_step": 1e6 * wall / ((st.steps - first) * (st.fluid.count + n_wall))}
    return sim, recorded, out


def channel(which: str):
    def run(method: str, res: str) -> dict:
        L = CHANNEL_L
        dp = L / int(res.split("/")[1])
        length, plate = 16 * dp, 4 * dp       # 16 dp: 3 cut-offs of the widest support (4.4 dp with the skin)
        sets = kernel_overrides(method) + [
            f"fluid.spacing={dp}", f"fluid.periodic_length=[{length}, 0.0]", f"fluid.regions[0].max=[{length}, {L}]",
            f"effects.particle_walls.regions[0].min=[0.0, {-plate}]",
            f"effects.particle_walls.regions[0].max=[{length}, 0.0]",
            f"effects.particle_walls.regions[1].max=[{length}, {L + plate}]"]
        sim, _, out = run_case(harness.CASES / f"sph_{which}.toml", sets)
        return {**out, "error": channel_error(sim, which)}
    return run


def channel_error(sim, which: str) -> float:
    """max |u - u_Morris(y, t)| / u_max (Poiseuille) or / the plate speed (Couette) at the run's end."""
    L = CHANNEL_L
    f = sim.state.fluid
    y, u, t = f["position"][:, 1], f["velocity"][:, 0], sim.state.t
    if which == "poiseuille":
        ref, scale = analytic.poiseuille(y, t, POISEUILLE_F, CHANNEL_NU, L), POISEUILLE_F * L * L / (8 * CHANNEL_NU)
    else:
        ref, scale = analytic.couette(y, t, COUETTE_V0, CHANNEL_NU, L), COUETTE_V0
    return float(np.abs(u - ref).max() / scale)


WALL_MIRRORS = {"wall weights, mirror moving with the wall": "wall",
                "wall weights, extrapolated mirror": "extrapolated"}


def channel_wall_weights(method: str, res: str) -> dict:
    """Poiseuille between wall-weight plates (``sph_poiseuille_wall_weights``, Wendland C2 h = 1.5 dp,
    24 dp long), scored as the particle-wall channel."""
    L = CHANNEL_L
    dp = L / int(res.split("/")[1])
    length = 24 * dp
    sets = [f"fluid.spacing={dp}", f"walls[0].spacing={dp}", f"fluid.periodic_length=[{length}, 0.0]",
            f"fluid.regions[0].max=[{length}, {L}]", f"walls[0].hi=[{length + 1e-3}, {L}]",
            f'effects.wall_viscosity.mirror_velocity="{WALL_MIRRORS[method]}"']
    sim, _, out = run_case(harness.CASES / "sph_poiseuille_wall_weights.toml", sets)
    return {**out, "error": channel_error(sim, "poiseuille")}


def hydrostatic(method: str, res: str) -> dict:
    dp = float(res.split("=")[1])
    sets = [f"fluid.spacing={dp}"] + ([f"walls[0].spacing={dp}"] if "wall weights" in method else [])
    sim, _, out = run_case(harness.CASES / HYDRO_CASES[method], sets)
    err, vmax = wall_cases.hydrostatic_errors(sim.state, HYDRO_H, 3 * dp)
    return {**out, "error": err, "max_speed_sqrt_gH": vmax}


def hydrostatic_cylinder(method: str, res: str) -> dict:
    dp = float(res.split("=")[1])
    sim, _, out = run_case(harness.CASES / CYLINDER_CASES[method],
                           [f"fluid.spacing={dp}", f"walls[0].spacing={dp}", f"time.end={CYLINDER_END}"])
    err, vmax = wall_cases.hydrostatic_errors(sim.state, CYLINDER_H, 3 * dp)
    return {**out, "error": err, "max_speed_sqrt_gH": vmax}


def squeezed_sphere(method: str, res: str) -> dict:
    """Largest |fluid volume / enclosed volume - 1| at the most squeezed moment and at the end (2 Hz)."""
    from tests.sph.test_deforming_sphere import mesh_volume

    dp = SQUEEZE_R / int(res.split("/")[1])
    path = harness.CASES / "sph_squeezed_sphere.toml"
    t0 = harness.load(path)["effects"]["wall_motion"]["walls"][0]["start"]
    f = 2.0
    sim, _, out = run_case(path, [f"fluid.spacing={dp}", f"walls[0].spacing={dp}",
                                  f"effects.wall_motion.walls[0].frequency={f}", f"time.end={t0 + 0.5 / f}"])
    fl = sim.state.fluid
    mid = float((fl["mass"] / fl["density"]).sum()) / mesh_volume(sim.state.walls) - 1
    start = time.perf_counter()
    harness.run_until(sim, t0 + 1.0 / f)
    out["wall_s"] += time.perf_counter() - start
    out["steps"] = sim.state.steps
    end = float((fl["mass"] / fl["density"]).sum()) / mesh_volume(sim.state.walls) - 1
    return {**out, "error": max(abs(mid), abs(end)), "volume_error_squeezed": mid, "volume_error_end": end}


def sloshing(method: str, res: str) -> dict:
    dp = SLOSH_L / int(res.split("/")[1])
    sim, (t, rec), out = run_case(harness.CASES / "sph_sloshing_rect.toml",
                                  kernel_overrides(method) + [f"fluid.spacing={dp}"], ["eta_left"])
    free = t > 0.8                          # the excitation cycle ends at 0.53 s
    period, crossings = harness.zero_crossing_period(t[free], rec["eta_left"][free])
    return {**out, "error": abs(period / analytic.sloshing_period(SLOSH_L, SLOSH_DEPTH) - 1), "period_s": period}


CYLINDER_SLOSH_R = 0.1
SLOSH_CYLINDER_METHODS = {"wall weights + curvature": [], "wall weights, flat tables": ["effects.wall_weight.curvature=false"]}


def sloshing_cylinder(method: str, res: str) -> dict:
    """The first (m = 1) mode's period in the upright cylinder, from the two gauges' difference (the test's)."""
    dp = CYLINDER_SLOSH_R / int(res.split("/")[1])
    sim, (t, rec), out = run_case(harness.CASES / "sph_sloshing_cylinder.toml",
                                  SLOSH_CYLINDER_METHODS[method] + [f"fluid.spacing={dp}"], ["eta_east", "eta_west"])
    free = t > 0.3                          # the half cycle of excitation ends at 0.24 s
    period, crossings = harness.zero_crossing_period(t[free], rec["eta_east"][free] - rec["eta_west"][free])
    ref = analytic.cylinder_sloshing_period(CYLINDER_SLOSH_R, 0.1)
    return {**out, "error": abs(period / ref - 1), "period_s": period, "crossings": crossings}


SPHERIC_COLUMN = 0.55      # m: the water column's height, the scale of the gauges' errors


def spheric_dam_break(method: str, res: str) -> dict:
    """SPHERIC Test 2 to 2 s against the MARIN measurement (``scene.spheric``: H2, H4 RMS, P1's peak)."""
    from scene import spheric
    from scripts import spheric_dam_break as study

    dp = float(res.split("=")[1])
    sim, (t, rec), out = run_case(harness.CASES / "spheric_dam_break.toml", study.overrides(dp, 2.0),
                                  ["P1", "H2", "H4"], every=1e-3)
    errs = spheric.errors({"time": t, **rec})
    return {**out, "error": max(errs["H2_rms_m"], errs["H4_rms_m"]) / SPHERIC_COLUMN,
            **{k: errs[k] for k in ("H2_rms_m", "H4_rms_m", "P1_peak_time_error_s", "P1_peak_relative_error")}}


CHANNEL_LADDER = [(f"L/{n}", CHANNEL_L / n) for n in (20, 30, 40, 60)]
STUDIES = [
    Study("poiseuille", "Poiseuille flow (plane channel, start-up)",
          "max |u - u_Morris(y, t)| / u_max at t = 0.6 s", 0.01, list(KERNELS), CHANNEL_LADDER,
          channel("poiseuille"), quick=["L/20", "L/30", "L/40"]),
    Study("poiseuille_wall_weights", "Poiseuille flow between wall-weight plates (Wendland C2 h = 1.5 dp)",
          "max |u - u_Morris(y, t)| / u_max at t = 0.6 s", 0.01, list(WALL_MIRRORS),
          [(f"L/{n}", CHANNEL_L / n) for n in (20, 40, 60)], channel_wall_weights, quick=["L/20", "L/40"]),
    Study("couette", "Couette flow (plane channel, start-up)",
          "max |u - u_Morris(y, t)| / plate speed at t = 0.6 s", 0.01, list(KERNELS), CHANNEL_LADDER,
          channel("couette"), quick=["L/20", "L/30", "L/40"]),
    Study("hydrostatic", "Hydrostatic 2D box (H = 0.2 m, 2 s)",
          "L2 of p - rho0 g (H - z) over particles deeper than 3 dp / (rho0 g H)", 0.02, list(HYDRO_CASES),
          [(f"dp={dp}", dp) for dp in (0.04, 0.02, 0.01, 0.005)], hydrostatic,
          quick=["dp=0.04", "dp=0.02", "dp=0.01"]),
    Study("hydrostatic_cylinder", "Hydrostatic upright cylinder of triangle patches (3D, R = H = 0.1 m, 0.5 s)",
          "L2 of p - rho0 g (H - z) over particles deeper than 3 dp / (rho0 g H)", 0.02, list(CYLINDER_CASES),
          [(f"dp={dp}", dp) for dp in (0.02, 0.0125, 0.01)], hydrostatic_cylinder, quick=["dp=0.02"]),
    Study("squeezed_sphere", "Water-filled sphere squeezed and released at 2 Hz (R = 0.1 m)",
          "largest |fluid volume / enclosed volume - 1| (most squeezed, end)", 0.01, ["wall weights + curvature"],
          [(f"R/{n}", SQUEEZE_R / n) for n in (6, 8, 10)], squeezed_sphere, quick=["R/6", "R/8"]),
    Study("sloshing", "Rectangular sloshing (2D, L = 0.2 m, depth 0.1 m)",
          "|T1 / T1_linear - 1| of the free first mode after one cycle of excitation", 0.02, list(KERNELS),
          [(f"L/{n}", SLOSH_L / n) for n in (20, 30, 40)], sloshing),
    Study("sloshing_cylinder", "Cylindrical sloshing (3D, R = 0.1 m, depth 0.1 m, triangle patches)",
          "|T1 / T1_linear - 1| of the free m = 1 mode after half a cycle of excitation", 0.02,
          list(SLOSH_CYLINDER_METHODS), [(f"R/{n}", CYLINDER_SLOSH_R / n) for n in (8, 10, 12)], sloshing_cylinder,
          quick=["R/8"]),
    Study("spheric", "SPHERIC Test 2 dam break on a box (3D, MARIN experiment, 0-2 s)",
          "the larger water-height RMS error of gauges H2, H4 over 0-2 s / column height 0.55 m", 0.05 / SPHERIC_COLUMN,
          ["WCSPH wall weights"], [(f"dp={dp}", dp) for dp in (0.055, 0.05, 0.04)], spheric_dam_break,
          quick=["dp=0.055"]),
]
