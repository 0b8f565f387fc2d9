"""Neighbour search for the fluid set (and the fixed wall particles, if any).

Effect ``fluid_neighbours`` (phase "neighbours"): it puts the fluid (and
wall-particle) positions on one uniform grid with cells of edge = kernel support
+ skin (periodic axes wrap, ``particle_code.neighbours.Grid``), sorts them by
cell with a counting sort, reorders the fluid set in Z-order of the cells
(``ParticleSet.permute``, ``neighbours.morton_keys``: neighbours close in memory) and builds CSR pair
lists of the points closer than support + skin (a Verlet list; Verlet 1967,
Phys. Rev. 159:98):

- ``ctx.ff``: fluid -> fluid (self excluded),
- ``ctx.fb``: fluid -> wall particles, ``ctx.bf``: wall particles -> fluid
  (the transpose of ``fb``).

The lists are rebuilt only when a point may have entered the support of
another since the last build: when 2 max|x - x_build| (fluid), or the fluid's
plus the walls' largest displacement, exceeds the skin.  Pair kernels see pairs
up to support + skin and get zero weight beyond the support (the kernels are
cut there), so the result is the exact support sum.  Static wall particles are
binned once.

The pair kernels of the other SPH effects read these lists from ``state.sph``
(an ``SPHContext``).  Cost is linear in N (counting sort + a fixed number of
candidate cells per particle).

Note for other effects: after a permutation the fluid arrays are new objects in
a new order; fetch them from ``state.fluid`` every step and keep no per-particle
data outside the particle set.
"""
from __future__ import annotations

import time

import numpy as np

from scene.effects import Effect, register
from scene.schema import Float, Int

from ..neighbours import CellList, PairList, TransposedPairList, make_grid, max_displacement, morton_keys
from .pairs import choose_threads


class SPHContext:
    """Per-run SPH wiring on ``state.sph``: constants, grid, cell and pair lists, wall particles."""

    def __init__(self, fl):
        self.fl = fl
        self.grid = None
        self.fluid_cells = None
        self.ff = self.fb = self.bf = None
        self.boundary = None        # particle_walls.WallParticles when particle walls are on
        self.step = -1              # step index of the lists above
        self.period = np.ascontiguousarray(self.fl.period)
        self.cutoff = self.fl.support  # of the pair lists: support + skin (m)
        self.builds = 0             # how many times the lists were rebuilt
        self.build_time = 0.0       # s spent in those builds (a diagnostic for the benchmark)


def context(state) -> SPHContext:
    """The SPH context of ``state`` (created on first use)."""
    ctx = state.sph
    if ctx is None:
        ctx = state.sph = SPHContext(state.fluid_constants)
    return ctx


@register
class FluidNeighbours(Effect):
    """Cell grid (edge = support + skin), counting sort, cell-order permutation and Verlet pair lists."""

    name = "fluid_neighbours"
    phase = "neighbours"
    needs = ("fluid",)
    parameters = {
        "sort_interval": Int(default=1, min=1,
                             doc="reorder the fluid set in cell order at every this many list builds"),
        "skin": Float(default=0.1, min=0.0, max=1.0,
                      doc="Verlet skin as a fraction of the kernel support: lists hold pairs closer than "
                          "(1 + skin) support and are rebuilt when particles have moved skin/2"),
    }
    fields = {"fluid": {"position": "dim"}}

    def setup(self, state):
        choose_threads(state)
        ctx = context(state)
        ctx.cutoff = ctx.fl.support * (1.0 + self.params["skin"])
        self.x_build = None
        self.xb_build = None
        self.wall_cells = None
        self.wall_key = None

    def _stale(self, ctx, fluid, bnd) -> bool:
        if ctx.ff is None or self.x_build is None or self.x_build.shape != fluid["position"].shape:
            return True
        skin = ctx.cutoff - ctx.fl.support
        d_f = max_displacement(fluid["position"], self.x_build, ctx.period)
        d_w = 0.0
        if bnd is not None and bnd.moving:
            d_w = max_displacement(bnd.pset["position"], self.xb_build, ctx.period)
        return 2.0 * d_f > skin or d_f + d_w > skin

    def run(self, state, t, dt):
        ctx = context(state)
        fluid = state.fluid
        bnd = ctx.boundary
        if bnd is not None:
            bnd.invalidate()
        if self._stale(ctx, fluid, bnd):
            self.build(ctx, fluid, bnd)
        ctx.step = state.steps

    def build(self, ctx, fluid, bnd) -> None:
        start = time.perf_counter()
        fl = ctx.fl
        sets = [fluid["position"]] + ([bnd.pset["position"]] if bnd is not None else [])
        ctx.grid = make_grid(sets, ctx.cutoff, fl.periodic_origin, fl.period if fl.periodic else None, ctx.grid)
        cells = CellList(fluid["position"], ctx.grid)
        if ctx.builds % self.params["sort_interval"] == 0:
            # memory order = Z-order of the cells (locality in all directions); the cell
            # list itself stays row-major, reached through cells.order
            order = np.argsort(morton_keys(cells.cell_of, ctx.grid.counts), kind="stable")
            fluid.permute(order)
            cells = CellList(fluid["position"], ctx.grid)
        x = fluid["position"]
        ctx.fluid_cells = cells
        last_ff, ctx.ff = (None if ctx.ff is None else ctx.ff.start), None
        ctx.ff = PairList(x, cells, x, cells, ctx.cutoff, True, last_ff)
        if bnd is not None:
            xb = bnd.pset["position"]
            key = (tuple(ctx.grid.origin), tuple(ctx.grid.cell_size), tuple(ctx.grid.counts))
            if bnd.moving or self.wall_cells is None or key != self.wall_key:
                cells_b = CellList(xb, ctx.grid)
                bnd.pset.permute(np.argsort(morton_keys(cells_b.cell_of, ctx.grid.counts), kind="stable"))
                xb = bnd.pset["position"]
                self.wall_cells = CellList(xb, ctx.grid)
                self.wall_key = key
            last_fb, ctx.fb, ctx.bf = (None if ctx.fb is None else ctx.fb.start), None, None
            ctx.fb = PairList(x, cells, xb, self.wall_cells, ctx.cutoff, False, last_fb)
            ctx.bf = TransposedPairList(ctx.fb, xb.shape[0], x.shape[0])
            self.xb_build = xb.copy()
        self.x_build = x.copy()
        ctx.builds += 1
        ctx.build_time += time.perf_counter() - start
