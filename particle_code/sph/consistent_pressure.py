"""Renormalised difference-form pressure gradient (effect ``consistent_pressure_gradient``).

    grad p_a = M_a^-1 [ sum_b V_b (p_b - p_a) grad_a W_ab + walls + free surface ],
    M_a      = sum_b V_b grad_a W_ab (x) (x_b - x_a)  + walls + free surface,
    dv_a/dt -= grad p_a / rho_a                                          (m/s^2)

with V_b = m_b / rho_b (Bonet & Lok 1999's correction applied to the pressure
force, as in the ISPH literature).  The symmetric form of ``pressure_gradient``
reads an uneven packing (the rings of a cylinder fill, any disordered fluid) as
a body force of order (p/rho)/h times the unevenness, which no pressure field
balances: water at rest creeps, and more so as h shrinks (README, rest state).
This form is exact for a linear pressure on any packing, so hydrostatic
pressure balances gravity particle by particle.  The price: fluid-fluid pairs
no longer cancel, so linear momentum is conserved only to the discretisation
error, not to round-off.  Validated on water at rest (the cylinder and box
cases); the symmetric form stays the default for violent flows.

The region of the support that is not fluid enters as mirror fluid, as in
``wall_weight``'s wall terms, with the flat tables of ``wall_tables``:

- behind a wall sheet (``wall_weight`` on): pressure p_a + rho_a b.s, the
  hydrostatic rise with the body acceleration b = g - a_g(t) (as
  ``wall_pressure``'s hydrostatic mirror).  It adds -M_w to M and -rho_a M_w b
  to the sum, with M_w the mirror's moment tensor int (W'/r) s s dV (curvature
  and crease-quadrant terms included).  Impermeability comes from the fluid's
  own density rise next to the wall (``wall_weight``'s continuity term), which
  the one-sided difference turns into a push away from it.
- beyond a free surface: where the void weight Z_v = C_full - C_a (C_a = sum_b
  V_b W_ab + Z_a, C_full its full-lattice value) exceeds ``surface_weight``, a
  virtual flat sheet with normal n_v = -grad C / |grad C| (out of the fluid), at
  the distance d_v where the flat table gives Z(d_v) = Z_v.  Its mirror is odd
  about the sheet, p_j = -p_a - 2 rho_a (b.n_v) d_v + rho_a b.s, so that p = 0
  on it: a surface particle whose pressure is off its depth is pushed back
  (the symmetric form holds the surface the same way: it is the difference form
  with a mirror at -p_a).  Without it a one-sided difference drives surface
  particles out.

The reaction on the walls (``state.wall_loads``, the FEM interface load) is the
wall mirror's pressure force, as ``wall_pressure`` computes it.

Limits: the void weight also exceeds ``surface_weight`` inside a strongly uneven
packing (jittered by +-0.2 dp: 4 % of the bulk), where the odd mirror is wrong,
so this form is for states near rest; particle walls are not supported.  A
particle whose moment matrix is singular (next to no neighbours, a splash) gets
the uncorrected difference sum.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from scene.effects import Effect, register
from scene.schema import Bool, Float

from . import wall_tables as wt
from . import wall_weight as ww
from .kernels import shape_w
from .neighbour_search import context
from .pair_engine import PairTerm, sum_pairs
from .pairs import kernel_args
from .shifting import add_wall_sheets
from .sums import difference_gradient, volume_gradient, volume_moment, volume_weight


@njit(cache=True, inline="always")
def flat_distance(zv, q0, dq, z):
    """q = d/h at which the flat table gives Z(q) = zv (Z decreases with q; clamped to the table)."""
    n = z.shape[0]
    if zv >= z[0]:
        return q0
    if zv <= z[n - 1]:
        return q0 + dq * (n - 1)
    lo, hi = 0, n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if z[mid] > zv:
            lo = mid
        else:
            hi = mid
    return q0 + dq * (lo + (z[lo] - zv) / (z[lo] - z[hi]))


@njit(cache=True, parallel=True, fastmath=True)
def consistent_acceleration(inv_h, p, rho, conc, grad_c, grad_p, moment, wall_z, wall_grad, wall_moment, body, full,
                            surface_weight, q0, dq, ztab, gtab, mnn, mtt, acc):
    """acc[a] -= M_a^-1 G_a / rho_a (m/s^2), the sums of the module text, from the fluid's own sums
    (``sums``: conc C with the particle's own W(0), grad_c, grad_p = sum V (p_b - p_a) grad W,
    moment M) and the walls'.

    wall_z (n,): wall weight Z_a; wall_grad (n, 3): its gradient -sum_k G_k n_k (1/m); wall_moment
    (n, 3, 3): the wall mirror's M_w; body (3,): b (m/s^2); full: C of a full support.
    """
    n, dim = acc.shape
    h = 1.0 / inv_h
    for i in prange(n):
        m = moment[i].copy()
        g = grad_p[i].copy()
        gc = grad_c[i].copy()
        c = conc[i]
        c += wall_z[i]
        for a in range(3):
            gc[a] += wall_grad[i, a]
            for e in range(3):
                m[a, e] -= wall_moment[i, a, e]
                g[a] -= rho[i] * wall_moment[i, a, e] * body[e]
        zv = full - c
        gn = (gc[0] * gc[0] + gc[1] * gc[1] + gc[2] * gc[2]) ** 0.5
        if zv > surface_weight and gn > 0.0:
            nv = (-gc[0] / gn, -gc[1] / gn, -gc[2] / gn)
            q = flat_distance(zv, q0, dq, ztab)
            gv = wt._lin(gtab, q0, dq, q) * inv_h
            mn = wt._lin(mnn, q0, dq, q)
            mt = wt._lin(mtt, q0, dq, q)
            bn = body[0] * nv[0] + body[1] * nv[1] + body[2] * nv[2]
            c0 = -2.0 * (p[i] + rho[i] * bn * q * h)
            for a in range(3):
                g[a] += c0 * gv * nv[a]
                for e in range(3):
                    mv = mn * nv[a] * nv[e] + mt * ((1.0 if a == e else 0.0) - nv[a] * nv[e])
                    m[a, e] -= mv
                    g[a] -= rho[i] * mv * body[e]
        if dim == 2:
            for a in range(3):
                m[2, a] = 0.0
                m[a, 2] = 0.0
            m[2, 2] = 1.0
            g[2] = 0.0
        if abs(np.linalg.det(m)) < 1e-6:   # a particle with (next to) no neighbours: no correction
            for a in range(3):
                for e in range(3):
                    m[a, e] = 1.0 if a == e else 0.0
        grad = np.linalg.solve(m, g)
        for a in range(dim):
            acc[i, a] -= grad[a] / rho[i]


@register
class ConsistentPressureGradient(Effect):
    """Pressure force in the renormalised difference form: exact for hydrostatic pressure on any packing."""

    name = "consistent_pressure_gradient"
    phase = "forces"
    needs = ("fluid",)
    requires = ("fluid_neighbours",)
    excludes = ("pressure_gradient", "wall_pressure", "particle_walls")
    parameters = {
        "surface_weight": Float(default=0.05, positive=True, max=0.5,
                                doc="void weight C_full - C (fraction of a full kernel sum) above which a "
                                    "particle is at a free surface and gets its odd mirror"),
        "curved_tangent": Bool(default=True,
                               doc="the wall mirror's tangential moment follows the wall curvature "
                                   "(as wall_pressure.curved_tangent)"),
    }
    fields = {"fluid": {"acceleration": "dim", "pressure": 1, "density": 1, "mass": 1}}

    def run(self, state, t, dt):
        ctx = context(state)
        fl, f = ctx.fl, state.fluid
        code, ws, fs, ih = kernel_args(fl)
        n = f.count
        body = np.zeros(3)
        body[:fl.dim] = ww.body_acceleration(fl, state.ground_motion, t)
        walls = "wall_weight" in self.case["effects"]
        wall_z = np.zeros(n)
        wall_grad = np.zeros((n, 3))
        wall_moment = np.zeros((n, 3, 3))
        if walls:
            wc = ww.sheets(state)
            add_wall_sheets(wc.count, ww._views(f, f.dim)[1], wc.G, f["wall_weight"], wall_z, wall_grad)
            wall_moment[:, :fl.dim, :fl.dim] = ww.mirror_moment(state, self.params["curved_tangent"])
            tables = state.wall_tables
        else:
            tables = wt.wall_tables(fl.kernel.name, fl.dim)
        full = wt.lattice_sum(fl.kernel.name, fl.dim, round(fl.h / fl.dp, 12))
        x, p, rho = f["position"], f["pressure"], f["density"]
        vol = f["mass"] / rho
        sums = {"conc": vol * (ws * shape_w(code, 0.0)), "grad_c": np.zeros((n, 3)), "grad_p": np.zeros((n, 3)),
                "moment": np.zeros((n, 3, 3))}
        sum_pairs(ctx, x, x, ctx.ff, [PairTerm(volume_weight, "conc", (vol,)),
                                      PairTerm(volume_gradient, "grad_c", (vol,)),
                                      PairTerm(difference_gradient, "grad_p", (vol, p, p)),
                                      PairTerm(volume_moment, "moment", (vol,))], sums)
        consistent_acceleration(ih, p, rho, sums["conc"], sums["grad_c"], sums["grad_p"], sums["moment"], wall_z,
                                wall_grad, wall_moment, body, full, self.params["surface_weight"] * full, tables.q0,
                                tables.dq, tables.z, tables.g, tables.mnn, tables.mtt, f["acceleration"])
        if walls:  # the walls bear the mirror's pressure (the fluid's acceleration from it is not used)
            ww.mirror_pressure(state, body[:fl.dim], self.params["curved_tangent"], np.zeros((n, fl.dim)))
