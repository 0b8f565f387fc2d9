"""Fickian particle shifting (effect ``particle_shifting``; Lind, Xu, Stansby & Rogers 2012, JCP 231:1499).

After each step every particle with a full kernel support is moved down the
gradient of its particle concentration

    C_a = sum_b V_b W_ab + Z_a,     grad C_a = sum_b V_b grad_a W_ab - sum_k G_k n_k,

    delta r_a = -A h^2 grad C_a                                      (m)

with V_b = m_b / rho_b, the wall weight Z_a and its gradient -G_k n_k per wall
sheet (``wall_weight``; with ``particle_walls`` the wall particles enter the sum
with their volume m_b / rho0 instead).  A lattice that a fill left uneven (the
rings of a cylinder, a cubic lattice clipped by a sphere) has a kernel number
density that varies by a few per cent, and the pressure force reads that as a
body force of a few per cent of g that no pressure field can balance: it drives
a slow circulation.  Shifting evens the concentration out; run during the damped
start (``end`` = the settling duration) it is the packing step of the initial
state (validated here only in that use and on a jittered lattice,
``tests/sph/test_shifting.py``); run throughout it is the shifting of violent
flows in the literature.

The particle's density and velocity are carried to the new position to first
order, rho_a += delta r_a . grad rho_a and v_a += (grad v_a)^T delta r_a, with
the gradients of the renormalised difference form (Bonet & Lok 1999): grad f_a
= M_a^-1 sum_b V_b (f_b - f_a) grad_a W_ab, M_a = sum_b V_b grad_a W_ab (x) x_ba,
exact for linear fields with a truncated support (next to a wall).

Particles with C_a below ``surface_threshold`` times the full-lattice sum
(within about one support of a free surface, where grad C points into the
fluid because the fluid ends) are not shifted: there the concentration
gradient is the surface, not unevenness.  Each shift is limited to
``max_shift`` dp per step: shifting is a correction of the particle order, not
transport.

The shift is computed after the drift with the step's neighbour lists (valid to
the one step's drift within the Verlet skin, and the displacement counts
towards the next list rebuild) and wall sheets (a drift v dt old).  It conserves
mass exactly (masses do not change) but not momentum: it is not a force.
No time-step limit; stable for A h^2 below about dp^2 / (2 dim).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from scene.effects import Effect, register
from scene.schema import Float

from . import wall_tables as wt
from . import wall_weight as ww
from .kernels import shape_fac, shape_w
from .neighbour_search import context
from .pairs import kernel_args, separation


@njit(cache=True, parallel=True, fastmath=True)
def concentration_sums(code, wscale, fscale, inv_h, x, v, rho, xs, vs, rhos, vols, start, pairs, per, carry,
                       conc, grad_c, moment, grad_rho, grad_v):
    """Add, for every particle a, the sums over its neighbours b of one set (volumes ``vols`` m^3).

    conc[a] += sum V_b W_ab; grad_c[a] += sum V_b grad_a W_ab (1/m); and with ``carry``
    moment[a] += sum V_b grad_a W_ab (x) (x_b - x_a), grad_rho[a] += sum V_b (rho_b - rho_a) grad_a W_ab,
    grad_v[a, d] += sum V_b (v_b,d - v_a,d) grad_a W_ab.
    """
    dim = x.shape[1]
    for i in prange(x.shape[0]):
        for k in range(start[i], start[i + 1]):
            j = pairs[k]
            dx, dy, dz = separation(x, i, xs, j, per)
            r = (dx * dx + dy * dy + dz * dz) ** 0.5
            q = r * inv_h
            vol = vols[j]
            conc[i] += vol * wscale * shape_w(code, q)
            f = vol * fscale * shape_fac(code, q)       # V_b (1/r) dW/dr
            g = (f * dx, f * dy, f * dz)               # V_b grad_a W_ab
            sep = (-dx, -dy, -dz)                      # x_b - x_a
            drho = rhos[j] - rho[i]
            for a in range(dim):
                grad_c[i, a] += g[a]
            if not carry:
                continue
            for a in range(dim):
                grad_rho[i, a] += drho * g[a]
                for c in range(dim):
                    moment[i, a, c] += g[a] * sep[c]
                    grad_v[i, c, a] += (vs[j, c] - v[i, c]) * g[a]


@njit(cache=True, inline="always")
def _solve(m, b, dim, out):
    """out = m^-1 b for a 2x2 / 3x3 m by Cramer's rule; False (out untouched) if m is near singular."""
    if dim == 2:
        det = m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0]
        if abs(det) < 1e-3:
            return False
        out[0] = (m[1, 1] * b[0] - m[0, 1] * b[1]) / det
        out[1] = (m[0, 0] * b[1] - m[1, 0] * b[0]) / det
        return True
    c00 = m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1]
    c01 = m[1, 2] * m[2, 0] - m[1, 0] * m[2, 2]
    c02 = m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0]
    det = m[0, 0] * c00 + m[0, 1] * c01 + m[0, 2] * c02
    if abs(det) < 1e-3:
        return False
    c10 = m[0, 2] * m[2, 1] - m[0, 1] * m[2, 2]
    c11 = m[0, 0] * m[2, 2] - m[0, 2] * m[2, 0]
    c12 = m[0, 1] * m[2, 0] - m[0, 0] * m[2, 1]
    c20 = m[0, 1] * m[1, 2] - m[0, 2] * m[1, 1]
    c21 = m[0, 2] * m[1, 0] - m[0, 0] * m[1, 2]
    c22 = m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0]
    out[0] = (c00 * b[0] + c10 * b[1] + c20 * b[2]) / det
    out[1] = (c01 * b[0] + c11 * b[1] + c21 * b[2]) / det
    out[2] = (c02 * b[0] + c12 * b[1] + c22 * b[2]) / det
    return True


@njit(cache=True, parallel=True)
def apply_shift(coef, max_shift, threshold, conc, grad_c, moment, grad_rho, grad_v, x, v, rho, shift):
    """delta r = -coef grad C (|delta r| <= max_shift) where conc >= threshold; carry rho and v along.

    Writes shift (N, dim) m and updates x, v, rho in place.  Returns nothing; a
    particle whose moment matrix is near singular is shifted without the carry.
    """
    n, dim = x.shape
    for i in prange(n):
        for a in range(dim):
            shift[i, a] = 0.0
        if conc[i] < threshold:
            continue
        s2 = 0.0
        for a in range(dim):
            shift[i, a] = -coef * grad_c[i, a]
            s2 += shift[i, a] * shift[i, a]
        if s2 > max_shift * max_shift:
            s = max_shift / math.sqrt(s2)
            for a in range(dim):
                shift[i, a] *= s
        # the carry uses the moment transposed: sum V (f_b - f_a) grad W = M grad f with
        # M[a, c] = sum V grad_a W (x_b - x_a)_c, so grad f = M^-1 (sum ...)
        mt = np.empty((dim, dim))
        for a in range(dim):
            for c in range(dim):
                mt[a, c] = moment[i, a, c]
        gr = np.empty(dim)
        rhs = np.empty(dim)
        for a in range(dim):
            rhs[a] = grad_rho[i, a]
        if _solve(mt, rhs, dim, gr):
            for a in range(dim):
                rho[i] += shift[i, a] * gr[a]
            for c in range(dim):
                for a in range(dim):
                    rhs[a] = grad_v[i, c, a]
                if _solve(mt, rhs, dim, gr):
                    for a in range(dim):
                        v[i, c] += shift[i, a] * gr[a]
        for a in range(dim):
            x[i, a] += shift[i, a]


@njit(cache=True, parallel=True)
def add_wall_sheets(count, normal, Gs, Zsum, conc, grad_c):
    """conc[a] += Z_a; grad_c[a] -= sum_k G_k n_k (the wall weight and its gradient)."""
    n, S, dim = normal.shape
    for i in prange(n):
        conc[i] += Zsum[i]
        for k in range(count[i]):
            for a in range(dim):
                grad_c[i, a] -= Gs[i, k] * normal[i, k, a]


@register
class ParticleShifting(Effect):
    """Fickian shifting down the concentration gradient, density and velocity carried along."""

    name = "particle_shifting"
    phase = "after_step"
    needs = ("fluid",)
    requires = ("fluid_neighbours",)
    parameters = {
        "coefficient": Float(default=0.01, positive=True, max=0.05,
                             doc="A in delta r = -A h^2 grad C (dimensionless)"),
        "max_shift": Float(default=0.05, positive=True, max=0.5, doc="largest shift per step, in dp"),
        "surface_threshold": Float(default=0.95, positive=True, max=1.0,
                                   doc="particles whose concentration is below this fraction of the "
                                       "full-lattice sum (near a free surface) are not shifted"),
        "end": Float(default=math.inf, min=0.0, unit="s",
                     doc="shift only while t < end (the settling duration for a packing start)"),
    }
    fields = {"fluid": {"position": "dim", "velocity": "dim", "density": 1, "mass": 1, "shift": "dim"}}

    def setup(self, state):
        fl = context(state).fl
        self.full = wt.lattice_sum(fl.kernel.name, fl.dim, round(fl.h / fl.dp, 12))

    def run(self, state, t, dt):
        # after_step runs at the step's end time t = t_old + dt
        f = state.fluid
        if t - dt >= self.params["end"]:
            f["shift"][:] = 0.0
            return
        fl = context(state).fl
        conc, grad_c, moment, grad_rho, grad_v = concentration(state)
        apply_shift(self.params["coefficient"] * fl.h * fl.h, self.params["max_shift"] * fl.dp,
                    self.params["surface_threshold"] * self.full, conc, grad_c, moment, grad_rho, grad_v,
                    f["position"], f["velocity"], f["density"], f["shift"])


def concentration(state):
    """(C, grad C, M, sum V drho grad W, sum V dv grad W) of every fluid particle (see the module text).

    C dimensionless, grad C 1/m; uses this step's neighbour lists and, with
    ``wall_weight``, its wall sheets.
    """
    ctx = context(state)
    fl, f = ctx.fl, state.fluid
    n, dim = f.count, fl.dim
    code, ws, fs, ih = kernel_args(fl)
    x, v, rho = f["position"], f["velocity"], f["density"]
    vol = f["mass"] / rho
    conc = vol * (ws * shape_w(code, 0.0))       # the particle's own share; the pair lists hold b != a
    grad_c = np.zeros((n, dim))
    moment = np.zeros((n, dim, dim))
    grad_rho = np.zeros((n, dim))
    grad_v = np.zeros((n, dim, dim))
    concentration_sums(code, ws, fs, ih, x, v, rho, x, v, rho, vol, ctx.ff.start, ctx.ff.pairs,
                       ctx.period, True, conc, grad_c, moment, grad_rho, grad_v)
    # the walls count in the concentration; the carried gradients are the fluid's own
    # (renormalised, so exact for linear fields however the walls truncate the support)
    if ctx.boundary is not None:
        b = ctx.boundary.pset
        concentration_sums(code, ws, fs, ih, x, v, rho, b["position"], b["velocity"], b["density"],
                           b["mass"] / fl.rho0, ctx.fb.start, ctx.fb.pairs, ctx.period, False, conc, grad_c,
                           moment, grad_rho, grad_v)
    if "wall_weight" in state.case["effects"]:
        wc = ww.sheets(state)
        add_wall_sheets(wc.count, ww._views(f, dim)[1], wc.G, f["wall_weight"], conc, grad_c)
    return conc, grad_c, moment, grad_rho, grad_v
