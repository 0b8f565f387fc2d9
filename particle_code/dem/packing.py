"""Random sphere packings by gravity deposition, saved to and read from .npz / .h5.

``deposit(...)`` fills a box loosely with spheres of a size distribution (uniform
in [r_min, r_max], or a list of (radius, fraction)), lets them fall under gravity
into an open-top box of walls, with friction, until the kinetic energy per grain
is below ``ke_tol`` times m g r (settled), and returns positions and radii.
``save_packing`` / ``load_packing`` write / read them (``positions`` (N, 3) m,
``radii`` (N,) m, plus the box and the settling statistics as attributes), so a
sand bed is made once and used by many cases (``[[granular.packing]]``).

    python -m particle_code.dem.packing OUT.npz --box 0 0 0 0.1 0.1 0.1 --rmin 0.0018 --rmax 0.0022
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np


def save_packing(path, positions, radii, **attrs) -> None:
    path = Path(path)
    if path.suffix == ".npz":
        np.savez(path, positions=positions, radii=radii, **{k: np.asarray(v) for k, v in attrs.items()})
    else:
        import h5py

        with h5py.File(path, "w") as f:
            f.create_dataset("positions", data=positions).attrs["unit"] = "m"
            f.create_dataset("radii", data=radii).attrs["unit"] = "m"
            for k, v in attrs.items():
                f.attrs[k] = v


def load_packing(path) -> tuple[np.ndarray, np.ndarray]:
    """(positions (N, 3) m, radii (N,) m) of a packing file."""
    path = Path(path)
    if path.suffix == ".npz":
        with np.load(path) as d:
            return np.array(d["positions"], float), np.array(d["radii"], float)
    import h5py

    with h5py.File(path, "r") as f:
        return np.array(f["positions"], float), np.array(f["radii"], float)


def loose_fill(box_min, box_max, r_min, r_max, fill_height, seed=0):
    """Spheres on a cubic lattice of pitch 2.1 r_max in the box up to ``fill_height`` (m), radii uniform
    in [r_min, r_max] and jittered in their cells (no initial overlaps)."""
    lo = np.asarray(box_min, float)
    hi = np.asarray(box_max, float)
    a = 2.1 * r_max
    axes = [np.arange(lo[k] + r_max * 1.05, (hi[k] if k < 2 else lo[2] + fill_height) - r_max * 1.05 + 1e-12, a)
            for k in range(3)]
    pos = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    rng = np.random.default_rng(seed)
    radii = rng.uniform(r_min, r_max, len(pos))
    pos += rng.uniform(-1, 1, pos.shape) * (0.5 * a - radii[:, None]) * 0.9
    return pos, radii


def toml_text(data: dict) -> str:
    """A TOML document of nested tables, lists of tables and plain values (enough for case files)."""
    def val(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, (list, tuple, np.ndarray)):
            return "[" + ", ".join(val(x) for x in v) + "]"
        if isinstance(v, (float, np.floating)):
            return repr(float(v))
        return str(v)

    lines = []

    def table(prefix, d):
        plain = {k: v for k, v in d.items() if not isinstance(v, dict) and not _is_table_list(v)}
        for k, v in plain.items():
            lines.append(f"{k} = {val(v)}")
        for k, v in d.items():
            name = f"{prefix}.{k}" if prefix else k
            if isinstance(v, dict):
                lines.append(f"\n[{name}]")
                table(name, v)
            elif _is_table_list(v):
                for item in v:
                    lines.append(f"\n[[{name}]]")
                    table(name, item)
    table("", data)
    return "\n".join(lines) + "\n"


def _is_table_list(v) -> bool:
    return isinstance(v, list) and len(v) > 0 and all(isinstance(x, dict) for x in v)


def deposition_case(box_min, box_max, pos_file, material, stiffness, end, name="deposition"):
    """Case data (a dict for ``toml_text``) of a deposition run: the loose fill read from ``pos_file``."""
    lo, hi = list(map(float, box_min)), list(map(float, box_max))
    top = [hi[0], hi[1], lo[2] + 3 * (hi[2] - lo[2])]
    return {
        "case": {"name": name, "dimension": 3, "description": "gravity deposition of a sphere packing"},
        "time": {"end": float(end)},
        "granular": {"materials": [{"name": "grain", "normal_stiffness": float(stiffness), **material}],
                     "packing": [{"file": str(pos_file), "material": "grain"}]},
        "walls": [{"name": "box", "shape": "box", "lo": lo, "hi": top, "open_top": True,
                   "spacing": float(min(hi[0] - lo[0], hi[1] - lo[1]) / 4)}],
        "effects": {"grain_neighbours": {}, "linear_spring_dashpot": {}, "sphere_wall_contact": {},
                    "gravity": {}, "dem_integrator": {}},
        "probes": [{"name": "energy", "kind": "granular_energy"}],
    }


def deposit(box_min, box_max, r_min, r_max, fill_height, density=2650.0, stiffness=None, friction=0.5,
            restitution=0.3, seed=0, ke_tol=1e-4, max_time=1.5, check_every=0.02, progress=None, workdir=None):
    """Settle a loose fill under gravity in an open box; return (positions, radii, info).

    Linear contacts of stiffness ``stiffness`` (N/m; default 1e4 m_max g / r_min: overlaps
    under the weight of ~100 grains stay below 1 % of the radius); settled when the kinetic
    energy is below ``ke_tol`` times N m_mean g r_mean.
    """
    import tempfile

    from particle_code.program import Simulation
    from scene.case import load_case

    pos, radii = loose_fill(box_min, box_max, r_min, r_max, fill_height, seed)
    m_max = density * 4 / 3 * math.pi * r_max ** 3
    k = stiffness or 1e4 * m_max * 9.81 / r_min
    work = Path(workdir or tempfile.mkdtemp(prefix="deposit_"))
    work.mkdir(parents=True, exist_ok=True)
    fill = work / "fill.npz"
    save_packing(fill, pos, radii)
    mat = {"density": density, "friction": friction, "restitution": restitution}
    case_path = work / "deposition.toml"
    case_path.write_text(toml_text(deposition_case(box_min, box_max, fill, mat, k, max_time)))
    sim = Simulation(load_case(case_path))
    g = sim.state.grains
    scale = len(radii) * np.mean(g["mass"]) * 9.81 * np.mean(radii)
    t_next = check_every
    while sim.state.t < max_time:
        sim.advance()
        if sim.state.t >= t_next:
            t_next += check_every
            ke = 0.5 * float(np.sum(g["mass"] * np.sum(g["velocity"] ** 2, 1)))
            if progress:
                progress(f"deposit t={sim.state.t:.3f} s: kinetic {ke / scale:.2e} (tol {ke_tol:.0e})")
            if ke < ke_tol * scale and sim.state.t > math.sqrt(2 * fill_height / 9.81):
                break
    inside = np.all((g["position"] >= np.asarray(box_min)) & (g["position"] <= np.asarray(box_max) +
                                                              [0, 0, 2 * fill_height]), axis=1)
    top = float((g["position"][:, 2] + g["radius"]).max())
    info = {"settle_time": sim.state.t, "steps": sim.state.steps, "stiffness": k, "top": top,
            "escaped": int(np.count_nonzero(~inside))}
    return g["position"][inside].copy(), g["radius"][inside].copy(), info


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out")
    ap.add_argument("--box", nargs=6, type=float, default=[0, 0, 0, 0.1, 0.1, 0.1])
    ap.add_argument("--rmin", type=float, default=0.0018)
    ap.add_argument("--rmax", type=float, default=0.0022)
    ap.add_argument("--fill", type=float, default=None, help="loose fill height (m); default box height")
    ap.add_argument("--stiffness", type=float, default=None)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    lo, hi = a.box[:3], a.box[3:]
    pos, radii, info = deposit(lo, hi, a.rmin, a.rmax, a.fill or hi[2] - lo[2], stiffness=a.stiffness,
                               seed=a.seed, progress=print)
    save_packing(a.out, pos, radii, box_min=lo, box_max=hi, **info)
    print(f"{len(radii)} spheres written to {a.out}: {info}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
