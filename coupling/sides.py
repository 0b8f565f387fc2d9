"""The two programs' coupled loops, each through its participant (coupling/participant.py).

Coupling step n covers [t_n, t_{n+1}], t_n = n dt_c:

- particle side: advance the particles over the step in sub-steps (walls where
  the structure's motion puts them), summing the impulse of the interface loads;
  write the vertex forces = impulse / elapsed time, so the impulse handed to the
  structure is exact;
- structure side: advance one Newmark step to t_{n+1} under those forces; write
  the vertex displacements and velocities at t_{n+1}.

Sequential-staggered: one pass, the particles use the motion at t_n.  Implicit:
the participant says when to save the state (first pass) and when to restore it
(a repeated pass, with the next iterate of the motion); only the completed
step is sampled, written and checkpointed.

After the last step the particle side sends STOP.  With P particle ranks, each
rank owns a contiguous block of interface triangles; the leader gathers the
per-triangle loads in triangle order, so the forces sent do not depend on P.
An exception on either side writes that side's summary as failed and aborts the
whole job (no hang).

Checkpoints: every ``coupling.checkpoint_interval`` coupling steps both sides
write ``checkpoint/particle.h5`` and ``checkpoint/fem.npz`` at the same step;
``--restart DIR`` continues from them (the handshake checks both sides restart
from the same step) and the continued run equals an uninterrupted one.

Fault drills: the environment variable ``SLAMSIM_INJECT_FAULT=SIDE:KIND:STEP``
(SIDE ``particle`` or ``fem``, KIND ``exception``, ``nan`` or, particle side, ``density``: a
fluid particle's density set negative) makes that side
fail on purpose at that coupling step, so that tests can show every fault ends
the whole job with a clear message.
"""
from __future__ import annotations

import math
import os
import time
import traceback
from pathlib import Path

import h5py
import numpy as np

from scene.schema import CaseError
from scene.records import Heartbeat, ParticleSnapshots, Progress, TimeSeries, VERSION, h5_datasets, write_fragment

from .link import PROTOCOL_VERSION, CouplingError, abort, coupling_hash
from .participant import Participant


def handshake_info(case: dict, restart_step: int) -> dict:
    c = case["coupling"]
    return {"protocol": PROTOCOL_VERSION, "version": VERSION, "case": case["case"]["name"],
            "coupling_hash": coupling_hash(case), "dt": c["dt"], "steps": coupling_steps(case),
            "scheme": c["scheme"], "restart_step": restart_step}


def coupling_steps(case: dict) -> int:
    """Coupling steps of the run: to time.end, at most time.max_steps (a coupled run counts coupling steps)."""
    n = case["time"]["end"] / case["coupling"]["dt"]
    steps = max(1, int(round(n)) if abs(n - round(n)) < 1e-9 * n else int(math.ceil(n)))
    limit = case["time"]["max_steps"]
    return steps if limit is None else min(steps, limit)


def _injected_fault(program: str, step: int, data: np.ndarray, state=None) -> None:
    spec = os.environ.get("SLAMSIM_INJECT_FAULT", "")
    if not spec:
        return
    side, kind, at = spec.split(":")
    if side == program and int(at) == step:
        if kind == "exception":
            raise RuntimeError(f"fault injected on purpose (SLAMSIM_INJECT_FAULT={spec})")
        if kind == "density":  # an impossible value mid-run: the program's own checks must find it
            state.fluid["density"][0] = -state.fluid_constants.rho0
            return
        data[...] = np.nan


def _fail(program: str, out_dir: Path, summary: dict, err: BaseException) -> None:
    message = str(err) if isinstance(err, CouplingError) else f"{program} side: {type(err).__name__}: {err}"
    summary.update(status="failed", error=message)
    write_fragment(out_dir, program, summary)
    # the message before the traceback, in one write: the partner's abort may kill this rank any moment
    abort(message, detail=traceback.format_exc())


def _checkpoint_due(case: dict, step: int) -> bool:
    k = case["coupling"]["checkpoint_interval"]
    return k is not None and (step + 1) % k == 0


def _owned_block(n: int, rank: int, size: int) -> slice:
    """Contiguous block of n items for rank of size (the first n % size ranks get one more)."""
    q, r = divmod(n, size)
    lo = rank * q + min(rank, r)
    return slice(lo, lo + q + (1 if rank < r else 0))


# ----------------------------------------------------------------------------- particle side
def run_particle_side(case: dict, out_dir: Path, progress: str, restart: Path | None = None) -> int:
    from particle_code.interface import InterfacePatches, vertex_forces
    from particle_code.program import Simulation

    out_dir = Path(out_dir)
    summary = {"program": "particle", "status": "failed", "ranks": {"particle": 1}}
    try:
        saved = _read_particle_checkpoint(restart) if restart else None
        first = saved["step"] if saved else 0
        p = Participant("particle", case, first)
        local = p.local
        alive = Heartbeat(out_dir, "particle", local.rank)
        start_motion = np.concatenate([saved["interface"]["displacement"].ravel(),
                                       saved["interface"]["velocity"].ravel()]) if saved else None
        vertices, triangles = p.initialize(handshake_info(case, first), motion=start_motion)
        nv, nt = len(vertices), len(triangles)
        blocks = [_owned_block(nt, r, local.size) for r in range(local.size)]
        patches = InterfacePatches(vertices, triangles, blocks[local.rank])
        sim = Simulation(case, interface=patches, comm=local)
        state = sim.state
        impulse = np.zeros_like(patches.triangle_load)
        wall_impulse = np.zeros((nv, 3))
        gathered = np.zeros((nt, 3, 3)) if p.leader else None
        counts = [3 * 3 * (b.stop - b.start) for b in blocks]
        series = TimeSeries()
        series.declare("interface_force", "N", "total force of the particles on the interface (x, y, z)")
        series.declare("interface_moment", "N m", "total moment about the origin of the interface forces")
        sim.declare_probes(series)
        if saved:
            if len(saved["states"]) != local.size:
                raise CouplingError(f"particle side: the checkpoint in {restart} was written by "
                                    f"{len(saved['states'])} particle ranks, this run has {local.size}")
            sim.load_state_bytes(saved["states"][local.rank])  # everything, contact histories included
            state = sim.state
            patches = state.interface
            series.load_arrays(saved["series"])
        snapshots = ParticleSnapshots(out_dir, state.dim) if p.leader and state.particle_sets() else None
        snap_dt = case["output"]["snapshot_interval"] or math.inf
        next_snap = state.t + snap_dt
        if state.particle_sets():
            sim.write_snapshot(snapshots)
        bar = Progress(case["time"]["end"], progress if p.leader else "none",
                       label=f"particle {case['case']['name']}")
        start = time.perf_counter()
        exchange_time = rollback_time = 0.0
        forces = np.zeros((nv, 3))
        memento = None
        while p.ongoing:
            t0 = time.perf_counter()
            memento = p.keep_state(sim.save_state, sim.restore_state, memento)
            if p.implicit:
                sim.begin_pass(repeat=p.requires_reading_checkpoint)
            rollback_time += time.perf_counter() - t0
            if p.requires_reading_checkpoint:
                patches.move(*p.read_data())  # this iteration's motion of the structure
            t1, step = p.window_end, p.step
            impulse.fill(0.0)
            wall_impulse.fill(0.0)
            elapsed, substeps = 0.0, 0
            while state.t < t1 * (1 - 1e-12):
                dt = sim.advance(sim.substep(t1))
                impulse += patches.triangle_load * dt
                wall = patches.wall_vertex_loads(state)
                if wall is not None:
                    wall_impulse += wall * dt
                elapsed += dt
                substeps += 1
            state.t = t1  # the sub-steps land on t1 up to round-off
            # the mean load over the step carries its impulse; one sub-step is its own mean
            mean = patches.triangle_load if substeps == 1 else impulse / elapsed
            t0 = time.perf_counter()
            local.Gatherv(np.ascontiguousarray(mean), [gathered, counts] if p.leader else None, root=0)
            if p.leader:
                forces = vertex_forces(triangles, gathered, nv)
                if patches.wall_vertices is not None:
                    forces += wall_impulse / elapsed
                _injected_fault("particle", step, forces, state)
            p.write_data(forces)
            p.advance()
            exchange_time += time.perf_counter() - t0
            if not p.window_complete:
                continue
            patches.move(*p.read_data())
            view = sim.output_state()  # collective: gathered once for the probes and the files
            values = sim.sample_probes(view)
            states = local.gather(sim.state_bytes(), root=0) if _checkpoint_due(case, step) else None
            if p.leader:
                series.sample(t1, {"interface_force": forces.sum(axis=0),
                                   "interface_moment": np.cross(patches.vertices, forces).sum(axis=0), **values})
                if states is not None:
                    _write_particle_checkpoint(out_dir, step + 1, view, series, states)
            if state.particle_sets() and (t1 >= next_snap * (1 - 1e-12) or step == p.steps - 1):
                sim.write_snapshot(snapshots, view)
                next_snap += snap_dt
            alive.beat(step + 1, t1)
            bar.update(t1, step + 1)
        bar.close()
        sim.wall_time = time.perf_counter() - start
        summary = sim.summary("ok")  # collective (particle counts)
        if not p.leader:
            return 0
        series.write(out_dir / ".timeseries.particle.h5")
        summary["ranks"] = {"particle": local.size}
        summary["coupling"] = {"steps": p.steps, "first_step": first, "dt": p.dt, "interface_vertices": nv,
                               "interface_triangles": nt, "exchange_wall_time_s": round(exchange_time, 6),
                               "rollback_wall_time_s": round(rollback_time, 6), **p.report()}
        write_fragment(out_dir, "particle", summary)
        return 0
    except CaseError:
        raise  # bad input found at set-up: the job ends with exit 2 (scene.cli)
    except BaseException as err:  # noqa: BLE001 - every fault must end the whole job
        _fail("particle", out_dir, summary, err)
        return 1


def _write_particle_checkpoint(out_dir: Path, step: int, state, series: TimeSeries, states: list) -> None:
    """``sets/``: the particle arrays (to look at); ``state/rank<r>``: each rank's whole state
    (``Simulation.state_bytes``: what the restart continues from, exactly)."""
    folder = out_dir / "checkpoint"
    folder.mkdir(parents=True, exist_ok=True)
    tmp = folder / "particle.h5.tmp"
    with h5py.File(tmp, "w") as f:
        f.attrs.update(step=step, t=state.t, steps=state.steps)
        for pset in state.particle_sets():
            for name, a in pset.arrays.items():
                f[f"sets/{pset.kind}/{name}"] = a
        for rank, blob in enumerate(states):
            f[f"state/rank{rank}"] = np.frombuffer(blob, dtype=np.uint8)
        f["interface/displacement"] = state.interface.displacement
        f["interface/velocity"] = state.interface.velocity
        for name, a in series.arrays().items():
            f[f"series/{name}"] = a
    os.replace(tmp, folder / "particle.h5")


def _read_particle_checkpoint(restart: Path) -> dict:
    path = Path(restart) / "checkpoint" / "particle.h5"
    if not path.is_file():
        raise CouplingError(f"particle side: no checkpoint at {path}")
    with h5py.File(path, "r") as f:
        if "state" not in f:
            raise CouplingError(f"particle side: {path} holds no particle state (written by an older version); "
                                "start the run anew")
        return {"step": int(f.attrs["step"]), "t": float(f.attrs["t"]),
                "states": [f[f"state/rank{r}"][()].tobytes() for r in range(len(f["state"]))],
                "interface": {n: f[f"interface/{n}"][()] for n in f["interface"]},
                "series": h5_datasets(f["series"])}


# ----------------------------------------------------------------------------- structure side
def run_structure_side(case: dict, out_dir: Path, progress: str, restart: Path | None = None) -> int:
    from fem_code.model import StructuralModel, StructuralSolver
    from fem_code.records import StructureRecords

    from .stability import EnergyGuard

    out_dir = Path(out_dir)
    summary = {"program": "fem", "status": "failed", "ranks": {"fem": 1}}
    try:
        start = time.perf_counter()
        model = StructuralModel(case)
        if model.interface is None:
            raise CouplingError("fem side: [structure.interface] names no region, nothing to couple")
        dt_c = case["coupling"]["dt"]
        solver = StructuralSolver(model, dt_c)
        solver.init(0.0)
        saved = None
        if restart:
            path = Path(restart) / "checkpoint" / "fem.npz"
            if not path.is_file():
                raise CouplingError(f"fem side: no checkpoint at {path}")
            saved = dict(np.load(path))
            solver.restore({k: saved[k] for k in StructuralSolver.SAVED})
        first = int(saved["step"]) if saved else 0
        setup_time = time.perf_counter() - start
        p = Participant("fem", case, first)
        if p.local.size > 1:
            raise CouplingError("fem side: the structure program runs on one rank; use --fem-ranks 1")
        alive = Heartbeat(out_dir, "fem", 0)
        if saved:
            p.acceleration_load({k[6:]: v for k, v in saved.items() if k.startswith("accel_")})
        nv = model.interface.nvertices
        start_motion = _motion(solver) if saved else None
        p.initialize(handshake_info(case, first), model.interface.vertices, model.interface.triangles, start_motion)
        series = TimeSeries()
        records = StructureRecords(model, case)
        records.declare(series)
        if p.implicit:
            series.declare("coupling/iterations", "", "passes over the coupling step until it converged")
            series.declare("coupling/displacement_residual", "",
                           "relative change of the interface displacement in the last iteration")
            series.declare("coupling/force_residual", "",
                           "relative change of the interface force in the last iteration")
        if saved:
            series.load_arrays({k[7:]: v for k, v in saved.items() if k.startswith("series_")})
        bar = Progress(case["time"]["end"], progress, label=f"fem {case['case']['name']}")
        guard = EnergyGuard(case)  # ends an unstable staggered run (interface energy growing)
        summary["stability"] = guard.report
        solve_time = exchange_time = rollback_time = 0.0
        start_state = None
        while p.ongoing:
            t0 = time.perf_counter()
            start_state = p.keep_state(solver.save, solver.restore, start_state)
            rollback_time += time.perf_counter() - t0
            step, t1 = p.step, p.window_end
            F = p.read_data().copy()  # advance() receives the next step's forces into the buffer
            t2 = time.perf_counter()
            solver.step(F)  # one dt_c: the effective matrix stays factorised
            t3 = time.perf_counter()
            motion = _motion(solver)
            _injected_fault("fem", step, motion)
            p.write_data(motion)
            p.advance()
            exchange_time += time.perf_counter() - t3
            solve_time += t3 - t2
            if not p.window_complete:
                continue
            energy = solver.energy()
            guard.check(step, t1, F, solver.interface_displacements(), energy["kinetic"] + energy["strain"])
            values = records.sample(solver, F, energy, t1)
            if p.implicit:
                values.update({f"coupling/{k}": v for k, v in p.last_step().items()})
            series.sample(t1, values)
            if _checkpoint_due(case, step):
                _write_fem_checkpoint(out_dir, step + 1, solver, series, p.acceleration_state())
            alive.beat(step + 1, t1)
            bar.update(t1, step + 1)
        bar.close()
        series.write(out_dir / ".timeseries.fem.h5")
        np.save(out_dir / "structure_displacement.npy", solver.u)
        if model.spec["snapshots"]:
            from fem_code.output import write_fields

            write_fields(out_dir / "structure" / "final.vtu", model, solver.u, solver.v)
        summary["design"] = records.design(series)
        summary["coupling"] = p.report()
        summary.update(status="ok", effects=[], steps=p.steps, t_end=p.steps * dt_c,
                       wall_time_s=round(time.perf_counter() - start, 6),
                       particles={}, ranks={"fem": 1}, version=VERSION,
                       structure={"dof": int(model.ndof), "setup_wall_time_s": round(setup_time, 6),
                                  "solve_wall_time_s": round(solve_time, 6),
                                  "exchange_wall_time_s": round(exchange_time, 6),
                                  "rollback_wall_time_s": round(rollback_time, 6),
                                  "factorisations": solver.integrator.factorisations})
        write_fragment(out_dir, "fem", summary)
        return 0
    except BaseException as err:  # noqa: BLE001
        _fail("fem", out_dir, summary, err)
        return 1


def _motion(solver) -> np.ndarray:
    """The interface motion the structure sends: vertex displacements then velocities (6 V)."""
    return np.concatenate([solver.interface_displacements().ravel(), solver.interface_velocities().ravel()])


def _write_fem_checkpoint(out_dir: Path, step: int, solver, series: TimeSeries, acceleration: dict) -> None:
    folder = out_dir / "checkpoint"
    folder.mkdir(parents=True, exist_ok=True)
    data = {"step": step, **solver.save(), **{f"accel_{k}": v for k, v in acceleration.items()},
            **{f"series_{k}": v for k, v in series.arrays().items()}}
    tmp = folder / "fem.tmp.npz"
    np.savez(tmp, **data)
    os.replace(tmp, folder / "fem.npz")
