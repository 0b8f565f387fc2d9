"""The fluid split among several MPI ranks: slabs along one axis, with ghost layers.

Rank r owns the fluid particles whose coordinate along the slab axis lies in
[cut_{r-1}, cut_r) at the last partition (cuts at the quantiles of the initial
positions, so every rank starts with the same number).  Set-up: every rank streams
the initial lattice a layer at a time (``sph.setup.region_chunks``), once for the
slab axis and the cuts (``plan``, the same on every rank, no messages) and once to
keep its own slab (``sph.setup.create_fluid`` with ``keep=owns``); no rank holds
the whole fluid.  It also holds, as
*ghosts*, copies of the other ranks' particles within a width W of its slab.
Every effect runs unchanged on the local set (owned + ghosts); only the owned
particles' rates are right, and only they count:

- after every step each owner sends its ghosts' new state to the ranks that hold
  them (``refresh``), so the next step's rates of owned particles see exact
  neighbour data;
- when any particle has moved more than half the Verlet skin since the last
  partition, particles change owner by position and the ghost layers are chosen
  anew (``repartition``); the neighbour lists are then rebuilt;
- ghosts' rates are zeroed before the integration (so they do not enter the
  acceleration time-step limit), ghosts' wall reactions are not scattered
  (``owned_only``), and the wall loads are summed over the ranks after the step;
- output (probes, snapshots, checkpoints) works on the owned particles gathered
  on the leader, in particle-id order (``gathered_state``).

Why W is what it is: a neighbour j of an owned particle i was, at the last
partition, within support + skin (the pair-list cutoff) of i.  The pressure of
j uses j's density rate of this step (Tait on rho + dt drho), which needs j's
own neighbours: one more support.  Fixed wall particles extrapolate their
pressure from the fluid around them: one more again.  So
W = cutoff + support (+ support with particle walls), and the owned rates are
those of the one-rank run up to the order of summation (round-off).

Load balance: at each repartition the ranks compare their owned counts; when the
largest exceeds the mean by more than ``REBALANCE`` (10 %), the cuts move to the
quantiles of the owned positions (from a histogram summed over the ranks, not a
gather of the positions) and the particles go to the ranks of their new slabs.

Exchange: ghosts and migrating particles travel as one packed float64 buffer per
destination (``RowPacker``: field after field, integer ids exact below 2^53),
counts by ``Alltoall`` and the rows by one ``Alltoallv``, not as pickled dicts of
arrays.  DEM grains are not split (one rank).
"""
from __future__ import annotations

import copy
from collections.abc import Callable, Iterable

import numpy as np

from .fields import ACCUMULATORS, ParticleSet
from .neighbours import max_displacement

REBALANCE = 0.10           # re-cut the slabs when the largest owned count exceeds the mean by this
CUT_BINS = 4096            # histogram bins along the slab axis that the re-cut reads the quantiles from

# Fields the decomposition adds to the fluid set (permuted with it by the neighbour sort).
PARTICLE_ID = "particle_id"        # global index of the particle, fixed for the run
GHOST = "ghost"                    # 1 for a copy of another rank's particle
PARTITION_POSITION = "partition_position"  # m, position at the last partition
OWN_FIELDS = (PARTICLE_ID, GHOST, PARTITION_POSITION)


class RowPacker:
    """Rows of named per-particle fields packed into one float64 buffer and back: field after field, so that a
    float64 field comes out of the received buffer as a view (no copy)."""

    def __init__(self, like: ParticleSet, names: list[str]):
        self.fields = [(n, like[n].dtype, like[n].shape[1:], int(np.prod(like[n].shape[1:], dtype=np.int64)))
                       for n in names]
        self.width = sum(w for *_, w in self.fields)

    def count(self, rows: dict) -> int:
        return len(rows[self.fields[0][0]])

    def pack(self, rows: dict) -> np.ndarray:
        return np.concatenate([rows[name].ravel() for name, *_ in self.fields])

    def unpack(self, packed: np.ndarray, count: int) -> dict:
        out, at = {}, 0
        for name, dtype, tail, w in self.fields:
            out[name] = packed[at:at + count * w].reshape((count,) + tail).astype(dtype, copy=False)
            at += count * w
        return out


def exchange_rows(comm, packer: RowPacker, outgoing: list) -> list:
    """Send ``outgoing[s]`` (a dict of rows, or None) to every rank s; returns what each rank sent here (None
    for nothing).  One Alltoall of the row counts and one Alltoallv of the packed rows."""
    from mpi4py import MPI

    send_counts = np.array([0 if d is None else packer.count(d) for d in outgoing], dtype=np.int64)
    recv_counts = np.empty(comm.size, dtype=np.int64)
    comm.Alltoall(send_counts, recv_counts)
    send = np.concatenate([packer.pack(d) for d in outgoing if d is not None] or [np.empty(0)])
    recv = np.empty(int(recv_counts.sum()) * packer.width)
    w = packer.width
    displs = lambda counts: np.concatenate([[0], np.cumsum(counts)[:-1]]) * w   # noqa: E731
    comm.Alltoallv([send, send_counts * w, displs(send_counts), MPI.DOUBLE],
                   [recv, recv_counts * w, displs(recv_counts), MPI.DOUBLE])
    out, at = [], 0
    for c in recv_counts:
        out.append(packer.unpack(recv[at:at + c * w], int(c)) if c else None)
        at += c * w
    return out


class DecompositionError(ValueError):
    """The case cannot be split among ranks (the message says why)."""


class SlabDecomposition:
    """The split of the fluid among the ranks of ``comm`` (see the module doc); ``width`` (m) of the ghost layers."""

    def __init__(self, comm, case: dict, fl):
        self.comm = comm
        self.rank, self.size = comm.rank, comm.size
        self.period = np.ascontiguousarray(fl.period)
        skin = fl.skin
        self.skin = fl.support * skin
        layers = 2 if "particle_walls" in case["effects"] else 1
        self.width = fl.support * (1.0 + skin) + layers * fl.support
        self.axis = None
        self.cuts = None
        self.partitions = 0
        self.recuts = 0
        self._ids_key = None
        self.send_ids: list[np.ndarray] = []
        self.recv_ids: list[np.ndarray] = []

    # -- set-up ------------------------------------------------------------
    def plan(self, points: Callable[[], Iterable[np.ndarray]]) -> None:
        """Choose the slab axis (the non-periodic one along which the fluid is longest) and the cuts (quantiles
        of the coordinates along it) from the initial positions (m), which ``points()`` yields a chunk at a time
        (called twice)."""
        lo, hi, count = None, None, 0
        for x in points():
            if len(x):
                lo = x.min(axis=0) if lo is None else np.minimum(lo, x.min(axis=0))
                hi = x.max(axis=0) if hi is None else np.maximum(hi, x.max(axis=0))
                count += len(x)
        free = [k for k in range(len(self.period)) if self.period[k] == 0.0]
        if not free:
            raise DecompositionError("every axis is periodic; the slab decomposition needs one that is not")
        if count < self.size:
            raise DecompositionError(f"{count} fluid particles are too few for {self.size} slabs")
        self.axis = max(free, key=lambda k: hi[k] - lo[k])
        span = (lo[self.axis], hi[self.axis])
        hist = np.zeros(CUT_BINS)
        for x in points():
            hist += np.histogram(x[:, self.axis], bins=CUT_BINS, range=span)[0]
        self.cuts = quantile_cuts(hist, *span, self.size)
        if np.any(np.diff(self.cuts) <= 0.0):
            raise DecompositionError(f"{count} fluid particles are too few for {self.size} slabs")

    def owns(self, x: np.ndarray) -> np.ndarray:
        """Which of the positions x (m) lie in this rank's slab."""
        return self.owner(x) == self.rank

    def partition(self, owned: ParticleSet) -> ParticleSet:
        """This rank's local set: its ``owned`` particles (``PARTICLE_ID`` set: their index in the whole fluid)
        and, as ghosts, the other ranks' particles near its slab (collective)."""
        owned.add(GHOST, 1, dtype=np.int8)
        owned.add(PARTITION_POSITION, "dim")
        return self._with_ghosts(owned, [dict(owned.arrays)])

    def owner(self, x: np.ndarray) -> np.ndarray:
        return self.owner_of(x[:, self.axis])

    def owner_of(self, coordinate: np.ndarray) -> np.ndarray:
        """The rank whose slab holds each coordinate along the slab axis (m)."""
        return np.searchsorted(self.cuts, coordinate, side="right")

    def _slab(self, rank: int) -> tuple[float, float]:
        lo = self.cuts[rank - 1] if rank > 0 else -np.inf
        hi = self.cuts[rank] if rank < self.size - 1 else np.inf
        return lo, hi

    def _near(self, x: np.ndarray, rank: int) -> np.ndarray:
        lo, hi = self._slab(rank)
        c = x[:, self.axis]
        return (c >= lo - self.width) & (c < hi + self.width)

    def _assemble(self, like: ParticleSet, owned: list[dict], ghosts: list[dict]) -> ParticleSet:
        parts = owned + ghosts
        names = list(like.arrays)
        count = sum(len(p[PARTICLE_ID]) for p in parts)
        out = ParticleSet(like.kind, count, like.dim)
        for name in names:
            a = np.concatenate([p[name] for p in parts]) if parts else like[name][:0]
            out.set(name, a, like.units.get(name, ""))
        n_owned = sum(len(p[PARTICLE_ID]) for p in owned)
        out[GHOST][:n_owned] = 0
        out[GHOST][n_owned:] = 1
        out[PARTITION_POSITION][...] = out["position"]
        return out

    # -- every step ---------------------------------------------------------
    def clear_ghost_rates(self, state) -> None:
        """Ghosts' rates miss neighbours at the layer's outer edge; they must not set the time step."""
        f = state.fluid
        ghost = f[GHOST] == 1
        for name in ACCUMULATORS:
            if name in f:
                f[name][ghost] = 0.0

    def owned_mask(self, fluid: ParticleSet) -> np.ndarray:
        """The rows of ``fluid`` this rank owns (not its ghosts)."""
        return fluid[GHOST] == 0

    def owned_only(self, fluid: ParticleSet, per_particle: np.ndarray) -> np.ndarray:
        """``per_particle`` with the ghosts' rows zeroed (a copy)."""
        out = per_particle.copy()
        out[fluid[GHOST] == 1] = 0.0
        return out

    def after_step(self, state) -> bool:
        """Sum the wall loads over the ranks; refresh the ghosts or repartition. True after a repartition."""
        from mpi4py import MPI

        loads = getattr(state, "wall_loads", None)
        if loads is not None and loads.step == state.steps:  # this step's loads (called before steps += 1)
            self.comm.Allreduce(MPI.IN_PLACE, loads.force, op=MPI.SUM)
        f = state.fluid
        moved = max_displacement(f["position"], f[PARTITION_POSITION], self.period) if f.count else 0.0
        if 2.0 * self.comm.allreduce(moved, op=MPI.MAX) > self.skin:
            state.fluid = self.repartition(f)
            ctx = getattr(state, "sph", None)
            if ctx is not None:
                ctx.ff = None  # a new local set: the neighbour lists are rebuilt next step
            return True
        self.refresh(f)
        return False

    def _index_of(self, fluid: ParticleSet):
        """Local row of each particle id present (recomputed after the neighbour sort permutes the set)."""
        ids = fluid[PARTICLE_ID]
        if self._ids_key is not ids:
            order = np.argsort(ids)
            self._sorted = (ids[order], order)
            self._ids_key = ids
        keys, order = self._sorted
        return lambda wanted: order[np.searchsorted(keys, wanted)]

    def refresh(self, fluid: ParticleSet) -> None:
        """Copy the owners' state of every ghost into it."""
        index = self._index_of(fluid)
        names = [n for n in fluid.arrays if n not in ACCUMULATORS and n not in OWN_FIELDS]
        outgoing = [{n: fluid[n][index(ids)] for n in names} if len(ids) else None for ids in self.send_ids]
        incoming = exchange_rows(self.comm, RowPacker(fluid, names), outgoing)
        for s, data in enumerate(incoming):
            if data is None:
                continue
            rows = index(self.recv_ids[s])
            for n in names:
                fluid[n][rows] = data[n]

    def repartition(self, fluid: ParticleSet) -> ParticleSet:
        """Owned particles change owner by position (the cuts moved first if the load is out of balance), then
        new ghost layers; returns the new local set."""
        owned = fluid[GHOST] == 0
        self.rebalance(fluid["position"][owned, self.axis])
        owner = self.owner(fluid["position"])
        outgoing = [None if s == self.rank else _rows(fluid, owned & (owner == s)) for s in range(self.size)]
        arrived = [d for d in exchange_rows(self.comm, RowPacker(fluid, list(fluid.arrays)), outgoing)
                   if d is not None]
        return self._with_ghosts(fluid, [_rows(fluid, owned & (owner == self.rank))] + arrived)

    def imbalance(self, counts: np.ndarray) -> float:
        """max / mean - 1 of the ranks' owned counts."""
        return float(counts.max() / max(counts.mean(), 1.0) - 1.0)

    def rebalance(self, owned_coordinate: np.ndarray) -> None:
        """Move the cuts to the quantiles of the owned particles' coordinates along the slab axis when the owned
        counts are more than REBALANCE out of balance (by the owners after the move; collective)."""
        from mpi4py import MPI

        counts = np.bincount(self.owner_of(owned_coordinate), minlength=self.size).astype(np.float64)
        self.comm.Allreduce(MPI.IN_PLACE, counts, op=MPI.SUM)
        if self.imbalance(counts) <= REBALANCE:
            return
        lo = self.comm.allreduce(float(owned_coordinate.min()) if owned_coordinate.size else np.inf, op=MPI.MIN)
        hi = self.comm.allreduce(float(owned_coordinate.max()) if owned_coordinate.size else -np.inf, op=MPI.MAX)
        hist = np.histogram(owned_coordinate, bins=CUT_BINS, range=(lo, hi))[0].astype(np.float64)
        self.comm.Allreduce(MPI.IN_PLACE, hist, op=MPI.SUM)
        cuts = quantile_cuts(hist, lo, hi, self.size)
        if np.all(np.diff(cuts) > 0.0):
            self.cuts = cuts
            self.recuts += 1

    def _with_ghosts(self, like: ParticleSet, owned: list[dict]) -> ParticleSet:
        """The local set: these owned particles and, as ghosts, the others' owned particles near this slab."""
        mine = {n: np.concatenate([p[n] for p in owned]) for n in like.arrays}
        outgoing, self.send_ids = [], []
        for s in range(self.size):
            near = np.zeros(0, bool) if s == self.rank else self._near(mine["position"], s)
            outgoing.append({n: a[near] for n, a in mine.items()} if near.any() else None)
            self.send_ids.append(mine[PARTICLE_ID][near])
        incoming = exchange_rows(self.comm, RowPacker(like, list(like.arrays)), outgoing)
        ghosts = [d for d in incoming if d is not None]
        self.recv_ids = [d[PARTICLE_ID] if d is not None else np.zeros(0, np.int64) for d in incoming]
        self._ids_key = None
        self.partitions += 1
        return self._assemble(like, [mine], ghosts)

    # -- output --------------------------------------------------------------
    def owned_count(self, fluid: ParticleSet) -> int:
        return int(self.comm.allreduce(int(np.count_nonzero(fluid[GHOST] == 0))))

    def gathered_fluid(self, fluid: ParticleSet) -> ParticleSet | None:
        """The owned particles of all ranks on the leader, in particle-id order (collective)."""
        mine = _rows(fluid, fluid[GHOST] == 0)
        parts = self.comm.gather(mine, root=0)
        if self.rank != 0:
            return None
        ids = np.concatenate([p[PARTICLE_ID] for p in parts])
        order = np.argsort(ids)
        names = [n for n in fluid.arrays if n not in OWN_FIELDS]
        out = ParticleSet(fluid.kind, len(ids), fluid.dim)
        for n in names:
            out.set(n, np.concatenate([p[n] for p in parts])[order], fluid.units.get(n, ""))
        return out

    def gathered_state(self, state):
        """A view of ``state`` with the whole fluid on the leader, None elsewhere (collective)."""
        full = self.gathered_fluid(state.fluid)
        if full is None:
            return None
        view = copy.copy(state)
        view.fluid = full
        view.sph = None  # the neighbour lists are this rank's, not the gathered set's
        return view


def quantile_cuts(hist: np.ndarray, lo: float, hi: float, size: int) -> np.ndarray:
    """The size - 1 cuts (m) that split the counts ``hist`` of CUT_BINS equal bins over [lo, hi] into equal
    parts (linear within a bin)."""
    cumulative = np.concatenate([[0.0], np.cumsum(hist)]) / hist.sum()
    return np.interp(np.arange(1, size) / size, cumulative, np.linspace(lo, hi, len(hist) + 1))


def _rows(pset: ParticleSet, mask: np.ndarray) -> dict:
    return {n: a[mask] for n, a in pset.arrays.items()}
