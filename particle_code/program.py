"""The particle program's driver: state, time-step control and the run loop.

``Simulation`` builds the particle sets and walls a case declares, composes the
step from the case's effects (``scene.effects.compose``), allocates exactly the
fields those effects declare, and advances in time.  The driver owns time-step
control: a fixed ``time.dt`` or ``time.cfl`` times the smallest stability limit
the active effects report.  It samples probes, writes snapshots and the summary
fragment; what the physics does is in the effects.
"""
from __future__ import annotations

import math
import time
import traceback
from pathlib import Path

import numpy as np

from scene.case import load_case
from scene.cli import mpi_world
from scene.effects import compose, one_rank_effects
from scene.schema import CaseError
from scene.records import ParticleSnapshots, Progress, TimeSeries, VERSION, h5_datasets, write_fragment

from .fields import ACCUMULATORS
from .probes import probe_classes
from .fluid_solid.wet_blocks import block_surfaces, carve_fluid, check_blocks, wets_blocks
from .fluid_solid.wet_spheres import carve_fluid as carve_around_spheres, check_spheres, wets_spheres
from .watch import RunWatch


# Default of the output methods' ``view``: gather the output state now (a collective).
GATHER = object()


class SimulationFailed(RuntimeError):
    """The run cannot go on (non-finite state, particles escaped, ...); the message says why."""


class ParticleState:
    """Everything the effects read and write: particle sets, walls, time, and the per-run
    context of the effect families.  Every slot is declared here: an effect that attaches
    anything else fails at once (``__slots__``), so what the step shares is all in one place."""

    __slots__ = ("case", "dim", "t", "steps", "fluid", "grains", "boundary", "walls", "interface",
                 "decomposition", "gravity", "fluid_constants", "ground_motion", "tank_rotation", "sph",
                 "wall_sph", "wall_tables", "wall_quadrant_tables", "wall_loads", "overflow", "pressure_solve",
                 "viscous_solve", "solid_sheets", "pass_record")

    def __init__(self, case: dict):
        self.case = case
        self.dim = case["case"]["dimension"]
        self.t = 0.0
        self.steps = 0
        self.fluid = None
        self.grains = None
        self.boundary = None       # the wall particles (particle_walls), a ParticleSet
        self.walls = None
        self.interface = None  # InterfacePatches of a coupled run
        self.decomposition = None  # decomposition.SlabDecomposition when the fluid is split among ranks
        self.gravity = np.zeros(self.dim)
        # the fluid's constants (h, c0, kernel, masses; sph.constants.Fluid), computed once here
        self.fluid_constants = None
        if case.get("fluid") is not None:
            from .sph.constants import fluid_constants

            self.fluid_constants = fluid_constants(case)
        # the frame the particles are solved in, read once: the base's ground acceleration a_g(t)
        # ([effects.base_excitation]) and the tank's turn ([effects.tank_rotation]), each or None;
        # the effects that drive them and the wall terms that feel them share these
        from scene.excitation import ground_motion
        from .frame_rotation import tank_rotation

        self.ground_motion = ground_motion(case)
        self.tank_rotation = tank_rotation(case)
        self.sph = None            # sph.neighbour_search.SPHContext: grid, pair lists, wall particles
        self.wall_sph = None       # sph.wall_sheets context of the wall-weight boundary
        self.wall_tables = None    # sph.wall_tables: the wall-weight tables of this kernel and h/dp
        self.wall_quadrant_tables = None
        self.wall_loads = None     # walls.loads: forces on the wall vertices this step
        self.overflow = None       # sph.overflow.OverflowLedger: the fluid that has left the tank
        self.pressure_solve = None  # sph.linear_solve.SolveRecord of projection's pressure Poisson solves
        self.viscous_solve = None   # sph.linear_solve.SolveRecord of implicit_viscosity's solves
        self.solid_sheets = None    # fluid_solid.wet_spheres.WetSpheres: adds the spheres' surfaces to the sheets
        from .pass_record import PassRecord

        self.pass_record = PassRecord()  # the first pass's choices that an implicit step's repeats replay

    def particle_sets(self) -> list:
        return [s for s in (self.fluid, self.grains) if s is not None]

    def particle_set(self, kind: str):
        return {"fluid": self.fluid, "grains": self.grains}.get(kind)

    def zero_accumulators(self) -> None:
        for pset in self.particle_sets():
            for name in ACCUMULATORS:
                if name in pset:
                    pset[name].fill(0.0)
        if self.interface is not None:
            self.interface.triangle_load.fill(0.0)


class Simulation:
    """One particle-program run of a checked case (a dict from ``scene.case.load_case``).

    With ``comm`` of more than one rank the fluid is split among its ranks
    (``decomposition.SlabDecomposition``); every rank then calls every method
    (most are collective) and the outputs are written by rank 0.
    """

    # Checking every array every step would cost as much as a cheap effect.
    FINITE_CHECK_INTERVAL = 20

    def __init__(self, case: dict, interface=None, comm=None):
        self.case = case
        self.comm = comm
        self.state = state = ParticleState(case)
        state.interface = interface
        split = None
        if comm is not None and comm.size > 1 and (case.get("fluid") is not None or case.get("granular") is not None):
            split = self._slabs(case, comm, state.fluid_constants)
        if case.get("fluid") is not None:
            from .sph.setup import create_fluid

            state.fluid = create_fluid(case, state.fluid_constants, keep=None if split is None else split.owns)
        if case.get("granular") is not None:
            from .dem.setup import create_grains

            state.grains = create_grains(case)
        bodies = ()
        if wets_blocks(case) and state.grains is not None:
            # the blocks displace the fluid they are placed in, and are walls of it
            check_blocks(case, state.grains.bodies)
            bodies = block_surfaces(state.grains.bodies)
            carve_fluid(state.fluid, bodies, case["fluid"]["spacing"])
        if wets_spheres(case) and state.grains is not None:
            check_spheres(case, state.fluid_constants.support)
            carve_around_spheres(state.fluid, state.grains, case["fluid"]["spacing"])
        if case.get("walls") or bodies:
            from .walls.schema import build_walls

            fem_surface = None if interface is None else (interface.reference, interface.triangles)
            state.walls = build_walls(case, fem_surface, bodies)
            if interface is not None:
                interface.attach_walls(state.walls, case)
        self.step = compose(case, "particle")
        if split is not None:
            state.decomposition = split
            state.fluid = split.partition(state.fluid)
        # the effects' fields on this rank's part only (with several ranks)
        for kind, fields in self.step.fields().items():
            pset = state.particle_set(kind)
            if pset is not None:
                pset.allocate(fields)
        self.step.setup(state)
        if state.decomposition is not None:
            state.decomposition.refresh(state.fluid)  # what set-up computed for the ghosts, from their owners
        classes = probe_classes()
        self.probes = [(spec["name"], classes[spec["kind"]](spec, case)) for spec in case["probes"]]
        for _, probe in self.probes:
            if hasattr(probe, "attach"):  # probes that watch the step itself (energy budget)
                probe.attach(self.step, state)
        # probes that report the mean over each probe interval see every step
        self.averaging = [probe for _, probe in self.probes if hasattr(probe, "accumulate")]
        self.watch = RunWatch(case, state)
        self.dt_last = 0.0
        self._check_fixed_time_step()

    @staticmethod
    def _slabs(case: dict, comm, fl):
        """The fluid's split among the ranks of ``comm``, planned from the initial lattice (no rank builds the
        whole fluid); refused for what runs on one rank."""
        from .decomposition import DecompositionError, SlabDecomposition
        from .sph.setup import lattice_chunks

        if case.get("granular") is not None:
            raise DecompositionError("DEM grains run on one rank; run with --particle-ranks 1")
        global_solves = one_rank_effects(case)
        if global_solves:
            raise DecompositionError(f"effects {', '.join(global_solves)} solve one linear system over the whole "
                                     "fluid and run on one rank; run with --particle-ranks 1")
        split = SlabDecomposition(comm, case, fl)
        split.plan(lambda: (pts for _, pts in lattice_chunks(case, fl)))
        return split

    def _check_fixed_time_step(self) -> None:
        """A ``time.dt`` above the stability limit of the set-up state is bad input (exit 2), in a
        run of this program alone and in a coupled one alike."""
        fixed = self.case["time"]["dt"]
        if fixed is None:
            return
        limit = self.stability_limit()
        if fixed > limit * 1.000001:
            worst = min(self.step.limiting(), key=lambda e: e.max_time_step(self.state))
            raise CaseError(self.case.get("_file"), "time.dt",
                            f"{fixed:g} s exceeds the stability limit {limit:g} s of the active effects (set by "
                            f"effect {worst.name}); give at most that, or leave time.dt out to take time.cfl x "
                            "the limit")

    @classmethod
    def from_file(cls, path, overrides=()) -> "Simulation":
        return cls(load_case(path, list(overrides)))

    @property
    def leader(self) -> bool:
        return self.comm is None or self.comm.rank == 0

    # -- time stepping -----------------------------------------------------
    def stability_limit(self) -> float:
        """The smallest raw time-step limit of the active effects over all ranks (s)."""
        limit = self.step.max_time_step(self.state)
        if self.state.decomposition is not None:
            from mpi4py import MPI

            limit = self.comm.allreduce(limit, op=MPI.MIN)
        return limit

    def time_step(self) -> float:
        """Fixed ``time.dt``, or ``time.cfl`` times the smallest stability limit of the effects (s)."""
        fixed = self.case["time"]["dt"]
        limit = self.stability_limit()
        if fixed is not None:
            if fixed > limit * 1.000001:
                raise SimulationFailed(
                    f"time.dt = {fixed:g} s exceeds the stability limit {limit:g} s of the active effects")
            return fixed
        if not math.isfinite(limit):
            raise SimulationFailed("no active effect limits the time step; set time.dt")
        return self.case["time"]["cfl"] * limit

    def substep(self, t_target: float) -> float:
        """The step towards ``t_target`` (s): the remaining interval split into equal steps, none
        longer than ``time.dt`` or ``time.cfl`` x the stability limit (not a full step and a sliver)."""
        remaining = t_target - self.state.t
        fixed = self.case["time"]["dt"]
        dt_max = self.time_step() if fixed is not None else self.case["time"]["cfl"] * self.stability_limit()
        return remaining / max(1, math.ceil(remaining / dt_max * (1 - 1e-9)))

    def advance(self, dt: float | None = None) -> float:
        """One step; returns the step size taken (s)."""
        state = self.state
        dt = self.time_step() if dt is None else dt
        split = state.decomposition
        self.step.advance(state, state.t, dt, split.clear_ghost_rates if split is not None else None)
        if split is not None and split.after_step(state):
            # a new local set: lists that match it now, for what reads them before the next step (probes)
            self.step.run_phases(state, state.t + dt, dt, ("neighbours",))
        for probe in self.averaging:
            probe.accumulate(state, dt)
        state.t += dt
        state.steps += 1
        self.dt_last = dt
        if state.steps % self.FINITE_CHECK_INTERVAL == 0:
            self.check_finite()
        return dt

    def _state_roots(self) -> tuple:
        # the step's call counts and timers are not part of it: a repeated pass costs what it costs
        return (self.state, self.step.effects, self.step.meter, self.probes, self.averaging, self.watch,
                [self.dt_last])

    def _shared(self) -> dict:
        s = self.state
        return {"case": self.case, "fluid_constants": s.fluid_constants, "wall_tables": s.wall_tables,
                "wall_quadrant_tables": s.wall_quadrant_tables, "pass_record": s.pass_record}

    def save_state(self):
        """Save everything a step can change, in memory (``rollback.RollbackPoint``), for
        ``restore_state``: an implicit coupling step runs the same interval again from it."""
        from .rollback import RollbackPoint

        return RollbackPoint(self._state_roots(), shared=tuple(self._shared().values()))

    def state_bytes(self) -> bytes:
        """Everything a step can change, as bytes for a checkpoint file (``load_state_bytes``)."""
        from .rollback import dumps

        return dumps(self._state_roots(), self._shared())

    def load_state_bytes(self, data: bytes) -> None:
        """Continue from ``state_bytes`` of the same case (and rank): this run's state, effects and
        probes are replaced by the saved ones, so the run goes on exactly as the saved one would."""
        from scene.effects import Step

        from .rollback import loads

        state, effects, meter, probes, averaging, watch, dt = loads(data, self._shared(), self.comm)
        old = self.step
        self.step = Step(effects, old.fuse)
        self.step.calls, self.step.wall_time, self.step.meter = old.calls, old.wall_time, meter
        self.state, self.probes, self.averaging, self.watch, self.dt_last = state, probes, averaging, watch, dt[0]

    def begin_pass(self, repeat: bool) -> None:
        """A pass over an implicit coupling step starts, the first or a ``repeat`` (after
        ``restore_state``): the repeats take the first pass's discrete choices (``pass_record``)."""
        from .pass_record import ROWS

        self.state.pass_record.begin(repeat)
        for pset in self.state.particle_sets():
            pset.follow_rows(ROWS)

    def restore_state(self, saved) -> None:
        """Roll back to ``saved`` (from ``save_state``); the same objects hold the saved values."""
        saved.restore()
        self.dt_last = saved.roots[-1][0]

    def check_finite(self) -> None:
        for pset in self.state.particle_sets():
            for name in ("position", "velocity"):
                if name not in pset:
                    continue
                bad = int(np.count_nonzero(~np.isfinite(pset[name]).all(axis=-1)))
                if self.state.decomposition is not None:  # every rank stops, not just the one that sees it
                    bad = self.comm.allreduce(bad)
                if bad:
                    raise SimulationFailed(
                        f"{bad} {pset.kind} particles have non-finite {name} at step {self.state.steps}, "
                        f"t = {self.state.t:.6g} s (unstable: reduce time.cfl or check the case)")
        f = self.state.fluid
        if f is not None and "density" in f:
            rho = f["density"]
            bad = ~(rho > 0.0)  # negative, zero or NaN: no equation of state makes sense of it
            count = int(np.count_nonzero(bad))
            if self.state.decomposition is not None:
                count = self.comm.allreduce(count)
            if count:
                worst = float(rho[bad][0]) if bad.any() else float("nan")
                raise SimulationFailed(
                    f"{count} fluid particles have a density that is not positive (e.g. {worst:g} kg/m^3) at "
                    f"step {self.state.steps}, t = {self.state.t:.6g} s (unstable: reduce time.cfl or check "
                    "the case)")

    def finished(self) -> bool:
        end = self.case["time"]["end"]
        max_steps = self.case["time"]["max_steps"]
        return self.state.t >= end * (1 - 1e-12) or (max_steps is not None and self.state.steps >= max_steps)

    # -- a whole run ---------------------------------------------------------
    def declare_probes(self, series: TimeSeries) -> None:
        """One dataset per probe of the case, with its unit, and the run's watch (``watch``)."""
        for name, unit, doc in self.watch.names():
            series.declare(name, unit, doc)
        for name, probe in self.probes:
            for c in getattr(probe, "components", None) or [None]:
                unit = getattr(probe, "units", {}).get(c, probe.unit)
                series.declare(name if c is None else f"{name}/{c}", unit,
                               getattr(probe, "doc", "") + ("" if c is None else f": {c}"),
                               getattr(probe, "attrs", None))

    def output_state(self):
        """The state to sample and write: on several ranks the whole fluid gathered on rank 0
        (collective; None on the other ranks)."""
        split = self.state.decomposition
        return self.state if split is None else split.gathered_state(self.state)

    def sample_probes(self, view=GATHER) -> dict:
        """Probe values (collective; {} off rank 0).

        On several ranks, probes that are sums over the particles' neighbours
        (``sample_local``) add up the ranks' shares; the others sample the fluid
        gathered on rank 0 (``view``: this step's ``output_state()`` if already
        gathered, None on the other ranks).
        """
        split = self.state.decomposition
        watched = self.watch.sample(self.state, *(() if split is None else (split.comm, split.owned_mask)))
        summed = {}
        if split is not None:
            from mpi4py import MPI

            summed = {name: split.comm.reduce(probe.sample_local(self.state, split), op=MPI.SUM, root=0)
                      for name, probe in self.probes if hasattr(probe, "sample_local")}
        if view is GATHER:
            view = self.output_state()
        if view is None:
            return {}
        out = dict(watched)
        for name, probe in self.probes:
            value = summed[name] if name in summed else probe.sample(view, view.t)
            if isinstance(value, dict):  # a probe of several components: datasets name/component
                out.update({f"{name}/{c}": v for c, v in value.items()})
            else:
                out[name] = value
        return out

    def run(self, out_dir: str | Path | None = None, progress: str = "none", timeseries: TimeSeries | None = None,
            on_step=None, restart: Path | None = None) -> dict:
        """Advance to ``time.end``; write outputs into ``out_dir`` when given; return the summary.

        ``restart``: a results folder whose ``checkpoint/particle.h5`` (``[output]
        checkpoint_interval``) the run continues from, exactly as the run that wrote it went on."""
        case = self.case
        t_end = case["time"]["end"]
        series = timeseries or TimeSeries()
        self.declare_probes(series)
        snap_dt = case["output"]["snapshot_interval"]
        probe_dt = case["output"]["probe_interval"]
        check_dt = case["output"]["checkpoint_interval"]
        next_snap = snap_dt if snap_dt else math.inf
        next_probe = 0.0
        next_check = check_dt if check_dt and out_dir is not None else math.inf
        if restart is not None:
            next_probe, next_snap, next_check = self._restart_from(Path(restart), series)
        state = self.state
        snapshots = None
        last_snap = -1
        if out_dir is not None:
            out_dir = Path(out_dir)
            if self.leader:
                out_dir.mkdir(parents=True, exist_ok=True)
                snapshots = ParticleSnapshots(out_dir, state.dim)
            if restart is None:
                self.write_snapshot(snapshots)
                last_snap = state.steps
        bar = Progress(t_end, progress, label=f"particle {case['case']['name']}")
        start = time.perf_counter()
        try:
            while True:
                if probe_dt is None or state.t >= next_probe * (1 - 1e-12):
                    values = self.sample_probes()
                    if self.leader:
                        series.sample(state.t, values)
                    next_probe = state.t + (probe_dt or 0.0)
                if self.finished():
                    break
                dt = self.time_step()
                if t_end - state.t < dt:
                    dt = t_end - state.t  # land on time.end exactly
                self.advance(dt)
                if on_step is not None:
                    on_step(self)
                if out_dir is not None and state.t >= next_snap * (1 - 1e-12):
                    self.write_snapshot(snapshots)
                    last_snap = state.steps
                    next_snap += snap_dt
                if state.t >= next_check * (1 - 1e-12) and not self.finished():
                    next_check += check_dt
                    self._write_checkpoint(out_dir, series, (next_probe, next_snap, next_check))
                bar.update(state.t, state.steps)
            self.check_finite()
            if out_dir is not None and last_snap != state.steps:
                self.write_snapshot(snapshots)
        finally:
            bar.close()
            self.wall_time = time.perf_counter() - start
            if out_dir is not None and self.leader:
                series.write(out_dir / ".timeseries.particle.h5")
        self.timeseries = series
        return self.summary("ok")

    def _write_checkpoint(self, out_dir: Path, series: TimeSeries, schedule: tuple) -> None:
        """``checkpoint/particle.h5``: every rank's whole state (``state_bytes``), the series so far
        and when the next probe sample, snapshot and checkpoint are due (collective)."""
        import h5py

        blob = self.state_bytes()
        states = self.comm.gather(blob, root=0) if self.comm is not None else [blob]
        if not self.leader:
            return
        folder = out_dir / "checkpoint"
        folder.mkdir(parents=True, exist_ok=True)
        tmp = folder / "particle.h5.tmp"
        with h5py.File(tmp, "w") as f:
            f.attrs.update(t=self.state.t, steps=self.state.steps, next_probe=schedule[0], next_snapshot=schedule[1],
                           next_checkpoint=schedule[2])
            for rank, b in enumerate(states):
                f[f"state/rank{rank}"] = np.frombuffer(b, dtype=np.uint8)
            for name, a in series.arrays().items():
                f[f"series/{name}"] = a
        tmp.replace(folder / "particle.h5")

    def _restart_from(self, restart: Path, series: TimeSeries) -> tuple:
        """Load this rank's state and the series from ``restart/checkpoint/particle.h5``; the schedule."""
        import h5py

        path = restart / "checkpoint" / "particle.h5"
        if not path.is_file():
            raise SimulationFailed(f"--restart {restart}: no checkpoint at {path} "
                                   "(set [output] checkpoint_interval in the run that should write one)")
        size = 1 if self.comm is None else self.comm.size
        rank = 0 if self.comm is None else self.comm.rank
        with h5py.File(path, "r") as f:
            if len(f["state"]) != size:
                raise SimulationFailed(f"--restart {restart}: the checkpoint was written by {len(f['state'])} "
                                       f"particle ranks, this run has {size}")
            self.load_state_bytes(f[f"state/rank{rank}"][()].tobytes())
            series.load_arrays(h5_datasets(f["series"]))
            return float(f.attrs["next_probe"]), float(f.attrs["next_snapshot"]), float(f.attrs["next_checkpoint"])

    def write_snapshot(self, snapshots, view=GATHER) -> None:
        """Append the particle sets to ``snapshots`` (collective unless ``view`` is given; rank 0 writes)."""
        if view is GATHER:
            view = self.output_state()
        if view is not None and snapshots is not None:
            snapshots.write(view.steps, view.t, view.particle_sets())

    def particle_counts(self) -> dict:
        """Particles per set over all ranks (collective)."""
        split = self.state.decomposition
        return {p.kind: split.owned_count(p) if split is not None and p is self.state.fluid else p.count
                for p in self.state.particle_sets()}

    def summary(self, status: str, error: str | None = None) -> dict:
        out = {
            "program": "particle",
            "status": "leaked" if status == "ok" and self.watch.leaked else status,
            "effects": self.step.names,
            "effect_calls": dict(self.step.calls),
            "effect_wall_time_s": {k: round(v, 6) for k, v in self.step.wall_time.items()},
            "steps": self.state.steps,
            "t_end": self.state.t,
            "dt_last": self.dt_last,
            "wall_time_s": round(getattr(self, "wall_time", 0.0), 6),
            # a failed run may have left the other ranks behind: no collective then
            "particles": self.particle_counts() if error is None else {
                p.kind: p.count for p in self.state.particle_sets()},
            "ranks": {"particle": 1 if self.comm is None else self.comm.size},
            "version": VERSION,
        }
        split = self.state.decomposition
        if split is not None:
            out["decomposition"] = {"kind": "slabs", "axis": "xyz"[split.axis], "cuts_m": split.cuts.tolist(),
                                    "partitions": split.partitions, "recuts": split.recuts}
        out["watch"] = self.watch.report()
        if self.state.walls is not None:
            out["particles"]["wall_cells"] = int(len(self.state.walls.cells))
        for slot in ("pressure_solve", "viscous_solve"):
            if getattr(self.state, slot) is not None:
                out[slot] = getattr(self.state, slot).report()
        if self.state.solid_sheets is not None:
            out["wet_spheres"] = self.state.solid_sheets.report()
        if error:
            out["error"] = error
        return out


def run_case(case: dict, out_dir: Path, progress: str, restart=None) -> int:
    """Run a case as the particle program (continued from ``restart``'s checkpoint if given);
    write the summary fragment; return the exit code."""
    comm = mpi_world()
    leader = comm is None or comm.rank == 0
    sim = None
    try:
        from .interface import rigid_structure

        sim = Simulation(case, interface=rigid_structure(case), comm=comm)
        summary = sim.run(out_dir, progress=progress if leader else "none", restart=restart)
        code = 0
    except CaseError:
        raise  # bad input found at set-up: exit 2, nothing written (scene.cli)
    except Exception as err:  # the run contract: a failed run still says why in its summary
        traceback.print_exc()
        summary = sim.summary("failed", f"{type(err).__name__}: {err}") if sim else {
            "program": "particle", "status": "failed", "error": f"{type(err).__name__}: {err}",
            "ranks": {"particle": 1 if comm is None else comm.size}}
        if comm is not None:  # the other ranks may wait in a collective: end the job
            write_fragment(out_dir, "particle", summary)
            comm.Abort(1)
        code = 1
    if leader:
        write_fragment(out_dir, "particle", summary)
    return code
