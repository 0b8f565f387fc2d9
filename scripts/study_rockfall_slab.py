"""The rock shed's roof: drop weight on a sand cushion on an elastic slab, against a rigid floor.

    python scripts/study_rockfall_slab.py [--end 0.02] [--scheme sequential_staggered|implicit]
                                          [--out results/study_rockfall_slab]

Runs cases/fsi_rockfall_slab.toml twice: coupled (DEM + FEM, the slab elastic)
and with ``structure.response = "rigid"`` (the same cushion on the slab's top
face held fixed, the particle program alone).  Prints the peaks of the force
on the drop weight, of the force the cushion transmits to the floor (the
slab), and of the slab centre's deflection, with their times, and plots the
two force histories (``force_histories.png``).  The cushion's job is to spread
and soften the impact: the transmitted peak should stay below the weight's and
come later.  The first millisecond holds the bed's start-up (the deposited bed
was made at a softer contact stiffness and springs up a little): peaks are
taken after it, once the weight touches the sand.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from scene.launcher import run_child  # noqa: E402
CASE = ROOT / "cases" / "fsi_rockfall_slab.toml"


def run(label: str, sets: list[str], out: Path) -> dict:
    proc, wall = run_child(CASE, out, sets)
    if proc.returncode != 0:
        raise RuntimeError(f"{label} run failed: {proc.stderr[-2000:]}")
    with h5py.File(out / "timeseries.h5") as f:
        r = {"t": f["time"][()], "weight": f["weight_force"][()][:, 2], "slab": -f["slab_force"][()][:, 2],
             "wall_s": wall}
        if "structure" in f:
            r["ts"] = f["structure/time"][()]
            r["u"] = f["structure/slab_centre_displacement"][()][:, 2]
    return r


def peak(t, x, after: float) -> tuple[float, float]:
    k = np.argmax(np.where(t >= after, x, -np.inf))
    return float(x[k]), float(t[k])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--end", type=float, default=0.02, help="simulated time (s)")
    p.add_argument("--scheme", default="sequential_staggered", choices=("sequential_staggered", "implicit"))
    p.add_argument("--out", default=str(ROOT / "results" / "study_rockfall_slab"))
    args = p.parse_args()
    out = Path(args.out)
    common = [f"time.end={args.end}", "structure.snapshots=false"]
    runs = {"elastic slab": run("elastic", common + [f"coupling.scheme={args.scheme}"], out / "elastic"),
            "rigid floor": run("rigid", common + ["structure.response=rigid"], out / "rigid")}
    rows = {}
    print(f"{'floor':>13} {'weight peak N':>14} {'at ms':>6} {'floor peak N':>13} {'at ms':>6} "
          f"{'slab centre peak m':>19} {'at ms':>6} {'wall s':>7}")
    for label, r in runs.items():
        contact = r["t"][np.argmax(r["weight"] > 1.0)]  # the weight touches the sand
        w, tw = peak(r["t"], r["weight"], contact)
        s, ts = peak(r["t"], r["slab"], contact)
        row = {"weight_peak_N": w, "weight_peak_s": tw, "floor_peak_N": s, "floor_peak_s": ts,
               "contact_s": float(contact), "wall_s": r["wall_s"]}
        deflection = "-"
        if "u" in r:
            u, tu = peak(r["ts"], -r["u"], contact)
            row.update(slab_centre_peak_m=-u, slab_centre_peak_s=tu)
            deflection = f"{-u:19.3e} {tu * 1e3:6.2f}"
        else:
            deflection = f"{'-':>19} {'-':>6}"
        rows[label] = row
        print(f"{label:>13} {w:14.1f} {tw * 1e3:6.2f} {s:13.1f} {ts * 1e3:6.2f} {deflection} {r['wall_s']:7.0f}")
    (out / "peaks.json").write_text(json.dumps(rows, indent=2))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for (label, r), style in zip(runs.items(), ("-", "--")):
        ax.plot(r["t"] * 1e3, r["weight"], "C0" + style, label=f"on the weight, {label}")
        ax.plot(r["t"] * 1e3, r["slab"], "C3" + style, label=f"on the floor, {label}")
    ax.set_xlabel("t (ms)")
    ax.set_ylabel("vertical contact force (N)")
    ax.set_title("2 kg drop weight, H = 0.25 m, on a 5 cm sand cushion")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "force_histories.png", dpi=120)
    print(f"plot: {out / 'force_histories.png'}")


if __name__ == "__main__":
    main()
