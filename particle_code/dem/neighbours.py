"""Effect ``grain_neighbours``: the Verlet pair list of the grains, with the contact history.

Candidate pairs (i < j) with |x_i - x_j| < r_i + r_j + s (s the skin, a fraction
``granular.skin`` of the smallest radius) are found with the shared cell list
(``particle_code.neighbours``, cells of 2 r_max + s) and stored as a CSR list: row
i holds its partners j > i sorted.  The list is rebuilt only when some grain has
moved more than s/2 since the last build (then no pair can have come into contact
unseen; Verlet 1967).  Between rebuilds the pair slots stay fixed, so the
per-pair contact history (the tangential spring xi, Cundall & Strack 1979) is
simply the slot's row; at a rebuild the history of every surviving pair (i, j) is
carried over to its new slot (the persistent contact list keyed by the pair).

A transposed index (for each grain, the slots where it is the second partner)
lets the contact laws write one force per pair and every grain gather its own
sum without races.  Pairs of the same rigid body and the corner spheres of
polyhedral blocks (``block_corner``) are never listed.  At each rebuild the wall
contact lists each grain's wall cells within r_i + s as well
(``walls.query.WallCandidateList``, which follows ``builds``).
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from scene.effects import Effect, register

from ..neighbours import adjacent_cells, build_cell_list, counting_sort
from .laws import HISTORY_WIDTH


@njit(cache=True, inline="always")
def _listed(i, j, pos, radius, body, corner, skin):
    if corner[j] or (body[i] >= 0 and body[i] == body[j]):
        return False
    dx = pos[i, 0] - pos[j, 0]
    dy = pos[i, 1] - pos[j, 1]
    dz = pos[i, 2] - pos[j, 2]
    rc = radius[i] + radius[j] + skin
    return dx * dx + dy * dy + dz * dz < rc * rc


@njit(cache=True, parallel=True)
def _pairs(pos, radius, body, corner, big, big_idx, skin, order, cell_start, cell_of, nx, ny, nz,
           row_start, col, fill):
    """Count (fill = False) or write (fill = True) the partners j > i of every i.

    Ordinary spheres find each other through the cell list; the few big spheres (a drop
    weight, radius above the cells' reach) are tested against everything directly, so the
    cells stay sized for the ordinary grains."""
    n = pos.shape[0]
    for i in prange(n):
        s = row_start[i]
        c = 0
        if corner[i]:
            if not fill:
                row_start[i + 1] = 0
            continue
        if big[i]:
            for j in range(i + 1, n):
                if _listed(i, j, pos, radius, body, corner, skin):
                    if fill:
                        col[s + c] = j
                    c += 1
        else:
            cells = np.empty(27, dtype=np.int64)
            m = adjacent_cells(cell_of[i], nx, ny, nz, cells)
            for a in range(m):
                for k in range(cell_start[cells[a]], cell_start[cells[a] + 1]):
                    j = order[k]
                    if j <= i or big[j]:
                        continue
                    if _listed(i, j, pos, radius, body, corner, skin):
                        if fill:
                            col[s + c] = j
                        c += 1
            for b in range(big_idx.shape[0]):
                j = big_idx[b]
                if j > i and _listed(i, j, pos, radius, body, corner, skin):
                    if fill:
                        col[s + c] = j
                    c += 1
        if not fill:
            row_start[i + 1] = c
        else:
            # insertion sort of the short row, so that a pair is found by a merge at the next build
            lo = row_start[i]
            for p in range(lo + 1, lo + c):
                v = col[p]
                q = p - 1
                while q >= lo and col[q] > v:
                    col[q + 1] = col[q]
                    q -= 1
                col[q + 1] = v


@njit(cache=True, parallel=True)
def _carry_history(old_start, old_col, old_hist, new_start, new_col, new_hist):
    """new_hist[slot of (i, j)] = old_hist[old slot of (i, j)] for pairs in both lists (merge of sorted rows)."""
    n = new_start.shape[0] - 1
    k = new_hist.shape[1]
    for i in prange(n):
        a = old_start[i]
        a_end = old_start[i + 1]
        for s in range(new_start[i], new_start[i + 1]):
            j = new_col[s]
            while a < a_end and old_col[a] < j:
                a += 1
            if a < a_end and old_col[a] == j:
                for q in range(k):
                    new_hist[s, q] = old_hist[a, q]
            else:
                for q in range(k):
                    new_hist[s, q] = 0.0


@njit(cache=True, parallel=True)
def max_displacement(pos, ref):
    """max_i |x_i - ref_i| (m)."""
    n = pos.shape[0]
    d2 = np.zeros(n)
    for i in prange(n):
        s = 0.0
        for k in range(3):
            d = pos[i, k] - ref[i, k]
            s += d * d
        d2[i] = s
    return np.sqrt(d2.max()) if n > 0 else 0.0


class PairList:
    """CSR pair list of the grains with per-pair history and the per-pair outputs of the contact laws."""

    def __init__(self, n: int):
        self.n = n
        self.row_start = np.zeros(n + 1, np.int64)
        self.col = np.zeros(0, np.int64)
        self.tstart = np.zeros(n + 1, np.int64)
        self.tslot = np.zeros(0, np.int64)
        self.hist = np.zeros((0, HISTORY_WIDTH))
        self.ref = None        # (N, 3) m, positions at the last build
        self.skin = 0.0        # m, of the last build: pairs closer than r_i + r_j + skin are listed
        self.builds = 0
        self._alloc_outputs()

    def _alloc_outputs(self):
        p = len(self.col)
        self.force = np.zeros((p, 3))      # on the first grain i of the pair, N
        self.torque_i = np.zeros((p, 3))   # N m
        self.torque_j = np.zeros((p, 3))
        self.normal_force = np.zeros(p)    # N
        self.dissipated = np.zeros(p)      # this step, J
        self.energy = np.zeros(p)          # elastic energy now, J

    @property
    def pairs(self) -> int:
        return len(self.col)

    def build(self, pos, radius, body, corner, skin):
        n = self.n
        if n == 0:
            return
        # spheres more than twice the median radius are "big": tested directly, not through the cells.
        # Block corners are never listed, so they size neither (their small radius would make cells
        # too fine for the clumps and spheres, and too many for a scene of a few bodies apart)
        listed = corner == 0
        if not listed.any():  # only block corners: no pair to find, one cell holds them all
            big = np.zeros(n, bool)
            cell = float(np.ptp(pos, axis=0).max()) + 2.0 * float(radius.max()) + skin
        else:
            big = listed & (radius > 2.0 * np.median(radius[listed]))
            small = listed & ~big
            cell = 2.0 * float(radius[small].max() if small.any() else radius[listed].max()) + skin
        big_idx = np.nonzero(big)[0].astype(np.int64)
        order, cell_start, cell_of, grid = build_cell_list(pos, cell)
        _, _, nx, ny, nz = grid
        row_start = np.zeros(n + 1, np.int64)
        col = np.empty(0, np.int64)
        _pairs(pos, radius, body, corner, big, big_idx, skin, order, cell_start, cell_of, nx, ny, nz,
               row_start, col, False)
        np.cumsum(row_start, out=row_start)
        col = np.empty(row_start[-1], np.int64)
        _pairs(pos, radius, body, corner, big, big_idx, skin, order, cell_start, cell_of, nx, ny, nz,
               row_start, col, True)
        hist = np.zeros((len(col), HISTORY_WIDTH))
        _carry_history(self.row_start, self.col, self.hist, row_start, col, hist)
        self.row_start, self.col, self.hist = row_start, col, hist
        # the slots s with col[s] == j for each grain j: the stable sort of col, the rows' slots being in row order
        self.tslot, self.tstart = counting_sort(col, n)
        self.ref = pos.copy()
        self.skin = float(skin)
        self.builds += 1
        self._alloc_outputs()


def pair_list(grains) -> PairList:
    """The grains' pair list (created on first use)."""
    pl = grains.dem.pairs
    if pl is None:
        pl = grains.dem.pairs = PairList(grains.count)
    return pl


@register
class GrainNeighbours(Effect):
    """Verlet pair list of the grains (rebuilt when a grain moved more than half the skin)."""

    name = "grain_neighbours"
    phase = "neighbours"
    parameters = {}
    fields = {"grains": {"position": "dim", "radius": 1}}
    needs = ("granular",)

    def setup(self, state):
        g = state.grains
        self.pairs = pair_list(g)
        self.skin = self.case["granular"]["skin"] * float(g["radius"].min()) if g.count else 0.0
        self._rebuild(g)

    def _rebuild(self, g):
        self.pairs.build(g["position"], g["radius"], g["body"], g["block_corner"], self.skin)

    def run(self, state, t, dt):
        g = state.grains
        if g.count and max_displacement(g["position"], self.pairs.ref) > 0.5 * self.skin:
            self._rebuild(g)
