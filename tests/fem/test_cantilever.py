"""Cantilever box beam: static tip load and first natural frequency (VALIDATION.md, FEM).

Static reference (Timoshenko beam): delta = F L^3/(3 E I) + F L/(kappa G A), kappa = 5/6
for a rectangle (Timoshenko & Gere, Mechanics of Materials).  Frequency reference
(Euler-Bernoulli): omega_1 = 1.8751^2 sqrt(E I/(rho A L^4)) (e.g. Blevins, Formulas
for Natural Frequency and Mode Shape, table 8-1).
"""
import math

import numpy as np
import pytest

from tests.fem.conftest import STEEL, cantilever_case, make_case
from fem_code.model import StructuralModel

E, NU, RHO = STEEL["E"], STEEL["nu"], STEEL["density"]


def tip_deflection(div, F=1000.0, L=1.0, b=0.1, h=0.1):
    case = make_case(cantilever_case(L=L, b=b, h=h, div=div,
                                     loads=[{"kind": "traction", "region": "tip", "force": [0, 0, -F]}]))
    m = StructuralModel(case)
    u = m.static()
    tip = np.isclose(m.mesh.p[0], L)
    return -m.vertex_field(u)[tip, 2].mean(), m, u


def test_static_tip_load_converges_to_beam_theory():
    F, L, b, h = 1000.0, 1.0, 0.1, 0.1
    I, A, G = b * h ** 3 / 12, b * h, E / (2 * (1 + NU))
    ref = F * L ** 3 / (3 * E * I) + F * L / (5 / 6 * G * A)
    errors = []
    for div in [(4, 1, 1), (8, 1, 1), (16, 2, 2), (24, 2, 2)]:
        w, m, u = tip_deflection(div, F, L, b, h)
        errors.append(abs(w - ref) / ref)
    print("cantilever static relative errors:", ["%.4f" % e for e in errors])
    assert all(e2 < e1 for e1, e2 in zip(errors, errors[1:]))
    assert errors[-1] < 0.02
    # the support takes the whole load
    R = m.reactions(u, f=m.loads(0.0))
    assert R[2] == pytest.approx(F, rel=1e-9)


def test_first_natural_frequency():
    L, b, h = 2.0, 0.1, 0.12
    case = make_case(cantilever_case(L=L, b=b, h=h, div=(16, 2, 2)))
    freqs, _ = StructuralModel(case).modes(k=3)
    I = h * b ** 3 / 12   # bending about z (deflection along y) is the softer one
    ref = 1.8751 ** 2 * math.sqrt(E * I / (RHO * b * h * L ** 4)) / (2 * math.pi)
    err = abs(freqs[0] - ref) / ref
    print(f"cantilever f1 = {freqs[0]:.4f} Hz, reference {ref:.4f} Hz, error {err:.4%}")
    assert err < 0.02
