"""Curvature correction of the wall weights (issue 5, item 2 of the wall-weight brief).

The wall volume behind a curved wall differs from a half-space.  A fluid at rest,
discretised finely enough that its own sums are exact quadratures (concentric rings
of particles, h/dp = 3, masses = rho0 x the ring cell areas), must reach the full
kernel integral 1 when the wall weight Z of the curved wall is added:
sum_j V_j W_ij + Z(d_i, kappa_i h) = 1.  The curvature comes from the walls
engineer's Meyer / turning-angle curvature of the triangle (segment) mesh, through
``wall_weight.update_sheets`` (the code path of the effect).

The effect's default tables are the lattice ones (``table = "lattice"``: the wall as
wall particles at (j + 1/2) dp behind it, Harada et al. 2007), so the closure is
measured with them: their flat part is exactly the complement of the first rows of
a lattice (the rings here), and what is left is the curvature's.  With the
continuous tables the flat lattice-discretisation error of the first rows (2-4e-3 at
h/dp = 3, the same with and without curvature) hides the curvature effect; that is
what the first measurement (4.6e-3 vs 7.2e-3 in 2D) saw.  The curvature reaching the
effect is right (kappa R = 1.00005 on the circle, H R = 0.50003 on the cylinder side):
the low means reported before (0.857 = 6/7, 0.400 = 4/5 of the exact value) averaged
in the outermost probe, which lies beyond the kernel support, has no wall sheet and
so kappa = 0.

Measured (asserted below, Wendland C2): 2D circle R = 10 h, h/dp = 3: max |closure|
1.01e-3 with the correction, 9.24e-3 without; 3D cylinder R = 10 h, h/dp = 2: 2.20e-3
with, 7.26e-3 without (at h/dp = 3: 0.27e-3 vs 9.7e-3).
"""
from __future__ import annotations

import math
import warnings

import numpy as np

from particle_code.sph import wall_weight as ww
from particle_code.sph.kernels import KERNELS
from tests.sph.wall_cases import sheet_state


def _rings_2d(R, dp, n_rings):
    pts, vol = [], []
    for j in range(n_rings):
        r = R - (j + 0.5) * dp
        m = int(round(2 * math.pi * r / dp))
        th = 2 * math.pi * (np.arange(m) + 0.5) / m
        pts.append(np.stack([r * np.cos(th), r * np.sin(th)], 1))
        vol.append(np.full(m, math.pi * ((r + dp / 2) ** 2 - (r - dp / 2) ** 2) / m))
    return np.concatenate(pts), np.concatenate(vol)


def _rings_3d(R, dp, n_rings, n_layers):
    pts, vol = [], []
    for k in range(n_layers):
        z = (k + 0.5) * dp
        for j in range(n_rings):
            r = R - (j + 0.5) * dp
            m = int(round(2 * math.pi * r / dp))
            th = 2 * math.pi * (np.arange(m) + 0.5 + 0.5 * (k % 2)) / m
            pts.append(np.stack([r * np.cos(th), r * np.sin(th), np.full(m, z)], 1))
            vol.append(np.full(m, math.pi * ((r + dp / 2) ** 2 - (r - dp / 2) ** 2) * dp / m))
    return np.concatenate(pts), np.concatenate(vol)


def _closure(x, vol, probe, mesh, h, dp, kernel, curvature):
    """sum_j V_j W_ij + Z_i - 1 at the probe particles (indices into x)."""
    dim = x.shape[1]
    kern = KERNELS[kernel]
    st = sheet_state(x[probe], mesh, h, dp, kernel)
    T = ww.weight_tables(st, "lattice")
    wc = ww.update_sheets(st, kern.support(h), math.radians(45.0), curvature, T, False)
    out = []
    for a, i in enumerate(probe):
        r = np.linalg.norm(x - x[i], axis=1)
        near = r < kern.support(h)
        s = sum(vol[j] * kern.w[dim](float(r[j]), h) for j in np.nonzero(near)[0])
        out.append(s + wc.Z[a, :wc.count[a]].sum() - 1.0)
    has_wall = wc.count > 0
    return np.array(out), st.fluid["wall_curvature"][has_wall, 0].copy()


# |closure error| bound with and without the curvature correction (measured values
# in the comments; the uncorrected ones show what the correction removes).
CURVED_TOL = {"2d": 1.5e-3, "3d": 3e-3}


def test_circle_wall_volume_2d():
    from particle_code.walls import shapes

    kernel, h_over_dp = "wendland_c2", 3.0
    R, h = 1.0, 0.1                       # kappa h = 0.1
    dp = h / h_over_dp
    x, vol = _rings_2d(R, dp, int(3 * h / dp) + 8)
    mesh = shapes.circle([0.0, 0.0], R, dp)
    # probes: particles on the x axis side, at every ring within the support
    probe = [int(np.argmin(np.linalg.norm(x - [R - (j + 0.5) * dp, 0.0], axis=1)))
             for j in range(int(2 * h / dp) + 1)]
    err_on, kap = _closure(x, vol, probe, mesh, h, dp, kernel, True)
    err_off, _ = _closure(x, vol, probe, mesh, h, dp, kernel, False)
    print("2D circle kappa h = 0.1: closure error with curvature", np.abs(err_on).max(),
          "without", np.abs(err_off).max(), "kappa R", kap.mean() * R)
    assert abs(kap.mean() * R - 1.0) < 0.02
    assert np.abs(err_on).max() < CURVED_TOL["2d"]
    assert np.abs(err_on).max() < 0.2 * np.abs(err_off).max()


def test_cylinder_wall_volume_3d():
    from particle_code.walls import shapes

    kernel, h_over_dp = "wendland_c2", 2.0
    R, h = 0.5, 0.05                     # mean curvature 1/(2R): kappa h = 0.05
    dp = h / h_over_dp
    n_layers = 16
    x, vol = _rings_3d(R, dp, int(2 * h / dp) + 5, n_layers)
    mesh = shapes.cylinder(R, n_layers * dp, dp, base=False)
    zmid = (n_layers // 2 + 0.5) * dp
    probe = [int(np.argmin(np.linalg.norm(x - [R - (j + 0.5) * dp, 0.0, zmid], axis=1)))
             for j in range(int(2 * h / dp) + 1)]
    # the layers above and below are part of the fluid: extend them periodically in z
    # by keeping the probes at mid-height, more than a support from both ends
    assert 2 * h < zmid < n_layers * dp - 2 * h
    err_on, kap = _closure(x, vol, probe, mesh, h, dp, kernel, True)
    err_off, _ = _closure(x, vol, probe, mesh, h, dp, kernel, False)
    print("3D cylinder R = 10 h: closure error with curvature", np.abs(err_on).max(),
          "without", np.abs(err_off).max(), "H R", kap.mean() * R)
    assert abs(kap.mean() * R - 0.5) < 0.01
    assert np.abs(err_on).max() < CURVED_TOL["3d"]
    assert np.abs(err_on).max() < 0.4 * np.abs(err_off).max()


def test_curvature_beyond_the_tables_warns():
    # A circle of R = 2 h (kappa h = 0.5) is sharper than the curvature tables reach
    # (k_max = 0.45 for Wendland C2): the sheets use k_max, and the run says so once.
    import pytest

    from particle_code.walls import shapes

    h, dp = 0.1, 0.05
    R = 2 * h
    x, _ = _rings_2d(R, dp, 2)
    st = sheet_state(x, shapes.circle([0.0, 0.0], R, dp / 2), h, dp, "wendland_c2")
    T = ww.weight_tables(st, "lattice")
    with pytest.warns(RuntimeWarning, match="beyond the curvature tables"):
        ww.update_sheets(st, KERNELS["wendland_c2"].support(h), math.radians(45.0), True, T, False)
    kap = st.fluid["wall_curvature"][st.wall_sph.count > 0, 0]
    assert np.allclose(kap * h, T.k_max)
    with warnings.catch_warnings():
        warnings.simplefilter("error")          # once per run, not every step
        ww.update_sheets(st, KERNELS["wendland_c2"].support(h), math.radians(45.0), True, T, False)
