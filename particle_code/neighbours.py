"""Uniform cell grid for neighbour search (2D and 3D), built by counting sort.

The grid covers the bounding box of the points with cubic cells of edge
``cell_size`` (the kernel support for SPH, the largest contact distance for DEM),
so every neighbour of a point within ``cell_size`` lies in its own cell or one of
the 3^dim adjacent ones.  ``build_cell_list`` returns

- ``order``: point indices sorted by cell (stable counting sort, O(N));
- ``cell_start``: for linear cell c, its points are ``order[cell_start[c]:cell_start[c+1]]``;
- ``cell_of``: linear cell index of each point;
- ``grid``: (origin (3,), cell_size, nx, ny, nz) as a tuple of arrays/scalars.

Pair kernels loop in gather form over ``adjacent_cells``; permuting the particle
arrays by ``order`` (``ParticleSet.permute``) keeps neighbours close in memory.

The CSR machinery is shared by every neighbour structure of the particle
program: ``counting_sort`` (integer keys -> order and row offsets; the cell
lists, the DEM pair list's transpose) and ``csr_transpose`` (the rows of each
column of a CSR list; the SPH wall-particle pairs, the wall bins of
``walls.query.bins``).
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

# A grid far larger than the point count means points have flown apart
# (an instability or a leak); refuse rather than allocate gigabytes.
MAX_CELLS_PER_POINT = 64


class GridTooLarge(RuntimeError):
    pass


@njit(cache=True)
def _bounds(positions):
    n, dim = positions.shape
    lo = np.full(3, 0.0)
    hi = np.full(3, 0.0)
    for k in range(dim):
        lo[k] = np.inf
        hi[k] = -np.inf
    for i in range(n):
        for k in range(dim):
            x = positions[i, k]
            if x < lo[k]:
                lo[k] = x
            if x > hi[k]:
                hi[k] = x
    return lo, hi


@njit(cache=True, parallel=True)
def _cell_indices(positions, origin, cell_size, nx, ny, nz):
    n, dim = positions.shape
    cell_of = np.empty(n, dtype=np.int64)
    inv = 1.0 / cell_size
    for i in prange(n):
        ix = int((positions[i, 0] - origin[0]) * inv)
        iy = int((positions[i, 1] - origin[1]) * inv)
        iz = int((positions[i, 2] - origin[2]) * inv) if dim == 3 else 0
        ix = min(ix, nx - 1)
        iy = min(iy, ny - 1)
        iz = min(iz, nz - 1)
        cell_of[i] = (iz * ny + iy) * nx + ix
    return cell_of


@njit(cache=True)
def _key_start(keys, n_keys):
    """CSR offsets of integer keys in [0, n_keys): start[c] = number of keys below c (n_keys + 1,)."""
    start = np.zeros(n_keys + 1, dtype=np.int64)
    for i in range(keys.shape[0]):
        start[keys[i] + 1] += 1
    for c in range(n_keys):
        start[c + 1] += start[c]
    return start


@njit(cache=True)
def counting_sort(keys, n_keys):
    """Stable counting sort of the integer ``keys`` (each in [0, n_keys)): (order, start), O(N + n_keys).

    The indices of the entries with key c are ``order[start[c]:start[c+1]]``, in
    increasing order.  The one sort of the cell lists here and of the DEM pair
    list's transpose (its slots by second grain: a CSR list's slots are in row
    order already); ``csr_transpose`` is the same sort writing rows for slots.
    """
    start = _key_start(keys, n_keys)
    fill = start[:-1].copy()
    order = np.empty(keys.shape[0], dtype=np.int64)
    for i in range(keys.shape[0]):
        c = keys[i]
        order[fill[c]] = i
        fill[c] += 1
    return order, start


@njit(cache=True)
def csr_transpose(start, cols, n_cols, rows_t):
    """Transpose of a CSR pattern (row i lists the columns ``cols[start[i]:start[i+1]]``): returns start_t.

    Column j's rows go to ``rows_t[start_t[j]:start_t[j+1]]`` (``rows_t`` as long as
    ``cols``, of the caller's integer type), in increasing order: ``counting_sort``
    of the columns with each entry's row written in place of its slot (fused: a
    sort then a gather of the rows took three times as long at 4e6 pairs).  The
    SPH wall-particle pair list seen from the wall particles, and the wall bins'
    cells from the cells' bins (``walls.query.bins``).
    """
    start_t = _key_start(cols, n_cols)
    fill = start_t[:-1].copy()
    for i in range(start.shape[0] - 1):
        for k in range(start[i], start[i + 1]):
            j = cols[k]
            rows_t[fill[j]] = i
            fill[j] += 1
    return start_t


def build_cell_list(positions: np.ndarray, cell_size: float):
    """Cell list of ``positions`` (N, dim) with cells of edge ``cell_size`` (m)."""
    if not cell_size > 0:
        raise ValueError(f"cell_size must be > 0, got {cell_size}")
    n, dim = positions.shape
    if n == 0:
        origin = np.zeros(3)
        return np.empty(0, np.int64), np.zeros(2, np.int64), np.empty(0, np.int64), (origin, cell_size, 1, 1, 1)
    lo, hi = _bounds(positions)
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise FloatingPointError("non-finite particle positions")
    counts = np.ones(3, dtype=np.int64)
    counts[:dim] = np.floor((hi[:dim] - lo[:dim]) / cell_size).astype(np.int64) + 1
    ncells = int(np.prod(counts))
    if ncells > MAX_CELLS_PER_POINT * n + 1_000_000:
        raise GridTooLarge(
            f"points spread over {hi[:dim] - lo[:dim]} m need {ncells} cells of {cell_size} m "
            f"for {n} points: particles have flown apart")
    nx, ny, nz = int(counts[0]), int(counts[1]), int(counts[2])
    cell_of = _cell_indices(positions, lo, cell_size, nx, ny, nz)
    order, cell_start = counting_sort(cell_of, ncells)
    return order, cell_start, cell_of, (lo, float(cell_size), nx, ny, nz)


@njit(cache=True)
def adjacent_cells(c, nx, ny, nz, out):
    """Write the linear indices of cell ``c`` and its neighbours (up to 27) into ``out``; return the count."""
    ix = c % nx
    iy = (c // nx) % ny
    iz = c // (nx * ny)
    m = 0
    for dz in range(-1, 2):
        jz = iz + dz
        if jz < 0 or jz >= nz:
            continue
        for dy in range(-1, 2):
            jy = iy + dy
            if jy < 0 or jy >= ny:
                continue
            for dx in range(-1, 2):
                jx = ix + dx
                if jx < 0 or jx >= nx:
                    continue
                out[m] = (jz * ny + jy) * nx + jx
                m += 1
    return m


@njit(cache=True, parallel=True)
def count_neighbours(positions, radius, order, cell_start, cell_of, nx, ny, nz):
    """Number of other points within ``radius`` of each point (a diagnostic and a test of the grid)."""
    n, dim = positions.shape
    counts = np.zeros(n, dtype=np.int64)
    r2 = radius * radius
    for i in prange(n):
        cells = np.empty(27, dtype=np.int64)
        m = adjacent_cells(cell_of[i], nx, ny, nz, cells)
        total = 0
        for a in range(m):
            c = cells[a]
            for k in range(cell_start[c], cell_start[c + 1]):
                j = order[k]
                if j == i:
                    continue
                d2 = 0.0
                for q in range(dim):
                    d = positions[i, q] - positions[j, q]
                    d2 += d * d
                if d2 < r2:
                    total += 1
        counts[i] = total
    return counts


# ---------------------------------------------------------------------------
# Shared grids (several point sets on one grid), periodic axes, precomputed
# neighbour cells and per-particle neighbour lists.  Used by the SPH effects;
# build_cell_list / adjacent_cells above stay as they are for DEM.
# ---------------------------------------------------------------------------


class Grid:
    """A uniform grid of ``counts`` cells of edge ``cell_size[k]`` (m) from ``origin``.

    On a periodic axis (``period[k] > 0``, m) the grid spans exactly one period
    with ``counts[k] = floor(period / cutoff)`` cells (each at least ``cutoff``
    wide) and the neighbour cells wrap around; the image shift of each
    neighbour cell is ``nbr_shift[nbr_image[c, a]]``.  ``nbr_cells[c, :nbr_count[c]]`` are the
    cells adjacent to ``c`` (itself included), precomputed once per grid shape.
    """

    def __init__(self, origin, cell_size, counts, period):
        self.origin = np.ascontiguousarray(origin, dtype=np.float64)
        self.cell_size = np.ascontiguousarray(cell_size, dtype=np.float64)
        self.counts = np.ascontiguousarray(counts, dtype=np.int64)
        self.period = np.ascontiguousarray(period, dtype=np.float64)
        self.ncells = int(np.prod(self.counts))
        self.nbr_cells, self.nbr_count, self.nbr_image = _neighbour_cells(self.counts, self.period)
        self.nbr_shift = image_shifts(self.period)

    def same_shape(self, counts, period) -> bool:
        return np.array_equal(self.counts, counts) and np.array_equal(self.period, period)


@njit(cache=True)
def _neighbour_cells(counts, period):
    """(cells, count, image): the adjacent cells of each cell (int32, -1 past the count) and, per adjacent
    cell, the index (sx + 1) + 3 (sy + 1) + 9 (sz + 1) of its image shift (s_k period_k, s_k in -1, 0, 1) in
    ``image_shifts``: a cell's table is 27 x 5 bytes, not 27 x 32 (the shift vectors themselves)."""
    nx, ny, nz = counts[0], counts[1], counts[2]
    ncells = nx * ny * nz
    cells = np.full((ncells, 27), -1, dtype=np.int32)
    count = np.zeros(ncells, dtype=np.int64)
    image = np.full((ncells, 27), 13, dtype=np.uint8)       # 13: no shift
    n_axis = np.array([nx, ny, nz])
    for c in range(ncells):
        idx = np.array([c % nx, (c // nx) % ny, c // (nx * ny)])
        m = 0
        for dz in range(-1, 2):
            for dy in range(-1, 2):
                for dx in range(-1, 2):
                    d = (dx, dy, dz)
                    ok = True
                    j = np.zeros(3, dtype=np.int64)
                    code = 13
                    for k in range(3):
                        jk = idx[k] + d[k]
                        if jk < 0 or jk >= n_axis[k]:
                            if period[k] > 0.0 and n_axis[k] >= 3:
                                # The image of the wrapped cell lies one period away.
                                code += (3 ** k) * (1 if jk >= n_axis[k] else -1)
                                jk = jk % n_axis[k]
                            else:
                                ok = False
                        elif d[k] != 0 and n_axis[k] == 1:
                            ok = False
                        j[k] = jk
                    if ok:
                        cells[c, m] = (j[2] * ny + j[1]) * nx + j[0]
                        image[c, m] = code
                        m += 1
        count[c] = m
    return cells, count, image


def image_shifts(period: np.ndarray) -> np.ndarray:
    """The 27 image shifts (27, 3) m indexed as in ``_neighbour_cells``."""
    s = np.array([[(a % 3) - 1, (a // 3) % 3 - 1, a // 9 - 1] for a in range(27)], dtype=np.float64)
    return np.ascontiguousarray(s * np.asarray(period, dtype=np.float64)[:3])


def make_grid(point_sets, cutoff: float, periodic_origin=None, period=None, previous: Grid | None = None) -> Grid:
    """A grid covering all ``point_sets`` ((N, dim) arrays) with cells >= ``cutoff`` (m).

    ``period[k] > 0`` makes axis k periodic over [periodic_origin[k], +period[k]).
    ``previous`` is reused (with its neighbour-cell tables) when the shape agrees.
    """
    if not cutoff > 0:
        raise ValueError(f"cutoff must be > 0, got {cutoff}")
    dim = point_sets[0].shape[1]
    lo = np.full(3, 0.0)
    hi = np.full(3, 0.0)
    lo[:dim], hi[:dim] = np.inf, -np.inf
    total = 0
    for p in point_sets:
        if p.shape[0] == 0:
            continue
        total += p.shape[0]
        a, b = _bounds(p)
        lo[:dim] = np.minimum(lo[:dim], a[:dim])
        hi[:dim] = np.maximum(hi[:dim], b[:dim])
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise FloatingPointError("non-finite particle positions")
    per = np.zeros(3)
    if period is not None:
        per[:dim] = period
    size = np.full(3, float(cutoff))
    counts = np.ones(3, dtype=np.int64)
    for k in range(dim):
        if per[k] > 0:
            if per[k] < 3 * cutoff:
                raise ValueError(f"periodic length {per[k]} m on axis {k} is shorter than 3 cut-offs "
                                 f"({3 * cutoff} m); the minimum image would be ambiguous")
            lo[k] = periodic_origin[k]
            counts[k] = max(int(np.floor(per[k] / cutoff)), 1)
            size[k] = per[k] / counts[k]
        else:
            counts[k] = int(np.floor((hi[k] - lo[k]) / cutoff)) + 1
    ncells = int(np.prod(counts))
    if ncells > MAX_CELLS_PER_POINT * total + 1_000_000:
        raise GridTooLarge(
            f"points spread over {hi[:dim] - lo[:dim]} m need {ncells} cells of {cutoff} m "
            f"for {total} points: particles have flown apart")
    if previous is not None and previous.same_shape(counts, per):
        previous.origin = lo.copy()
        previous.cell_size = size
        return previous
    return Grid(lo, size, counts, per)


@njit(cache=True, parallel=True)
def cell_indices(positions, origin, cell_size, counts):
    """Linear cell index of each point; points outside the grid go to its border cells."""
    n, dim = positions.shape
    out = np.empty(n, dtype=np.int64)
    for i in prange(n):
        c = 0
        stride = 1
        for k in range(dim):
            ik = int(np.floor((positions[i, k] - origin[k]) / cell_size[k]))
            ik = min(max(ik, 0), counts[k] - 1)
            c += ik * stride
            stride *= counts[k]
        out[i] = c
    return out


class CellList:
    """Points of one set on a ``Grid``: ``order``, ``cell_start``, ``cell_of`` (as in ``build_cell_list``)."""

    def __init__(self, positions: np.ndarray, grid: Grid):
        self.grid = grid
        self.cell_of = cell_indices(positions, grid.origin, grid.cell_size, grid.counts)
        self.order, self.cell_start = counting_sort(self.cell_of, grid.ncells)


@njit(cache=True, inline="always", fastmath=True)
def _scan(i, fill, xd, cell_of_d, xs, order_s, cell_start_s, nbr_cells, nbr_count, nbr_image, nbr_shift, r2max,
          exclude_self, pairs, m, limit):
    """Count (fill = False) or write into pairs[m:limit] the sources within sqrt(r2max) of destination i;
    returns m + their number (also those beyond ``limit``, which are counted, not written)."""
    c = cell_of_d[i]
    three = xd.shape[1] == 3
    xi = xd[i, 0]
    yi = xd[i, 1]
    zi = xd[i, 2] if three else 0.0
    for a in range(nbr_count[c]):
        cc = nbr_cells[c, a]
        # the image shift is the same for the whole neighbour cell: hoisted out of the loop
        s = nbr_image[c, a]
        px = xi - nbr_shift[s, 0]
        py = yi - nbr_shift[s, 1]
        pz = zi - nbr_shift[s, 2]
        for k in range(cell_start_s[cc], cell_start_s[cc + 1]):
            j = order_s[k]
            dx = px - xs[j, 0]
            dy = py - xs[j, 1]
            d2 = dx * dx + dy * dy
            if three:
                dz = pz - xs[j, 2]
                d2 += dz * dz
            if d2 < r2max and not (exclude_self and j == i):
                if fill and m < limit:
                    pairs[m] = j
                m += 1
    return m


@njit(cache=True, parallel=True, fastmath=True)
def _count_pairs(xd, cell_of_d, xs, order_s, cell_start_s, nbr_cells, nbr_count, nbr_image, nbr_shift, r2max,
                 exclude_self):
    n = xd.shape[0]
    counts = np.zeros(n, dtype=np.int64)
    dummy = np.zeros(1, dtype=np.int32)
    for i in prange(n):
        counts[i] = _scan(i, False, xd, cell_of_d, xs, order_s, cell_start_s, nbr_cells, nbr_count, nbr_image,
                          nbr_shift, r2max, exclude_self, dummy, 0, 0)
    return counts


@njit(cache=True, parallel=True, fastmath=True)
def _fill_pairs(xd, cell_of_d, xs, order_s, cell_start_s, nbr_cells, nbr_count, nbr_image, nbr_shift, r2max,
                exclude_self, start, pairs):
    for i in prange(xd.shape[0]):
        _scan(i, True, xd, cell_of_d, xs, order_s, cell_start_s, nbr_cells, nbr_count, nbr_image, nbr_shift, r2max,
              exclude_self, pairs, start[i], start[i + 1])


@njit(cache=True, parallel=True, fastmath=True)
def _scan_chunks(xd, cell_of_d, xs, order_s, cell_start_s, nbr_cells, nbr_count, nbr_image, nbr_shift, r2max,
                 exclude_self, chunk_first, chunk_room, buffer, counts):
    """One search of every destination, chunk c (destinations chunk_first[c]:chunk_first[c+1]) writing its
    pairs one after another into buffer[chunk_room[c]:chunk_room[c+1]]; counts[i] = i's neighbours.
    Returns whether every chunk fitted in its room."""
    n_chunks = chunk_first.shape[0] - 1
    fitted = np.ones(n_chunks, dtype=np.bool_)
    for c in prange(n_chunks):
        m = chunk_room[c]
        for i in range(chunk_first[c], chunk_first[c + 1]):
            k = _scan(i, True, xd, cell_of_d, xs, order_s, cell_start_s, nbr_cells, nbr_count, nbr_image, nbr_shift,
                      r2max, exclude_self, buffer, m, chunk_room[c + 1])
            counts[i] = k - m
            m = k
        fitted[c] = m <= chunk_room[c + 1]
    return fitted.all()


@njit(cache=True)
def _compact_chunks(chunk_first, chunk_room, buffer, start):
    """Move each chunk's pairs down to start[chunk_first[c]] in place, chunk after chunk: a chunk's stretch
    begins at or after its place (the room before it holds at least the pairs before it), so a forward
    copy never overwrites pairs still to be moved."""
    for c in range(chunk_first.shape[0] - 1):
        a, b, r = start[chunk_first[c]], start[chunk_first[c + 1]], chunk_room[c]
        if r != a:
            for k in range(b - a):
                buffer[a + k] = buffer[r + k]


class PairList:
    """Neighbours within ``cutoff`` of each destination point among the source points (CSR).

    The neighbours of destination i are ``pairs[start[i]:start[i+1]]`` (indices
    into the source set).  Built race-free in parallel: given ``previous_start`` (the
    offsets of the last list of the same points, whose pairs the caller has let go:
    they would double the peak memory), in one search into per-chunk room sized from
    it, compacted in place (111 against 169 ms for 5.2e6 pairs, 2 threads), else, or when a
    chunk overflows, in two passes (count, fill).  Cost linear in the number of points
    at fixed density.  Pair kernels then visit only true neighbours (about 15 % of the
    27-cell candidates in 3D), however many effects loop over them in a step.
    """

    # Room of a chunk of the one-search build: ROOM x its pairs in the last list, plus SPARE x the
    # mean (points move between chunks as they are re-sorted); destinations per chunk (each chunk
    # is searched by one thread into its own stretch).
    ROOM = 1.2
    SPARE = 0.2
    CHUNK = 2048

    def __init__(self, dest: np.ndarray, dest_cells: CellList, source: np.ndarray, source_cells: CellList,
                 cutoff: float, same_set: bool, previous_start: np.ndarray | None = None):
        g = dest_cells.grid
        args = (dest, dest_cells.cell_of, source, source_cells.order, source_cells.cell_start,
                g.nbr_cells, g.nbr_count, g.nbr_image, g.nbr_shift, cutoff * cutoff, same_set)
        n = dest.shape[0]
        index = np.int32 if source.shape[0] < 2**31 else np.int64
        self.start = np.zeros(n + 1, dtype=np.int64)
        if previous_start is not None and previous_start.shape[0] == n + 1 and n > 0:
            # one search into per-chunk room sized from the last list, then one copy; the
            # count-then-fill build below searches twice (the search is ~90 % of a build)
            first = np.append(np.arange(0, n, self.CHUNK, dtype=np.int64), n)
            last = np.diff(previous_start[first])
            spare = self.SPARE * previous_start[-1] / n * np.diff(first)
            room = np.zeros(first.shape[0], dtype=np.int64)
            np.cumsum(np.ceil(self.ROOM * last + spare).astype(np.int64) + 64, out=room[1:])
            buffer = np.empty(int(room[-1]), dtype=index)
            counts = np.empty(n, dtype=np.int64)
            if _scan_chunks(*args, first, room, buffer, counts):
                np.cumsum(counts, out=self.start[1:])
                _compact_chunks(first, room, buffer, self.start)
                # shrunk where it lies (realloc): the build's peak is the room, not the room and a copy
                buffer.resize(int(self.start[-1]), refcheck=False)
                self.pairs = buffer
                self.searches = 1
                return
            del buffer          # a chunk overflowed (the flow compressed): count, then fill
        counts = _count_pairs(*args)
        np.cumsum(counts, out=self.start[1:])
        self.pairs = np.empty(int(self.start[-1]), dtype=index)
        _fill_pairs(*args, self.start, self.pairs)
        self.searches = 2       # searches of the grid this build took (a diagnostic)

    @property
    def count(self) -> int:
        return int(self.pairs.shape[0])


@njit(cache=True)
def max_displacement(x, xref, period):
    """max_i |x_i - xref_i| (m), minimum image on axes with period[k] > 0 (the Verlet-skin test)."""
    n, dim = x.shape
    best = 0.0
    for i in range(n):
        s = 0.0
        for k in range(dim):
            d = x[i, k] - xref[i, k]
            if period[k] > 0.0:
                d -= period[k] * np.rint(d / period[k])
            s += d * d
        best = max(best, s)
    return np.sqrt(best)


class TransposedPairList:
    """The pair list seen from the source side: for source j, the destinations i that list j.

    Same neighbours as a search from the source points (the cut-off is symmetric),
    for a serial pass over the pairs instead of a second grid search.
    """

    def __init__(self, pl: PairList, n_source: int, n_dest: int):
        self.pairs = np.empty(pl.pairs.shape[0], dtype=np.int32 if n_dest < 2**31 else np.int64)
        self.start = csr_transpose(pl.start, pl.pairs, n_source, self.pairs)

    @property
    def count(self) -> int:
        return int(self.pairs.shape[0])


@njit(cache=True, inline="always")
def _spread3(v):
    # bits b of v (up to 21) moved to bit 3b: the x, y, z interleave of a Morton code
    v &= 0x1FFFFF
    v = (v | (v << 32)) & 0x1F00000000FFFF
    v = (v | (v << 16)) & 0x1F0000FF0000FF
    v = (v | (v << 8)) & 0x100F00F00F00F00F
    v = (v | (v << 4)) & 0x10C30C30C30C30C3
    v = (v | (v << 2)) & 0x1249249249249249
    return v


@njit(cache=True)
def morton_keys(cell_of, counts):
    """Z-order (Morton) key of each point's cell (Morton 1966): cells close in space get close keys.

    Sorting particles by it keeps the neighbours of a cell within a short stretch of memory
    in all three directions; row-major cell order puts the cells above and below a
    whole plane of the grid away (a cache miss per neighbour row at 1e5 particles)."""
    nx, ny = counts[0], counts[1]
    n = cell_of.shape[0]
    keys = np.empty(n, dtype=np.int64)
    for i in range(n):
        c = cell_of[i]
        ix = c % nx
        iy = (c // nx) % ny
        iz = c // (nx * ny)
        keys[i] = _spread3(ix) | (_spread3(iy) << 1) | (_spread3(iz) << 2)
    return keys
