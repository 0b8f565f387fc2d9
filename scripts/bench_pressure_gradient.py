"""Cost of the two pressure-gradient forms on the same case: symmetric against consistent.

    python scripts/bench_pressure_gradient.py [--steps 300]

Runs the hydrostatic cylinder of triangle patches (3140 particles) with the symmetric
form and wall_pressure (``cases/sph_ww_hydrostatic_cylinder.toml``) and with
``consistent_pressure_gradient`` (``cases/sph_ww_hydrostatic_cylinder_consistent.toml``),
one after the other in this process, and prints per form: particles, ms per step,
µs per particle-step and the ms per step of the pressure effects alone, then the ratios.
The first 20 steps (compilation, table building) are not timed.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

PRESSURE_EFFECTS = ("pressure_gradient", "wall_pressure", "consistent_pressure_gradient")
CASES = {"symmetric": "sph_ww_hydrostatic_cylinder.toml", "consistent": "sph_ww_hydrostatic_cylinder_consistent.toml"}


def time_case(path: Path, steps: int) -> tuple[int, float, float]:
    """(particles, s per step, s per step in the pressure effects) over ``steps`` steps after 20."""
    import particle_code.catalogue  # noqa: F401  (registers the effects)
    from particle_code.program import Simulation

    # each effect timed alone (fused, the pressure gradient shares one entry with the viscosity)
    sim = Simulation.from_file(path, ["output.effect_timing=per_effect"])
    for _ in range(20):
        sim.advance()
    for name in sim.step.wall_time:
        sim.step.wall_time[name] = 0.0
    start = time.perf_counter()
    for _ in range(steps):
        sim.advance()
    per_step = (time.perf_counter() - start) / steps
    pressure = sum(t for name, t in sim.step.wall_time.items() if name in PRESSURE_EFFECTS) / steps
    return sim.state.fluid.count, per_step, pressure


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=300, help="timed steps per form")
    args = ap.parse_args()
    rows = {form: time_case(ROOT / "cases" / name, args.steps) for form, name in CASES.items()}
    print(f"{'form':<11} {'particles':>9} {'ms/step':>8} {'us/particle-step':>17} {'pressure ms/step':>17}")
    for form, (n, step, pressure) in rows.items():
        print(f"{form:<11} {n:>9} {step * 1e3:>8.2f} {step / n * 1e6:>17.2f} {pressure * 1e3:>17.2f}")
    (_, s0, p0), (_, s1, p1) = rows["symmetric"], rows["consistent"]
    print(f"consistent / symmetric: step {s1 / s0:.2f}, pressure effects {p1 / p0:.2f}")


if __name__ == "__main__":
    main()
