"""The kernel sums of SPH interpolation as pair laws (``pair_engine``), shared by the effects
that correct or shift with them (``consistent_pressure``, ``shifting``).

With V_j = m_j / rho_j (m^3) the volumes of the source set and x_ij = x_i - x_j:

- ``volume_weight``:      sum_j V_j W_ij                              (Shepard sum; dimensionless)
- ``volume_gradient``:    sum_j V_j grad_i W_ij                       (1/m)
- ``volume_moment``:      sum_j V_j grad_i W_ij (x) (x_j - x_i)       (the gradient-correction
                                                                       matrix of Bonet & Lok 1999; dimensionless)
- ``difference_gradient``: sum_j V_j (phi_j - phi_i) grad_i W_ij       (for a scalar field phi)
- ``velocity_gradient``:  sum_j V_j (v_j - v_i)_d (grad_i W_ij)_c     (row d, column c; 1/s)

grad_i W_ij = x_ij F (F = (1/r) dW/dr).  A particle's own W(0) is not in the pair lists:
the callers add it.
"""
from __future__ import annotations

from .pair_engine import SCALAR, TENSOR, VECTOR, pair_law


@pair_law(SCALAR, uses="W")
def volume_weight(i, j, dx, dy, dz, r2, r, W, F, a):
    """V_j W_ij; a = (V,)."""
    return a[0][j] * W


@pair_law(VECTOR)
def volume_gradient(i, j, dx, dy, dz, r2, r, W, F, a):
    """V_j grad_i W_ij (1/m); a = (V,)."""
    f = a[0][j] * F
    return f * dx, f * dy, f * dz


@pair_law(TENSOR)
def volume_moment(i, j, dx, dy, dz, r2, r, W, F, a):
    """V_j grad_i W_ij (x) (x_j - x_i), row-major; a = (V,)."""
    f = a[0][j] * F
    gx, gy, gz = f * dx, f * dy, f * dz
    return (-gx * dx, -gx * dy, -gx * dz,
            -gy * dx, -gy * dy, -gy * dz,
            -gz * dx, -gz * dy, -gz * dz)


@pair_law(VECTOR)
def difference_gradient(i, j, dx, dy, dz, r2, r, W, F, a):
    """V_j (phi_j - phi_i) grad_i W_ij; a = (V, phi, phi of the source)."""
    vol, phi, phis = a
    f = vol[j] * (phis[j] - phi[i]) * F
    return f * dx, f * dy, f * dz


@pair_law(TENSOR)
def velocity_gradient(i, j, dx, dy, dz, r2, r, W, F, a):
    """V_j (v_j - v_i)_d (grad_i W_ij)_c, row d, column c (1/s); a = (V, v, v of the source).
    In 2D the third row repeats the second (as ``pairs.relative``); a 2D pass drops it."""
    vol, v, vs = a
    k = v.shape[1] - 1
    f = vol[j] * F
    gx, gy, gz = f * dx, f * dy, f * dz
    wx, wy, wz = vs[j, 0] - v[i, 0], vs[j, 1] - v[i, 1], vs[j, k] - v[i, k]
    return (wx * gx, wx * gy, wx * gz,
            wy * gx, wy * gy, wy * gz,
            wz * gx, wz * gy, wz * gz)
