"""Stability map of the coupling schemes: the water box on an elastic floor panel.

    python scripts/study_coupling_stability.py [--end 0.25] [--schemes staggered,aitken,iqn-ils]
                                               [--rows all|new] [--out results/study_coupling_stability]

Runs cases/fsi_water_box_panel.toml with a lighter panel (density rho_s, the
thickness t kept, so the stiffness and the static deflection stay) and several
coupling steps dt_c, with the energy guard on (coupling/stability.py), and
prints one row per run: the two added-mass ratios

    mu_c = rho_f c0 dt_c / (rho_s t)   fluid layer that sound crosses in one coupling step
                                       over the panel mass per area (van Brummelen 2009)
    mu_d = rho_f d / (rho_s t)         fluid depth behind (above) the panel over the panel
                                       mass per area (incompressible added mass, Causin et al. 2005)
    lam  = mu_c^2 / mu_d               = (omega_a dt_c)^2, omega_a^2 = rho_f c0^2 / (d rho_s t): the
           = rho_f c0^2 dt_c^2 / (d rho_s t)   panel mass on the acoustic spring of the water column,
                                       integrated explicitly by the lagged pressure

and, for each scheme (``staggered``: sequential-staggered; ``aitken``,
``iqn-ils``: implicit with that acceleration), the verdict: UNSTABLE when the
energy guard stopped the run (and when), growing when it ran to the end but the
largest interface displacement (the panel centre) exceeds 3 x the static
deflection U_STATIC (a stable start under the suddenly applied load stays below
2 x), else stable; for the implicit schemes also the mean and largest number of
passes per coupling step.  ``--rows new`` runs only the rows beyond the
staggered limit.  Two cores: the runs go one after the other.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from scene.launcher import run_child  # noqa: E402
CASE = ROOT / "cases" / "fsi_water_box_panel.toml"
RHO_F, C0, DEPTH, THICKNESS = 1000.0, 18.0, 0.16, 0.004   # as in the case file
U_STATIC = 4.07e-5  # m, panel centre under rho g (z_s - z), FEM alone (tests/coupling/test_fsi_panel.py)
# (dt_c s, rho_s kg/m^3): each dt_c around mu_c = 0.14 .. 0.57
RUNS = [(1e-3, 31400.0), (1e-3, 15700.0), (1e-3, 7850.0),
        (5e-4, 15700.0), (5e-4, 7850.0), (5e-4, 3925.0),
        (2.5e-4, 7850.0), (2.5e-4, 3925.0), (2.5e-4, 1962.5), (2.5e-4, 981.25)]
# lam 0.26 .. 1.0, 17 to 69 times the staggered limit (~0.015): for the implicit schemes
NEW_RUNS = [(1e-3, 1962.5), (1e-3, 981.25), (2e-3, 7850.0), (2e-3, 1962.5)]
SCHEMES = {"staggered": [], "aitken": ["coupling.scheme=implicit", "coupling.acceleration=aitken"],
           "iqn-ils": ["coupling.scheme=implicit", "coupling.acceleration=iqn-ils"]}


def run(dt: float, rho_s: float, end: float, out: Path, scheme: str = "staggered",
        relaxation: float | None = None) -> dict:
    sets = [f"coupling.dt={dt}", f"output.probe_interval={dt}", f"time.end={end}",
            f"structure.material.density={rho_s}", "structure.snapshots=false", *SCHEMES[scheme]]
    if relaxation is not None and scheme != "staggered":
        sets.append(f"coupling.relaxation={relaxation}")
    proc, wall = run_child(CASE, out, sets)
    summary = json.loads((out / "summary.json").read_text())
    report = summary.get("fem", {}).get("stability", {})
    error = summary.get("error", "")
    unstable = proc.returncode != 0
    if unstable and scheme == "staggered" and "interface energy grows" not in error:
        raise RuntimeError(f"run dt={dt} rho_s={rho_s} {scheme} failed otherwise: {error or proc.stderr[-2000:]}")
    mass = rho_s * THICKNESS
    iterations = summary.get("fem", {}).get("coupling", {})
    return {"scheme": scheme, "dt_c": dt, "rho_s": rho_s, "error": error if unstable else "",
            "mean_iterations": iterations.get("mean_iterations"),
            "max_iterations": iterations.get("max_iterations_taken"), "mu_c": RHO_F * C0 * dt / mass, "mu_d": RHO_F * DEPTH / mass,
            "lam": (RHO_F * C0 * dt / mass) ** 2 / (RHO_F * DEPTH / mass),
            "verdict": verdict(unstable, report.get("max_interface_displacement_m"), error),
            "max_displacement_m": report.get("max_interface_displacement_m"),
            "max_energy_over_supply": report.get("max_energy_over_supply"),
            "unstable_at_s": report.get("unstable_at_s"), "wall_s": wall}


def verdict(unstable: bool, umax: float | None, error: str = "") -> str:
    """UNSTABLE (the energy guard), NO CONV (an implicit step did not converge), BLEW UP (an
    iterate threw the particles apart before that), growing or stable (module doc)."""
    if unstable:
        if "did not converge" in error:
            return "NO CONV"
        return "UNSTABLE" if "interface energy grows" in error else "BLEW UP"
    return "growing" if umax is not None and umax > 3 * U_STATIC else "stable"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--end", type=float, default=0.25, help="simulated time per run (s)")
    p.add_argument("--schemes", default="staggered", help="comma-separated: " + ", ".join(SCHEMES))
    p.add_argument("--relaxation", type=float, default=None,
                   help="implicit schemes: coupling.relaxation (the first relaxation factor; default the case's)")
    p.add_argument("--rows", choices=("all", "old", "new"), default="all",
                   help="old: the staggered limit's rows, new: lam 0.26-1.0, all: both")
    p.add_argument("--out", default=str(ROOT / "results" / "study_coupling_stability"))
    args = p.parse_args()
    schemes = args.schemes.split(",")
    for name in schemes:
        if name not in SCHEMES:
            p.error(f"--schemes: unknown scheme {name!r}; expected one of {', '.join(SCHEMES)}")
    rows_of = {"all": RUNS + NEW_RUNS, "old": RUNS, "new": NEW_RUNS}[args.rows]
    out = Path(args.out)
    rows = []
    head = (f"{'scheme':>9} {'dt_c s':>8} {'rho_s':>8} {'mu_c':>6} {'mu_d':>6} {'lam':>6} {'verdict':>9} "
            f"{'max |u| m':>10} {'/u_s':>5} {'E/S max':>8} {'fails at s':>10} {'iter':>9} {'wall s':>7}")
    print(head, flush=True)
    for dt, rho in rows_of:
        for scheme in schemes:
            tag = scheme if args.relaxation is None or scheme == "staggered" else f"{scheme}-w{args.relaxation:g}"
            r = run(dt, rho, args.end, out / f"{tag}_dt{dt:g}_rho{rho:g}", scheme, args.relaxation)
            r["relaxation"] = args.relaxation
            rows.append(r)
            fail = "-" if r["unstable_at_s"] is None else f"{r['unstable_at_s']:.3f}"
            its = "-" if r["mean_iterations"] is None else f"{r['mean_iterations']:.2f}/{r['max_iterations']}"
            umax = r["max_displacement_m"] or float("nan")
            print(f"{scheme:>9} {dt:8.2e} {rho:8.0f} {r['mu_c']:6.2f} {r['mu_d']:6.1f} {r['lam']:6.3f} "
                  f"{r['verdict']:>9} {umax:10.3e} {umax / U_STATIC:5.1f} "
                  f"{r['max_energy_over_supply'] or float('nan'):8.2f} {fail:>10} {its:>9} {r['wall_s']:7.0f}",
                  flush=True)
            (out / "table.json").write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
