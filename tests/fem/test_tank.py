"""Upright cylindrical tank under hydrostatic pressure (VALIDATION.md, FEM).

Reference: Timoshenko & Woinowsky-Krieger, Theory of Plates and Shells (1959),
sec. 117, wall clamped at its foot x = 0 and free at the top:
w(x) = gamma R^2/(E t) [d - x - e^{-beta x}(d cos beta x + (d - 1/beta) sin beta x)],
beta^4 = 3(1 - nu^2)/(R^2 t^2), R the mid-surface radius.  The error is
max |w_FE - w| / max |w| over the wetted height, on the mid-surface meridian
at y = 0 (relative to the peak: near the clamp w -> 0 and a pointwise ratio is
meaningless).
"""
import math

import numpy as np
import pytest

from tests.fem.conftest import make_case
from fem_code.model import StructuralModel

E, NU, GAMMA = 200e9, 0.3, 9810.0


def tank_case(R, t, d, tb, circ, epb, es, layers=2, plate_layers=2):
    return make_case({
        "geometry": {"kind": "cylindrical_tank", "radius": R, "height": d, "wall_thickness": t,
                     "base_thickness": tb, "roof": "open", "base": "clamped", "sector": "quarter"},
        "mesh": {"circumferential": circ, "elements_per_bending_length": epb, "element_size": es,
                 "layers": layers, "plate_layers": plate_layers},
        "material": {"E": E, "nu": NU, "density": 7850.0}, "analysis": "static",
        "loads": [{"kind": "hydrostatic", "region": "wetted", "specific_weight": GAMMA, "surface_level": d}]})


def shell_error(m, u, R, t, d):
    Rm = R + 0.5 * t
    beta = (3 * (1 - NU ** 2) / (Rm ** 2 * t ** 2)) ** 0.25
    p = m.mesh.p
    on = (np.abs(p[1]) < 1e-9) & (np.abs(p[0] - Rm) < 1e-9) & (p[2] >= -1e-12)
    x, w = p[2, on], m.vertex_field(u)[on, 0]
    ref = GAMMA * Rm ** 2 / (E * t) * (d - x - np.exp(-beta * x) * (d * np.cos(beta * x)
                                                                 + (d - 1 / beta) * np.sin(beta * x)))
    return np.abs(w - ref).max() / np.abs(ref).max()


@pytest.mark.parametrize("circ", [8, 16])
def test_clamped_wall_radial_displacement_matches_shell_theory(circ):
    R, t, d = 1.0, 0.02, 1.0                       # R/t = 50: thin-shell theory applies
    m = StructuralModel(tank_case(R, t, d, 0.0, circ, 4, 0.1))
    f = m.loads(0.0)
    u = m.static(f)
    err = shell_error(m, u, R, t, d)
    print(f"tank R/t=50, {circ} elements per 90 deg, {m.ndof} DOF: radial displacement error {err:.3%}")
    assert err < 0.05
    # horizontal reactions: the clamp takes the resultant of the wall pressure (symmetry planes carry
    # the hoop force, so only the sum over all fixed DOFs is checked against the applied load)
    R_all = m.reactions(u, f=f)
    assert np.allclose(R_all, -f.reshape(-1, 3).sum(0), atol=1e-9 * np.abs(f).sum())


def test_vertical_reaction_equals_liquid_weight_on_base():
    R, t, d = 1.0, 0.1, 0.5
    m = StructuralModel(tank_case(R, t, d, 0.1, 24, 1, 0.5, layers=1, plate_layers=1))
    f = m.loads(0.0)
    u = m.static(f)
    Rz = m.reactions(u, f=f)[2]
    applied = -f[2::3].sum()
    weight = GAMMA * d * math.pi * R ** 2 / 4       # quarter model
    print(f"tank vertical reaction {Rz:.6g} N, applied load {applied:.6g} N, gamma d pi R^2/4 = {weight:.6g} N "
          f"(rel. {(Rz - weight) / weight:.2e}), {m.ndof} DOF")
    assert Rz == pytest.approx(applied, rel=1e-9)
    assert Rz == pytest.approx(weight, rel=1e-3)


@pytest.mark.slow
def test_clamped_wall_fine_mesh_and_base_plate():
    R, t, d = 1.0, 0.01, 1.0                       # R/t = 100
    m = StructuralModel(tank_case(R, t, d, 0.0, 24, 6, 0.05, layers=2))
    u = m.static()
    err = shell_error(m, u, R, t, d)
    print(f"tank R/t=100, {m.ndof} DOF: radial displacement error {err:.3%}")
    assert err < 0.05
