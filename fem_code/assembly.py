"""Stiffness, consistent mass and Rayleigh damping matrices on a scikit-fem basis.

K_ij = int sigma(eps(phi_j)) : eps(phi_i) dV (N/m), M_ij = int rho phi_j . phi_i dV (kg),
C = alpha M + beta K (N s/m), Rayleigh damping (e.g. Chopra, Dynamics of
Structures, 4th ed., sec. 11.4): modal damping ratio zeta(omega) = alpha/(2 omega)
+ beta omega/2, so two ratios zeta_1, zeta_2 at omega_1, omega_2 give
alpha = 2 omega_1 omega_2 (zeta_1 omega_2 - zeta_2 omega_1)/(omega_2^2 - omega_1^2),
beta = 2 (zeta_2 omega_2 - zeta_1 omega_1)/(omega_2^2 - omega_1^2).
"""
from __future__ import annotations

import math

import scipy.sparse as sp

from skfem import Basis, BilinearForm, ElementHex1, ElementHex2, ElementTetP1, ElementTetP2, ElementVector, MeshHex, MeshTet, asm

from .material import Material

ELEMENTS = {(MeshHex, 1): ElementHex1, (MeshHex, 2): ElementHex2,
            (MeshTet, 1): ElementTetP1, (MeshTet, 2): ElementTetP2}


def scalar_element(mesh, order: int):
    """Lagrange element of ``order`` (1 or 2) matching the mesh cell type."""
    for (kind, o), elem in ELEMENTS.items():
        if isinstance(mesh, kind) and o == order:
            return elem()
    raise ValueError(f"no element of order {order} for {type(mesh).__name__}")


def vector_basis(mesh, order: int = 2) -> Basis:
    """Vector-valued (3 components) Lagrange basis; quadrature exact for the mass form."""
    return Basis(mesh, ElementVector(scalar_element(mesh, order)), intorder=2 * order)


def stiffness(basis: Basis, material: Material):
    return asm(BilinearForm(material.stiffness_integrand()), basis)


def mass(basis: Basis, material: Material):
    """Consistent mass matrix (not lumped): M = M_scalar (x) I_3, because vector DOFs are
    interleaved (3 s + c) and rho u.v couples equal components only."""
    scalar = basis.with_element(basis.elem.elem)
    rho = material.density
    Ms = asm(BilinearForm(lambda u, v, w: rho * u * v), scalar)
    return sp.kron(Ms, sp.identity(3), format="csr")


def rayleigh_from_ratios(zeta1: float, f1: float, zeta2: float, f2: float) -> tuple[float, float]:
    """(alpha in 1/s, beta in s) giving damping ratios zeta1 at f1 Hz and zeta2 at f2 Hz."""
    w1, w2 = 2 * math.pi * f1, 2 * math.pi * f2
    if w1 == w2:
        raise ValueError("the two damping frequencies must differ")
    alpha = 2 * w1 * w2 * (zeta1 * w2 - zeta2 * w1) / (w2 ** 2 - w1 ** 2)
    beta = 2 * (zeta2 * w2 - zeta1 * w1) / (w2 ** 2 - w1 ** 2)
    return alpha, beta


def damping(M, K, alpha: float, beta: float):
    """C = alpha M + beta K."""
    return alpha * M + beta * K
