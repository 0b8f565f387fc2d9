"""Free-surface detection (effect ``free_surface``): which fluid particles lie at the free surface.

Two criteria, both written every step as fields of the fluid (and so in the snapshots):

- ``kernel_sum`` (dimensionless): the particle concentration over that of a full lattice,

      C_a = (sum_b V_b W_ab + Z_a) / C_full,      V_b = m_b / rho_b,

  with the wall weight Z_a (``wall_weight``) or the wall particles (``particle_walls``,
  V_b = m_b / rho0) standing in for the fluid behind a wall, so that only a free
  surface lowers it.  It is the summation density over rho0, the thesis's criterion
  (0.95-0.97 rho0): the continuity density does not drop at a free surface, the
  kernel sum does.
- ``position_divergence`` (dimensionless): div r_a = -sum_b V_b x_ab . grad_a W_ab, equal to
  the dimension in the bulk and about half of it on the surface (Lee et al. 2008, J. Comput.
  Phys. 227:8417).  Behind a flat wall sheet at distance d the missing part is
  dim Z + d G (Gauss's theorem on the region behind the sheet, with Z = int W and G = the
  kernel's integral over the sheet, the wall weight's gradient).

``free_surface`` is 1 where the chosen ``criterion`` is below its threshold, else 0.
Phase ``after_step``: it sees the step's end positions with the step's pair lists
(valid within the Verlet skin) and wall sheets, so the flag is current in the output
and in the next step's effects.  It costs one fused pair pass (both sums) per step.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from scene.effects import Effect, register
from scene.schema import Choice, Float

from . import wall_tables as wt
from . import wall_weight as ww
from .kernels import shape_w
from .neighbour_search import context
from .pair_engine import SCALAR, PairTerm, pair_law, sum_pairs
from .pairs import kernel_args
from .sums import volume_weight

# The bulk value is the dimension.  2D: Lee et al. 2008.  3D: their 2.4 misses the corner
# particles of the surface of a column in a box of wall weights, at 2.48 (the side walls' weight
# counts the void above the surface as fluid); the second layer is at 2.79 (Wendland C2, h = 1.5 dp).
DIVERGENCE_THRESHOLD = {2: 1.5, 3: 2.5}


@pair_law(SCALAR, uses="F")
def position_divergence(i, j, dx, dy, dz, r2, r, W, F, a):
    """-V_j x_ij . grad_i W_ij = -V_j F r^2; a = (V,)."""
    return -a[0][j] * F * r2


@njit(cache=True, parallel=True)
def add_wall_sheets(dim, count, dist, Gs, Zsum, conc, div):
    """conc += Z_a; div += dim Z_a + sum_k d_k G_k (the fluid behind the wall sheets)."""
    for i in prange(conc.shape[0]):
        conc[i] += Zsum[i]
        div[i] += dim * Zsum[i]
        for k in range(count[i]):
            div[i] += dist[i, k] * Gs[i, k]


def surface_sums(state, wall_mass=None):
    """(C_a / C_full, div r_a) of every fluid particle, with the walls standing in for fluid (with
    ``wall_mass`` in place of the wall particles' masses: 0 leaves a wall particle out)."""
    ctx = context(state)
    fl, f = ctx.fl, state.fluid
    code, ws, _, _ = kernel_args(fl)
    x = f["position"]
    vol = f["mass"] / f["density"]
    sums = {"conc": vol * (ws * shape_w(code, 0.0)), "div": np.zeros(f.count)}   # own share: not in the lists
    terms = [PairTerm(volume_weight, "conc", (vol,)), PairTerm(position_divergence, "div", (vol,))]
    sum_pairs(ctx, x, x, ctx.ff, terms, sums)
    if ctx.boundary is not None:
        b = ctx.boundary.pset
        vb = (b["mass"] if wall_mass is None else wall_mass) / fl.rho0
        sum_pairs(ctx, x, b["position"], ctx.fb, [PairTerm(volume_weight, "conc", (vb,)),
                                                  PairTerm(position_divergence, "div", (vb,))], sums)
    if "wall_weight" in state.case["effects"]:
        wc = ww.sheets(state)
        dist = ww._views(f, fl.dim)[0]
        add_wall_sheets(fl.dim, wc.count, dist, wc.G, f["wall_weight"], sums["conc"], sums["div"])
    full = wt.lattice_sum(fl.kernel.name, fl.dim, round(fl.h / fl.dp, 12))
    return sums["conc"] / full, sums["div"]


@register
class FreeSurface(Effect):
    """Flags the free-surface particles by kernel sum or by divergence of position."""

    name = "free_surface"
    phase = "after_step"
    needs = ("fluid",)
    requires = ("fluid_neighbours",)
    parameters = {
        "criterion": Choice(default="kernel_sum", choices=("kernel_sum", "position_divergence"),
                            doc="what flags a particle: its kernel sum (summation density / rho0) or its "
                                "divergence of position below the threshold"),
        "kernel_sum_threshold": Float(default=0.95, positive=True, max=1.0,
                                      doc="surface where C_a / C_full is below this (the thesis: 0.95-0.97)"),
        "divergence_threshold": Float(default=None, positive=True, max=3.0,
                                      doc="surface where div r is below this; default 1.5 in 2D (Lee et al. "
                                          "2008), 2.5 in 3D"),
    }
    fields = {"fluid": {"free_surface": 1, "kernel_sum": 1, "position_divergence": 1}}

    def run(self, state, t, dt):
        f = state.fluid
        conc, div = surface_sums(state)
        f["kernel_sum"][:] = conc
        f["position_divergence"][:] = div
        if self.params["criterion"] == "kernel_sum":
            flagged = conc < self.params["kernel_sum_threshold"]
        else:
            limit = self.params["divergence_threshold"] or DIVERGENCE_THRESHOLD[f.dim]
            flagged = div < limit
        f["free_surface"][:] = flagged
