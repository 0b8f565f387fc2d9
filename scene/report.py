"""What a finished run reports beyond its raw series: impacts, design maxima, the energy
budget, the cost split, and plots (written into ``summary.json`` and ``plots/``).

Called by the launcher after the programs' series and summaries are merged; it reads only
``timeseries.h5`` and the case, so it can be rerun on any results folder
(``python -m scene.report RESULTS_DIR CASE``).  Each part runs when the series it needs exist.

- ``impacts`` (``[output.impacts]``): scene/impacts.py on a ``wall_pressure_map`` probe.
- ``design``: the structure side's maxima (base shear, overturning moment, von Mises stress,
  monitor displacements) plus the largest free-surface elevation at the ``water_height``
  gauges (above the still level of the fill) and the largest roof force.
- ``energy_budget`` (an ``energy_budget`` probe): from the start of the base excitation,
  input work (base excitation on fluid and structure), energy change of fluid and structure,
  what was dissipated (viscosity, delta-SPH, structural damping), the work exchanged at the
  interface from both sides, and the residual = change + dissipated - input.
- ``cost``: particles, DOF, coupling steps, wall time per simulated second split into
  fluid, structure and coupling exchange.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import h5py
import numpy as np

from .impacts import find_impacts

# fluid energy terms that turn mechanical energy into heat (booked as negative work or internal energy)
DISSIPATIVE = ("work_artificial_viscosity", "work_laminar_viscosity", "work_wall_viscosity",
               "work_settling_damping", "internal_delta_sph")
# fluid terms that exchange energy with the walls
WALL_EXCHANGE = ("work_wall_pressure", "work_wall_repulsion", "internal_wall_weight", "work_particle_walls")


def _fill_level(case: dict) -> float | None:
    regions = (case.get("fluid") or {}).get("regions", [])
    tops = [r["base_center"][2] + r["height"] for r in regions if r["shape"] == "cylinder"]
    tops += [r["max"][-1] for r in regions if r["shape"] in ("box", "rectangle")]
    return max(tops) if tops else None


def _series(f: h5py.File, name: str) -> np.ndarray | None:
    return f[name][()] if name in f else None


def impacts(f: h5py.File, case: dict) -> dict | None:
    spec = case["output"]["impacts"]
    if spec is None or spec["probe"] not in f:
        return None
    d = f[spec["probe"]]
    return find_impacts(f["time"][()], d[()], d.attrs["vertex_area_m2"], d.attrs["vertex_position_m"],
                        spec["threshold"], spec["min_gap"])


def design(f: h5py.File, case: dict, summary: dict) -> dict:
    out = dict(summary.get("fem", {}).get("design", {}))
    level = _fill_level(case)
    gauges = [p for p in case["probes"] if p["kind"] == "water_height" and p["name"] in f]
    if gauges and level is not None:
        heights = [f[p["name"]][()] + p["point"][-1] - level for p in gauges]
        out["max_wave_height_m"] = float(max(h.max() for h in heights))
        out["max_wave_height_at"] = gauges[int(np.argmax([h.max() for h in heights]))]["name"]
    base = case["effects"].get("base_excitation")
    region = next((r for r in (case.get("fluid") or {}).get("regions", []) if r["shape"] == "cylinder"), None)
    if base is not None and base["kind"] == "record" and "_excitation" in case and region is not None:
        from .excitation import GroundMotion, spectral_acceleration
        from .sloshing import housner_wave_height

        ground = GroundMotion(base, case["case"]["dimension"], case.get("_file"))
        period = case["_excitation"]["period_s"]
        horizontal = np.hypot(ground.values[:, 0], ground.values[:, 1])
        # the larger horizontal component's spectrum (the record here acts along one axis)
        sa = max(spectral_acceleration(ground.times, ground.values[:, k], period) for k in (0, 1))
        out["record_spectral_acceleration_m_s2"] = sa
        out["record_peak_ground_acceleration_m_s2"] = float(horizontal.max())
        out["housner_wave_height_m"] = housner_wave_height(region["radius"], sa)
    forces = [p["name"] for p in case["probes"] if p["kind"] == "wall_force" and p["name"] in f]
    for name in forces:
        out[f"max_{name}_N"] = float(np.linalg.norm(f[name][()], axis=-1).max(initial=0.0))
    return out


def energy_budget(f: h5py.File, case: dict) -> dict | None:
    probes = [p["name"] for p in case["probes"] if p["kind"] == "energy_budget"]
    if not probes or probes[0] not in f:
        return None
    g = f[probes[0]]
    t = f["time"][()]
    base = case["effects"].get("base_excitation")
    t0 = base["start"] if base is not None else 0.0
    i0 = int(np.searchsorted(t, t0 - 1e-12))

    def change(a):
        return float(a[-1] - a[i0])

    fluid = {k: g[k][()] for k in g}
    out = {"from_s": float(t[i0]), "to_s": float(t[-1])}
    dissipated = {k: -change(fluid[k]) for k in DISSIPATIVE if k in fluid}
    exchange_fluid = sum(change(fluid[k]) for k in WALL_EXCHANGE if k in fluid)
    input_work = change(fluid["work_base_excitation"]) if "work_base_excitation" in fluid else 0.0
    fluid_change = change(fluid["total"])
    structure_change = 0.0
    interface_work = None
    if "structure/energy" in f:
        s = f["structure/energy"]
        ts = f["structure/time"][()]
        j0 = min(int(np.searchsorted(ts, t0 - 1e-12)), len(ts) - 1)  # the state at t0
        ds = {k: float(s[k][-1] - (s[k][j0] if t0 > 0 else 0.0)) for k in s}
        structure_change = ds["kinetic"] + ds["strain"]
        interface_work = ds["interface_work"]
        input_work += ds["external_work"] - ds["interface_work"]  # -M 1 a_g (and prescribed loads)
        dissipated["structure_damping"] = ds["damping_loss"]
    residual = fluid_change + structure_change + sum(dissipated.values()) - input_work
    out.update({
        "input_work_J": input_work, "fluid_energy_change_J": fluid_change,
        "structure_energy_change_J": structure_change, "dissipated_J": dissipated,
        "fluid_work_on_walls_J": -exchange_fluid,
        "interface_work_on_structure_J": interface_work,
        "fluid_integration_residual_J": change(fluid["residual"]),
        "residual_J": residual,
        "residual_fraction_of_input": residual / input_work if input_work else None,
    })
    return out


def cost(summary: dict) -> dict:
    p, s = summary.get("particle", {}), summary.get("fem", {}).get("structure", {})
    t_end = summary.get("t_end") or 0.0
    out = {"particles": summary.get("particles", {}).get("fluid"), "dof": s.get("dof"),
           "coupling_steps": p.get("coupling", {}).get("steps"), "particle_steps": p.get("steps"),
           "wall_time_s": summary.get("wall_time_s")}
    if t_end > 0 and out["wall_time_s"]:
        exchange = p.get("coupling", {}).get("exchange_wall_time_s", 0.0)
        structure = s.get("solve_wall_time_s", 0.0) + s.get("setup_wall_time_s", 0.0)
        fluid = max(p.get("wall_time_s", 0.0) - exchange, 0.0)
        out.update({"wall_s_per_sim_s": out["wall_time_s"] / t_end,
                    "fluid_s": fluid, "structure_s": structure,
                    "coupling_s": max(exchange - s.get("solve_wall_time_s", 0.0), 0.0) if s else 0.0})
    return out


def report(out_dir: Path, case: dict, summary: dict) -> dict:
    """Add the report's parts to ``summary`` (returned) and write the plots."""
    out_dir = Path(out_dir)
    path = out_dir / "timeseries.h5"
    if not path.is_file():
        return summary
    with h5py.File(path, "r") as f:
        found = impacts(f, case)
        if found is not None:
            summary["impacts"] = found
        summary["design"] = design(f, case, summary)
        budget = energy_budget(f, case)
        if budget is not None:
            summary["energy_budget"] = budget
    summary["cost"] = cost(summary)
    if case["output"]["plots"]:
        from .plots import plot_timeseries

        summary["plots"] = [str(p) for p in plot_timeseries(path, out_dir / "plots")]
    return summary


def main(argv=None) -> int:
    from .case import load_case

    args = sys.argv[1:] if argv is None else argv
    out_dir, case = Path(args[0]), load_case(args[1], args[2:])
    summary = json.loads((out_dir / "summary.json").read_text())
    summary = report(out_dir, case, summary)
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    print(json.dumps({k: summary.get(k) for k in ("impacts", "design", "energy_budget", "cost")}, indent=2,
                     default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
