"""Benchmark of the structural program on the tank wall (R = 1 m, t = 20 mm, clamped foot).

Prints, per mesh: DOF, assembly time (mesh + K + M + loads), factorisation time of
the Newmark effective matrix (SuperLU, MMD_AT_PLUS_A), time per Newmark step
(a forward/back substitution plus matrix-vector products; the factorisation
count stays 1), and the peak resident memory of the process.  Each size runs in
its own process so that the memory figure is its own.

    python scripts/bench_fem.py            # the three sizes
    python scripts/bench_fem.py --one 16 0.05 6   # one size (used internally)
"""
from __future__ import annotations

import json
import resource
import subprocess
import sys
import time
from pathlib import Path

SIZES = [(8, 0.1, 4), (16, 0.05, 6), (48, 0.03, 8)]   # per 90 deg, axial size (m), elements per L_b: 7k, 22k, 103k DOF
STEPS = 20


def one(circ: int, es: float, epb: int) -> dict:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "fem"))
    import numpy as np
    from conftest import make_case
    from fem_code.model import StructuralModel, StructuralSolver

    case = make_case({
        "geometry": {"kind": "cylindrical_tank", "radius": 1.0, "height": 1.0, "wall_thickness": 0.02,
                     "base_thickness": 0.0, "roof": "open", "base": "clamped", "sector": "quarter"},
        "mesh": {"circumferential": circ, "element_size": es, "elements_per_bending_length": epb},
        "material": {"E": 200e9, "nu": 0.3, "density": 7850.0},
        "damping": {"ratios": [0.02, 0.02], "frequencies": [50.0, 500.0]},
        "loads": [{"kind": "hydrostatic", "region": "wetted", "surface_level": 1.0, "ramp": 0.01}],
        "interface": {"region": "wetted"}})
    t0 = time.perf_counter()
    model = StructuralModel(case)
    t1 = time.perf_counter()
    solver = StructuralSolver(model, dt=1e-4)
    solver.init()
    t2 = time.perf_counter()
    solver.step(np.zeros((model.interface.nvertices, 3)))      # factorises
    t3 = time.perf_counter()
    F = np.zeros((model.interface.nvertices, 3))
    for _ in range(STEPS):
        solver.step(F)
        solver.interface_displacements()
    t4 = time.perf_counter()
    assert solver.integrator.factorisations == 1
    lu = solver.integrator._lu
    return {"dof": int(model.ndof), "free": len(model.free), "assembly_s": t1 - t0,
            "factorise_s": (t3 - t2), "step_s": (t4 - t3) / STEPS,
            "lu_nnz": int(lu.L.nnz + lu.U.nnz),
            "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--one":
        print(json.dumps(one(int(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4]))))
        return
    rows = []
    for circ, es, epb in SIZES:
        out = subprocess.run([sys.executable, __file__, "--one", str(circ), str(es), str(epb)],
                             capture_output=True, text=True, check=True)
        rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
    print(f"{'DOF':>8} {'assembly s':>11} {'factorise s':>12} {'step ms':>9} {'LU nnz':>11} {'peak MB':>8}")
    for r in rows:
        print(f"{r['dof']:8d} {r['assembly_s']:11.2f} {r['factorise_s']:12.2f} {1e3 * r['step_s']:9.2f} "
              f"{r['lu_nnz']:11d} {r['peak_mb']:8.0f}")
    print("(first step includes the one factorisation; later steps reuse it: factorisations = 1)")


if __name__ == "__main__":
    main()
