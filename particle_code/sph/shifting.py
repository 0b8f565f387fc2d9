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
from .kernels import shape_w
from .neighbour_search import context
from .pair_engine import PairTerm, sum_pairs
from .pairs import kernel_args
from .sums import difference_gradient, velocity_gradient, volume_gradient, volume_moment, volume_weight


@njit(cache=True, inline="always")
def _inverse(m, dim):
    """(ok, m^-1 as a 3x3 tuple of rows) of the leading dim x dim block of m (2D: third row/column 0)."""
    if dim == 2:
        det = m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0]
        if abs(det) < 1e-3:
            return False, ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        return True, ((m[1, 1] / det, -m[0, 1] / det, 0.0), (-m[1, 0] / det, m[0, 0] / det, 0.0),
                      (0.0, 0.0, 0.0))
    c00 = m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1]
    c01 = m[1, 2] * m[2, 0] - m[1, 0] * m[2, 2]
    c02 = m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0]
    det = m[0, 0] * c00 + m[0, 1] * c01 + m[0, 2] * c02
    if abs(det) < 1e-3:
        return False, ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    c10 = m[0, 2] * m[2, 1] - m[0, 1] * m[2, 2]
    c11 = m[0, 0] * m[2, 2] - m[0, 2] * m[2, 0]
    c12 = m[0, 1] * m[2, 0] - m[0, 0] * m[2, 1]
    c20 = m[0, 1] * m[1, 2] - m[0, 2] * m[1, 1]
    c21 = m[0, 2] * m[1, 0] - m[0, 0] * m[1, 2]
    c22 = m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0]
    return True, ((c00 / det, c10 / det, c20 / det), (c01 / det, c11 / det, c21 / det),
                  (c02 / det, c12 / det, c22 / det))


@njit(cache=True, parallel=True)
def apply_shift(coef, max_shift, threshold, conc, grad_c, moment, grad_rho, grad_v, x, v, rho, shift):
    """delta r = -coef grad C (|delta r| <= max_shift) where conc >= threshold; carry rho and v along.

    Writes shift (N, dim) m and updates x, v, rho in place.  The carry solves
    M grad f = sum V (f_b - f_a) grad W (M[a, c] = sum V grad_a W (x_b - x_a)_c); a
    particle whose M is near singular is shifted without it.
    """
    n, dim = x.shape
    for i in prange(n):
        sx = sy = sz = 0.0
        if conc[i] >= threshold:
            sx = -coef * grad_c[i, 0]
            sy = -coef * grad_c[i, 1]
            sz = -coef * grad_c[i, 2]
            s2 = sx * sx + sy * sy + sz * sz
            if s2 > max_shift * max_shift:
                s = max_shift / math.sqrt(s2)
                sx *= s
                sy *= s
                sz *= s
            ok, inv = _inverse(moment[i], dim)
            if ok:
                for row in range(4):                     # row 0: density, rows 1..3: velocity components
                    if row > dim:
                        break
                    if row == 0:
                        b0, b1, b2 = grad_rho[i, 0], grad_rho[i, 1], grad_rho[i, 2]
                    else:
                        b0, b1, b2 = grad_v[i, row - 1, 0], grad_v[i, row - 1, 1], grad_v[i, row - 1, 2]
                    d = (sx * (inv[0][0] * b0 + inv[0][1] * b1 + inv[0][2] * b2)
                         + sy * (inv[1][0] * b0 + inv[1][1] * b1 + inv[1][2] * b2)
                         + sz * (inv[2][0] * b0 + inv[2][1] * b1 + inv[2][2] * b2))
                    if row == 0:
                        rho[i] += d
                    else:
                        v[i, row - 1] += d
            x[i, 0] += sx
            x[i, 1] += sy
            if dim == 3:
                x[i, 2] += sz
        shift[i, 0] = sx
        shift[i, 1] = sy
        if dim == 3:
            shift[i, 2] = sz


@njit(cache=True, parallel=True)
def add_wall_sheets(count, normal, Gs, Zsum, conc, grad_c):
    """conc[a] += Z_a; grad_c[a] -= sum_k G_k n_k (the wall weight and its gradient)."""
    n, S, dim = normal.shape
    for i in prange(n):
        conc[i] += Zsum[i]
        for k in range(count[i]):
            for a in range(dim):
                grad_c[i, a] -= Gs[i, k] * normal[i, k, a]   # grad_c has 3 components in 2D too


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
    sums = {"conc": vol * (ws * shape_w(code, 0.0)),       # the particle's own share; the pair lists hold b != a
            "grad_c": np.zeros((n, 3)), "moment": np.zeros((n, 3, 3)), "grad_rho": np.zeros((n, 3)),
            "grad_v": np.zeros((n, 3, 3))}
    sum_pairs(ctx, x, x, ctx.ff, [PairTerm(volume_weight, "conc", (vol,)), PairTerm(volume_gradient, "grad_c", (vol,)),
                                  PairTerm(volume_moment, "moment", (vol,)),
                                  PairTerm(difference_gradient, "grad_rho", (vol, rho, rho)),
                                  PairTerm(velocity_gradient, "grad_v", (vol, v, v))], sums)
    # the walls count in the concentration; the carried gradients are the fluid's own
    # (renormalised, so exact for linear fields however the walls truncate the support)
    if ctx.boundary is not None:
        b = ctx.boundary.pset
        vb = b["mass"] / fl.rho0
        sum_pairs(ctx, x, b["position"], ctx.fb, [PairTerm(volume_weight, "conc", (vb,)),
                                                  PairTerm(volume_gradient, "grad_c", (vb,))], sums)
    conc, grad_c, moment, grad_rho, grad_v = (sums[k] for k in ("conc", "grad_c", "moment", "grad_rho", "grad_v"))
    if "wall_weight" in state.case["effects"]:
        wc = ww.sheets(state)
        add_wall_sheets(wc.count, ww._views(f, dim)[1], wc.G, f["wall_weight"], conc, grad_c)
    return conc, grad_c, moment, grad_rho, grad_v
