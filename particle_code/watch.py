"""A run watches itself: particles outside the walls, the fluid's density range, non-finite values.

Sampled with the probes (at every probe sample; in a coupled run every coupling
step), measured anew at most every ``RunWatch.EVERY`` = 20 steps and held in between,
into ``timeseries.h5`` under ``watch/`` and summed up in ``summary.json``
(``particle.watch``):

- ``watch/outside_walls/<set>``: fluid particles and grains (their centres) past
  the wall surface.  Against triangle-patch walls (``[[walls]]``, files and the
  FEM interface included) a point is inside when a ray from it straight down
  crosses the containers' walls an odd number of times (``WallParity``): exact for
  a closed container and for an open-top one (a point above the rim still sees the
  floor once); and outside when a ray from it straight up crosses an obstacle's
  (``domain = "outside"``) an odd number of times, which holds also for an
  obstacle open at its base standing on the floor.  Without
  triangle walls, the containers of the particle walls (``containment``) decide, a
  particle counting as outside once past the first row of wall particles (half a
  spacing behind the container's face).
  A case with neither (a periodic box, free particles) is not checked, and says so.
- ``watch/density_ratio_min``, ``watch/density_ratio_max``: rho / rho0 over the fluid.
- ``watch/non_finite``: particles with a non-finite position, velocity or density.

A leak is more than ``[watch] leak_allowed`` particles outside at a sample:
``[watch] leak = "stop"`` (default) ends the run there with the count, the set,
a position and the time; ``"report"`` goes on and the run ends with status
"leaked" (exit code 3), never plain "ok".
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from scene.schema import Choice, Int, Section

from .walls.query.cells import closest_point_on_cell
from .walls.schema import body_regions

SECTIONS = {"watch": Section(doc="what a run checks on itself at every probe sample", fields={
    "leak": Choice(default="stop", choices=("stop", "report"),
                   doc="particles outside the walls end the run (stop) or are reported and the run goes on "
                       "(report: status \"leaked\", exit code 3)"),
    "leak_allowed": Int(default=0, min=0, doc="particles that may be outside the walls before it counts as a "
                                              "leak (a scene that loses a splash on purpose)"),
})}

# The downward ray leaves from the point shifted by this much in the horizontal axes (m), so that
# a lattice point exactly above a mesh edge or vertex is never counted twice or not at all.
RAY_SHIFT = (1.41421356e-9, 1.73205081e-9)


class LeakError(RuntimeError):
    """Particles outside the walls in a run that stops on a leak."""


@njit(cache=True, parallel=True)
def crossings_3d(points, vertices, cells, lo, bin_size, nb, bin_start, bin_cells, shift, up):
    """Per point, the number of triangles a ray from it towards -z (``up``: +z) crosses (points (N, 3) m)."""
    n = points.shape[0]
    out = np.zeros(n, np.int64)
    for i in prange(n):
        px = points[i, 0] + shift[0]
        py = points[i, 1] + shift[1]
        pz = points[i, 2]
        bx = int(math.floor((px - lo[0]) / bin_size))
        by = int(math.floor((py - lo[1]) / bin_size))
        if bx < 0 or by < 0 or bx >= nb[0] or by >= nb[1]:
            continue
        b = bx * nb[1] + by
        count = 0
        for k in range(bin_start[b], bin_start[b + 1]):
            c = bin_cells[k]
            a, bb, cc = cells[c, 0], cells[c, 1], cells[c, 2]
            ax, ay = vertices[a, 0], vertices[a, 1]
            ex0, ey0 = vertices[bb, 0] - ax, vertices[bb, 1] - ay
            ex1, ey1 = vertices[cc, 0] - ax, vertices[cc, 1] - ay
            area = ex0 * ey1 - ey0 * ex1
            if area == 0.0:  # seen edge-on from above: the ray cannot cross it
                continue
            qx, qy = px - ax, py - ay
            v = (qx * ey1 - qy * ex1) / area
            w = (ex0 * qy - ey0 * qx) / area
            if v < 0.0 or w < 0.0 or v + w > 1.0:
                continue
            z = (1.0 - v - w) * vertices[a, 2] + v * vertices[bb, 2] + w * vertices[cc, 2]
            if (z > pz) if up else (z < pz):
                count += 1
        out[i] = count
    return out


@njit(cache=True, parallel=True)
def crossings_2d(points, vertices, cells, shift, up):
    """Per point, the number of segments a ray from it towards -y (``up``: +y) crosses (points (N, 2) m)."""
    n = points.shape[0]
    out = np.zeros(n, np.int64)
    for i in prange(n):
        px = points[i, 0] + shift
        count = 0
        for c in range(cells.shape[0]):
            x0, y0 = vertices[cells[c, 0], 0], vertices[cells[c, 0], 1]
            x1, y1 = vertices[cells[c, 1], 0], vertices[cells[c, 1], 1]
            if (x0 <= px) == (x1 <= px):
                continue
            y = y0 + (px - x0) / (x1 - x0) * (y1 - y0)
            if (y > points[i, 1]) if up else (y < points[i, 1]):
                count += 1
        out[i] = count
    return out


@njit(cache=True)
def _fill_columns(lo, bin_size, nb, tlo, thi, keep, fill, bin_start, bin_cells):
    """Count (``fill`` False: into bin_start[b + 1]) or list (into bin_cells) the cells per column."""
    for c in range(len(keep)):
        if not keep[c]:
            continue
        x0 = int((tlo[c, 0] - lo[0]) / bin_size)
        x1 = int((thi[c, 0] - lo[0]) / bin_size)
        y0 = int((tlo[c, 1] - lo[1]) / bin_size)
        y1 = int((thi[c, 1] - lo[1]) / bin_size)
        for bx in range(x0, x1 + 1):
            for by in range(y0, y1 + 1):
                b = bx * nb[1] + by
                if fill:
                    bin_cells[bin_start[b]] = c
                    bin_start[b] += 1
                else:
                    bin_start[b + 1] += 1


@njit(cache=True)
def _plan_boxes(vertices, cells):
    """Per cell its plan's bounding box (C, 2) and whether it has a plan at all (not vertical)."""
    n = cells.shape[0]
    tlo = np.empty((n, 2))
    thi = np.empty((n, 2))
    keep = np.empty(n, np.bool_)
    for c in range(n):
        a, b, d = cells[c, 0], cells[c, 1], cells[c, 2]
        for k in range(2):
            tlo[c, k] = min(vertices[a, k], vertices[b, k], vertices[d, k])
            thi[c, k] = max(vertices[a, k], vertices[b, k], vertices[d, k])
        keep[c] = ((vertices[b, 0] - vertices[a, 0]) * (vertices[d, 1] - vertices[a, 1])
                   - (vertices[b, 1] - vertices[a, 1]) * (vertices[d, 0] - vertices[a, 0])) != 0.0
    return tlo, thi, keep


def column_bins(vertices: np.ndarray, cells: np.ndarray, max_bins: int = 1 << 20):
    """The triangles listed by the vertical columns (square bins in x, y) their plan overlaps;
    triangles seen edge-on from above are left out.  Bin size: the median plan size of the
    triangles, at least the size that keeps the columns under ``max_bins``."""
    tlo, thi, keep = _plan_boxes(vertices, cells)
    if not keep.any():
        keep[:] = True
    lo = tlo[keep].min(axis=0) - 1e-6
    extent = thi[keep].max(axis=0) + 1e-6 - lo
    size = np.maximum(thi[keep, 0] - tlo[keep, 0], thi[keep, 1] - tlo[keep, 1])
    bin_size = max(float(np.median(size)), math.sqrt(extent[0] * extent[1] / max_bins))
    nb = np.maximum(1, np.ceil(extent / bin_size)).astype(np.int64)
    bin_start = np.zeros(int(nb[0] * nb[1]) + 1, np.int64)
    _fill_columns(lo, bin_size, nb, tlo, thi, keep, False, bin_start, bin_start)
    bin_start = np.cumsum(bin_start)
    bin_cells = np.empty(bin_start[-1], np.int64)
    fill = bin_start[:-1].copy()
    _fill_columns(lo, bin_size, nb, tlo, thi, keep, True, fill, bin_cells)
    return lo, bin_size, nb, bin_start, bin_cells


def odd_crossings(points: np.ndarray, vertices: np.ndarray, cells: np.ndarray, bins=None, up=False) -> np.ndarray:
    """Mask of the points (N, dim) m whose ray down (``up``: up) crosses the cells an odd number of
    times; ``bins``: ``column_bins(vertices, cells)`` (3D), if already made."""
    points = np.ascontiguousarray(points, dtype=np.float64)
    if len(points) == 0 or len(cells) == 0:
        return np.zeros(len(points), bool)
    if points.shape[1] == 2:
        return crossings_2d(points, vertices, cells, RAY_SHIFT[0], up) % 2 == 1
    bins = column_bins(vertices, cells) if bins is None else bins
    return crossings_3d(points, vertices, cells, *bins, np.array(RAY_SHIFT), up) % 2 == 1


class WallParity:
    """Inside and outside of the walls by ray parity, from the wall mesh and which of its regions
    are obstacles (``domain = "outside"``).

    The containers' cells together (a box open at its base and the FEM panel that closes it are
    one container) are crossed by a ray downwards: odd means inside, also above the rim of an
    open top.  The obstacles' cells by a ray upwards: odd means inside the obstacle, also for one
    open at its base that stands on the floor (downwards its top and the floor would cancel).  A
    point is outside the walls when it is outside the containers (if there are any) or inside an
    obstacle.  ``ignored_regions`` take no part (the faces of bodies that hold their own members).
    """

    def __init__(self, mesh, obstacle_regions=(), ignored_regions=()):
        self.vertices = mesh.vertices.copy()
        obstacle = np.isin(mesh.cell_region, np.asarray(obstacle_regions, dtype=np.int64))
        kept = ~np.isin(mesh.cell_region, np.asarray(ignored_regions, dtype=np.int64))
        self.containers, self.obstacles = (
            (cells, column_bins(self.vertices, cells) if mesh.dim == 3 and len(cells) else None)
            for cells in (np.ascontiguousarray(mesh.cells[~obstacle & kept]),
                          np.ascontiguousarray(mesh.cells[obstacle & kept])))

    def outside(self, points: np.ndarray) -> np.ndarray:
        """Mask of the points (N, dim) m outside the walls."""
        out = np.zeros(len(points), bool)
        if len(self.containers[0]):
            out |= ~odd_crossings(points, self.vertices, *self.containers)
        if len(self.obstacles[0]):
            out |= odd_crossings(points, self.vertices, *self.obstacles, up=True)
        return out


@njit(cache=True)
def distance_to_walls(points, vertices, cells):
    """Per point its distance to the nearest wall cell (m), by visiting every cell: for a few points."""
    dim = points.shape[1]
    out = np.full(points.shape[0], np.inf)
    for i in range(points.shape[0]):
        pz = points[i, 2] if dim == 3 else 0.0
        for c in range(cells.shape[0]):
            q = closest_point_on_cell(points[i, 0], points[i, 1], pz, c, vertices, cells, dim)
            d = (q[0] - points[i, 0]) ** 2 + (q[1] - points[i, 1]) ** 2 + (q[2] - pz) ** 2
            out[i] = min(out[i], math.sqrt(d))
    return out


def obstacle_regions(case: dict) -> list[int]:
    """The [[walls]] entries (= wall mesh regions) that the particles are outside of."""
    return [i for i, w in enumerate(case.get("walls") or []) if w.get("domain", "inside") == "outside"]


class RunWatch:
    """What the run checks on itself at every sample; ``report()`` is the summary's ``watch``."""

    SETS = ("fluid", "grains")
    # A measurement costs 3-25 % of a step (bench_watch.py); where probes sample every step it is
    # made every EVERY steps and held between (a leak is seen at most EVERY steps late).
    EVERY = 20

    def __init__(self, case: dict, state):
        spec = case.get("watch") or {}  # (a case dict built in code may leave the section out)
        self.leak = spec.get("leak", "stop")
        self.allowed = spec.get("leak_allowed", 0)
        self.dim = case["case"]["dimension"]
        fluid = case.get("fluid")
        self.period = np.zeros(self.dim)
        if fluid is not None and fluid["periodic_length"] is not None:
            self.period = np.asarray(fluid["periodic_length"], float)
        self.kinds = [k for k in self.SETS if state.particle_set(k) is not None]
        self.containers = None
        self.margin = 0.0
        self.obstacles = obstacle_regions(case)
        self.parity = None  # per particle kind, WallParity of the walls where they are now
        if state.walls is not None and len(state.walls.cells):
            self.against = "the wall surface (triangle patches)"
        else:
            from .containment import particle_wall_containers

            self.containers = particle_wall_containers(case)
            self.against = "the particle walls' containers" if self.containers else None
            # a fluid particle between the wall's face and its first row of particles (half a
            # spacing in) is held by it; one past that row has gone through
            self.margin = -0.5 * case["fluid"]["spacing"] if case.get("fluid") else 0.0
        self.rho0 = None if state.fluid_constants is None else state.fluid_constants.rho0
        self.samples = 0
        self.held = None  # (step, values) of the last measurement
        self.outside_max = dict.fromkeys(self.kinds, 0)
        self.outside_last = dict.fromkeys(self.kinds, 0)
        self.first_leak = None
        self.ratio = [math.inf, -math.inf, None, None]  # min, max, t at min, t at max
        self.non_finite_max = 0

    def names(self) -> list[tuple[str, str, str]]:
        out = []
        if self.against is not None:
            out += [(f"watch/outside_walls/{k}", "1", f"{k} particles outside {self.against}") for k in self.kinds]
        if self.rho0 is not None:
            out += [("watch/density_ratio_min", "1", "smallest fluid density over the rest density"),
                    ("watch/density_ratio_max", "1", "largest fluid density over the rest density")]
        out.append(("watch/non_finite", "1", "particles with a non-finite position, velocity or density"))
        return out

    def _outside(self, x: np.ndarray, walls, kind: str) -> np.ndarray:
        from .containment import outside, wrapped

        if walls is None or not len(walls.cells):
            return outside(x, self.containers, self.period, self.margin)
        x = wrapped(x, self.period)
        if self.parity is None or not np.array_equal(self.parity["vertices"], walls.vertices):
            # again when the walls move.  The faces of wetted blocks: the fluid is outside them (an
            # obstacle), the grains hold the blocks' own members inside them (no part)
            bodies = body_regions(walls)
            self.parity = {"vertices": walls.vertices.copy(),
                           "fluid": WallParity(walls, self.obstacles + bodies),
                           "grains": WallParity(walls, self.obstacles, bodies)}
        return self.parity[kind].outside(x)

    def sample(self, state, comm=None, owned=None) -> dict:
        """This sample's values (collective with ``comm``: the ranks' shares added; ``owned(pset)``
        the mask of the rows a rank owns); computed anew once ``EVERY`` steps have passed since
        the last time, else the last values again."""
        if self.held is not None and state.steps - self.held[0] < self.EVERY:
            return self.held[1]
        out = self.measure(state, comm, owned)
        self.held = (state.steps, out)
        return out

    def measure(self, state, comm=None, owned=None) -> dict:
        """Count, record and judge now (``sample`` without the hold)."""
        values, where = {}, {}
        for kind in self.kinds:
            pset = state.particle_set(kind)
            rows = slice(None) if owned is None or kind != "fluid" else owned(pset)
            if self.against is not None:
                x = pset["position"][rows]
                out = self._outside(x, state.walls, kind) & np.isfinite(x).all(axis=1)
                count = int(np.count_nonzero(out))
                where[kind] = x[out][0].tolist() if count else None
                values[kind] = count
        bad = 0
        for pset in state.particle_sets():
            rows = slice(None) if owned is None or pset is not state.fluid else owned(pset)
            mask = np.zeros(len(pset["position"][rows]), bool)
            for name in ("position", "velocity", "density"):
                if name in pset:
                    a = pset[name][rows]
                    mask |= ~np.isfinite(a.reshape(len(mask), -1)).all(axis=1) if len(mask) else mask
            bad += int(np.count_nonzero(mask))
        lo, hi = math.inf, -math.inf
        if self.rho0 is not None and "density" in state.fluid:
            rho = state.fluid["density"][slice(None) if owned is None else owned(state.fluid)]
            rho = rho[np.isfinite(rho)]
            if len(rho):
                lo, hi = float(rho.min()) / self.rho0, float(rho.max()) / self.rho0
        if comm is not None:
            from mpi4py import MPI

            counts = comm.allreduce(np.array([values.get(k, 0) for k in self.kinds] + [bad], np.int64), op=MPI.SUM)
            values = {k: int(c) for k, c in zip(self.kinds, counts) if k in values}
            bad = int(counts[-1])
            lo, hi = comm.allreduce(lo, op=MPI.MIN), comm.allreduce(hi, op=MPI.MAX)
            where = {k: next((w[k] for w in comm.allgather(where) if w.get(k)), None) for k in where}
        return self._record(state.t, state.steps, values, where, bad, lo, hi)

    def _record(self, t, steps, outside, where, bad, lo, hi) -> dict:
        self.samples += 1
        out = {f"watch/outside_walls/{k}": n for k, n in outside.items()}
        for k, n in outside.items():
            self.outside_last[k] = n
            self.outside_max[k] = max(self.outside_max[k], n)
            if n > self.allowed and self.first_leak is None:
                self.first_leak = {"set": k, "count": n, "time_s": t, "step": steps, "position_m": where[k]}
        if self.rho0 is not None:
            out["watch/density_ratio_min"], out["watch/density_ratio_max"] = lo, hi
            if lo < self.ratio[0]:
                self.ratio[0], self.ratio[2] = lo, t
            if hi > self.ratio[1]:
                self.ratio[1], self.ratio[3] = hi, t
        out["watch/non_finite"] = bad
        self.non_finite_max = max(self.non_finite_max, bad)
        if self.leak == "stop" and self.first_leak is not None:
            leak = self.first_leak
            raise LeakError(
                f"{leak['count']} {leak['set']} particles are outside {self.against} at step {leak['step']}, "
                f"t = {t:.6g} s (one at {np.round(leak['position_m'], 6).tolist()} m; [watch] leak_allowed = "
                f"{self.allowed}): the walls do not hold them -- reduce time.cfl, refine the walls or the "
                "spacing, or set [watch] leak = \"report\" to go on")
        return out

    @property
    def leaked(self) -> bool:
        return self.first_leak is not None

    def report(self) -> dict:
        out = {"samples": self.samples, "leak": self.leak, "leak_allowed": self.allowed,
               "non_finite_max": self.non_finite_max}
        if self.against is None:
            out["outside_walls"] = "not checked: the case has no walls whose inside is known"
        else:
            out["outside_walls"] = {"against": self.against, "max": self.outside_max, "last": self.outside_last,
                                    "first_leak": self.first_leak}
        if self.rho0 is not None and self.samples:
            out["density_ratio"] = {"min": self.ratio[0], "time_of_min_s": self.ratio[2],
                                    "max": self.ratio[1], "time_of_max_s": self.ratio[3]}
        return out
