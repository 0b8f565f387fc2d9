"""FEM cases of the accuracy/cost study, from their case files with overrides.

=================  ==============================  ============================================
case               methods                         error (target), resolution
=================  ==============================  ============================================
fem_static         tetrahedra P1 / P2              |w_tip / w_Timoshenko - 1|, w = F L^3/(3 E I)
                   (cases/fem_cantilever.toml)     + F L/(kappa G A) (2 %); L / elements along
fem_frequency      P1 / P2                         |f1 / f_Euler-Bernoulli - 1| (2 %)
fem_tank           P1 / P2 (cases/                 max |w - w_shell| / max |w_shell| on the wall
                   fem_tank_hydrostatic.toml)      meridian, Timoshenko & Woinowsky-Krieger (5 %);
                                                   elements per 90 degrees
=================  ==============================  ============================================

The cantilever is 1 m x 0.1 m x 0.12 m (its case file), meshed with n x 2 x 2 hexahedra cut into
tetrahedra (n along); the wall time is the model's assembly and solve (static) or eigen-solve.
The frequency's reference is Euler-Bernoulli (no shear deformation, no rotary inertia), which the
solid at L/h = 10 follows only to a few tenths of a percent (the P2 errors do not fall below
0.05-0.14 %): below that the error measures the reference, not the mesh.
"""
from __future__ import annotations

import math
import time

import numpy as np

from tests.fem.test_tank import shell_error
from tests.sph.harness import CASES, load

from . import Study

ORDERS = {"P1 tetrahedra": 1, "P2 tetrahedra": 2}


def cantilever(kind: str):
    def run(method: str, res: str) -> dict:
        from fem_code.model import StructuralModel

        n = int(res.split("=")[1])
        case = load(CASES / "fem_cantilever.toml",
                    [f"structure.mesh.element_order={ORDERS[method]}", f"structure.mesh.divisions=[{n}, 2, 2]"])
        s = case["structure"]
        L, b, h = (s["geometry"][k] for k in ("length", "width", "thickness"))
        E, nu, rho = (s["material"][k] for k in ("E", "nu", "density"))
        start = time.perf_counter()
        m = StructuralModel(case)
        if kind == "static":
            F = -s["loads"][0]["force"][2]
            u = m.static()
            wall_s = time.perf_counter() - start
            w = -m.vertex_field(u)[np.isclose(m.mesh.p[0], L), 2].mean()
            I, A, G = b * h ** 3 / 12, b * h, E / (2 * (1 + nu))
            ref = F * L ** 3 / (3 * E * I) + F * L / (5 / 6 * G * A)
            return {"error": abs(w / ref - 1), "size": int(m.ndof), "size_kind": "DOF", "steps": 1, "wall_s": wall_s,
                    "tip_deflection_m": w}
        freqs, _ = m.modes(k=3)
        wall_s = time.perf_counter() - start
        I = min(b * h ** 3, h * b ** 3) / 12          # the softer bending plane
        ref = 1.8751 ** 2 * math.sqrt(E * I / (rho * b * h * L ** 4)) / (2 * math.pi)
        return {"error": abs(freqs[0] / ref - 1), "size": int(m.ndof), "size_kind": "DOF", "steps": 1, "wall_s": wall_s,
                "f1_Hz": float(freqs[0])}
    return run


def tank(method: str, res: str) -> dict:
    from fem_code.model import StructuralModel

    circ = int(res.split("=")[1])
    case = load(CASES / "fem_tank_hydrostatic.toml",
                [f"structure.mesh.element_order={ORDERS[method]}", f"structure.mesh.circumferential={circ}"])
    g = case["structure"]["geometry"]
    start = time.perf_counter()
    m = StructuralModel(case)
    u = m.static()
    wall_s = time.perf_counter() - start
    err = shell_error(m, u, g["radius"], g["wall_thickness"], case["structure"]["loads"][0]["surface_level"])
    return {"error": err, "size": int(m.ndof), "size_kind": "DOF", "steps": 1, "wall_s": wall_s}


BEAM_LADDER = [(f"n={n}", 1.0 / n) for n in (6, 12, 24, 48)]
STUDIES = [
    Study("fem_static", "Cantilever, static tip load (1 m x 0.1 m x 0.12 m)", "|w_tip / w_Timoshenko - 1|", 0.02,
          list(ORDERS), BEAM_LADDER, cantilever("static"), quick=["n=6", "n=12", "n=24"]),
    Study("fem_frequency", "Cantilever, first natural frequency", "|f1 / f_Euler-Bernoulli - 1|", 0.02,
          list(ORDERS), BEAM_LADDER, cantilever("frequency"), quick=["n=6", "n=12", "n=24"]),
    Study("fem_tank", "Clamped tank wall under hydrostatic pressure (R/t = 50)",
          "max |w - w_shell| / max |w_shell| on the wetted meridian", 0.05, list(ORDERS),
          [(f"circ={c}", math.pi / 2 / c) for c in (4, 8, 16, 24)], tank, quick=["circ=4", "circ=8", "circ=16"],
          resolution_unit="rad"),
]
