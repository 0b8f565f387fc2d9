"""The two sides of the sequential-staggered coupling loop.

Coupling step n covers [t_n, t_{n+1}], t_n = n dt_c:

- particle side: advance the particles over the step in sub-steps (walls where
  the structure last put them), summing the impulse of the interface loads; send
  FORCES(n) = impulse / elapsed time, so the impulse handed to the structure is
  exact;
- structure side: advance one Newmark step to t_{n+1} under those forces; send
  MOTION(n) = vertex displacements and velocities at t_{n+1};
- particle side: move the patches; next step.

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
(SIDE ``particle`` or ``fem``, KIND ``exception`` or ``nan``) makes that side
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

from scene.records import ParticleSnapshots, Progress, TimeSeries, VERSION, write_fragment

from .link import FORCES, MOTION, PROTOCOL_VERSION, STOP, CouplingError, abort, connect, coupling_hash


def handshake_info(case: dict, restart_step: int) -> dict:
    c = case["coupling"]
    return {"protocol": PROTOCOL_VERSION, "version": VERSION, "case": case["case"]["name"],
            "coupling_hash": coupling_hash(case), "dt": c["dt"], "steps": coupling_steps(case),
            "scheme": c["scheme"], "restart_step": restart_step}


def coupling_steps(case: dict) -> int:
    n = case["time"]["end"] / case["coupling"]["dt"]
    return max(1, int(round(n)) if abs(n - round(n)) < 1e-9 * n else int(math.ceil(n)))


def _injected_fault(program: str, step: int, data: np.ndarray) -> None:
    spec = os.environ.get("SLAMSIM_INJECT_FAULT", "")
    if not spec:
        return
    side, kind, at = spec.split(":")
    if side == program and int(at) == step:
        if kind == "exception":
            raise RuntimeError(f"fault injected on purpose (SLAMSIM_INJECT_FAULT={spec})")
        data[...] = np.nan


def _fail(program: str, out_dir: Path, summary: dict, err: BaseException) -> None:
    message = str(err) if isinstance(err, CouplingError) else f"{program} side: {type(err).__name__}: {err}"
    summary.update(status="failed", error=message)
    write_fragment(out_dir, program, summary)
    traceback.print_exc()
    abort(message)


def _first_timeout(case: dict, step: int, first: int) -> float | None:
    """The watchdog limit of a step's receive: longer for the first, which holds the partner's set-up."""
    return case["coupling"]["startup_timeout"] if step == first else None


def _checkpoint_due(case: dict, step: int) -> bool:
    k = case["coupling"]["checkpoint_interval"]
    return k is not None and (step + 1) % k == 0


def _series_state(series: TimeSeries) -> dict:
    return {"time": np.asarray(series.time), **{n: np.asarray(v) for n, v in series.values.items()}}


def _restore_series(series: TimeSeries, saved: dict) -> None:
    series.time = list(saved["time"])
    for name in series.values:
        series.values[name] = list(saved[name])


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
        link = connect("particle", case["coupling"]["receive_timeout"], case["coupling"]["startup_timeout"])
        local = link.local
        saved = _read_particle_checkpoint(restart) if restart else None
        first = saved["step"] if saved else 0
        if link.leader:
            link.handshake(handshake_info(case, first))
            vertices = link.recv_array((3,), what="interface vertices")
            triangles = link.recv_array((3,), what="interface triangles").astype(np.int64)
        else:
            vertices = triangles = None
        vertices, triangles = local.bcast((vertices, triangles), root=0)
        nv, nt = len(vertices), len(triangles)
        link.payload_size = {FORCES: 3 * nv, MOTION: 6 * nv}
        blocks = [_owned_block(nt, r, local.size) for r in range(local.size)]
        patches = InterfacePatches(vertices, triangles, blocks[local.rank])
        sim = Simulation(case, interface=patches, comm=local)
        state = sim.state
        dt_c, n_steps = case["coupling"]["dt"], coupling_steps(case)
        impulse = np.zeros_like(patches.triangle_load)
        wall_impulse = np.zeros((nv, 3))
        gathered = np.zeros((nt, 3, 3)) if link.leader else None
        counts = [3 * 3 * (b.stop - b.start) for b in blocks]
        motion = np.zeros(6 * nv)
        series = TimeSeries()
        series.declare("interface_force", "N", "total force of the particles on the interface (x, y, z)")
        series.declare("interface_moment", "N m", "total moment about the origin of the interface forces")
        sim.declare_probes(series)
        if saved:
            sim.restore(saved["t"], saved["steps"], saved["sets"])
            patches.move(saved["interface"]["displacement"], saved["interface"]["velocity"])
            _restore_series(series, saved["series"])
            sim.restore_probes(series)
        snapshots = ParticleSnapshots(out_dir, state.dim) if link.leader and state.particle_sets() else None
        snap_dt = case["output"]["snapshot_interval"] or math.inf
        next_snap = state.t + snap_dt
        if state.particle_sets():
            sim.write_snapshot(snapshots)
        bar = Progress(case["time"]["end"], progress if link.leader else "none",
                       label=f"particle {case['case']['name']}")
        start = time.perf_counter()
        exchange_time = 0.0
        for step in range(first, n_steps):
            t1 = (step + 1) * dt_c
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
            local.Gatherv(np.ascontiguousarray(mean), [gathered, counts] if link.leader else None, root=0)
            if link.leader:
                forces = vertex_forces(triangles, gathered, nv)
                if patches.wall_vertices is not None:
                    forces += wall_impulse / elapsed
                _injected_fault("particle", step, forces)
                link.send(FORCES, step, t1, forces)
                if link.receive(MOTION, step, t1, motion, _first_timeout(case, step, first)) == STOP:
                    raise CouplingError(f"particle side: the structure stopped at coupling step {step}")
            local.Bcast(motion, root=0)
            exchange_time += time.perf_counter() - t0
            m = motion.reshape(2, nv, 3)
            patches.move(m[0], m[1])
            view = sim.output_state()  # collective: gathered once for the probes and the files
            values = sim.sample_probes(view)
            if link.leader:
                series.sample(t1, {"interface_force": forces.sum(axis=0),
                                   "interface_moment": np.cross(patches.vertices, forces).sum(axis=0), **values})
                if _checkpoint_due(case, step):
                    _write_particle_checkpoint(out_dir, step + 1, view, series)
            if state.particle_sets() and (t1 >= next_snap * (1 - 1e-12) or step == n_steps - 1):
                sim.write_snapshot(snapshots, view)
                next_snap += snap_dt
            bar.update(t1, step + 1)
        if link.leader:
            link.send(STOP, n_steps, state.t)
        bar.close()
        sim.wall_time = time.perf_counter() - start
        summary = sim.summary("ok")  # collective (particle counts)
        if not link.leader:
            return 0
        series.write(out_dir / ".timeseries.particle.h5")
        summary["ranks"] = {"particle": local.size}
        summary["coupling"] = {"steps": n_steps, "first_step": first, "dt": dt_c, "interface_vertices": nv,
                               "interface_triangles": nt, "exchange_wall_time_s": round(exchange_time, 6)}
        write_fragment(out_dir, "particle", summary)
        return 0
    except BaseException as err:  # noqa: BLE001 - every fault must end the whole job
        _fail("particle", out_dir, summary, err)
        return 1


def _write_particle_checkpoint(out_dir: Path, step: int, state, series: TimeSeries) -> None:
    folder = out_dir / "checkpoint"
    folder.mkdir(parents=True, exist_ok=True)
    tmp = folder / "particle.h5.tmp"
    with h5py.File(tmp, "w") as f:
        f.attrs.update(step=step, t=state.t, steps=state.steps)
        for pset in state.particle_sets():
            for name, a in pset.arrays.items():
                f[f"sets/{pset.kind}/{name}"] = a
        f["interface/displacement"] = state.interface.displacement
        f["interface/velocity"] = state.interface.velocity
        for name, a in _series_state(series).items():
            f[f"series/{name}"] = a
    os.replace(tmp, folder / "particle.h5")


def _read_particle_checkpoint(restart: Path) -> dict:
    path = Path(restart) / "checkpoint" / "particle.h5"
    if not path.is_file():
        raise CouplingError(f"particle side: no checkpoint at {path}")
    with h5py.File(path, "r") as f:
        return {"step": int(f.attrs["step"]), "t": float(f.attrs["t"]), "steps": int(f.attrs["steps"]),
                "sets": {k: {n: f[f"sets/{k}/{n}"][()] for n in f[f"sets/{k}"]} for k in f.get("sets", {})},
                "interface": {n: f[f"interface/{n}"][()] for n in f["interface"]},
                "series": _datasets(f["series"])}


def _datasets(group) -> dict:
    """{path: array} of every dataset below an HDF5 group (series names may hold a "/")."""
    out = {}
    group.visititems(lambda name, item: out.__setitem__(name, item[()]) if isinstance(item, h5py.Dataset) else None)
    return out


# ----------------------------------------------------------------------------- structure side
def run_structure_side(case: dict, out_dir: Path, progress: str, restart: Path | None = None) -> int:
    from fem_code.model import StructuralModel, StructuralSolver
    from fem_code.newmark import State
    from fem_code.records import StructureRecords

    from .stability import EnergyGuard

    out_dir = Path(out_dir)
    summary = {"program": "fem", "status": "failed", "ranks": {"fem": 1}}
    try:
        link = connect("fem", case["coupling"]["receive_timeout"], case["coupling"]["startup_timeout"])
        if link.local.size > 1:
            raise CouplingError("fem side: the structure program runs on one rank; use --fem-ranks 1")
        start = time.perf_counter()
        model = StructuralModel(case)
        if model.interface is None:
            raise CouplingError("fem side: [structure.interface] names no region, nothing to couple")
        dt_c, n_steps = case["coupling"]["dt"], coupling_steps(case)
        solver = StructuralSolver(model, dt_c)
        solver.init(0.0)
        saved = None
        if restart:
            path = Path(restart) / "checkpoint" / "fem.npz"
            if not path.is_file():
                raise CouplingError(f"fem side: no checkpoint at {path}")
            saved = dict(np.load(path))
            solver.state = State(float(saved["t"]), saved["u"], saved["v"], saved["a"], saved["f"])
            solver.work, solver.dissipated = float(saved["work"]), float(saved["dissipated"])
            solver.interface_work, solver._f_interface = float(saved["interface_work"]), saved["f_interface"]
            solver._e0 = float(saved["e0"])
        first = int(saved["step"]) if saved else 0
        setup_time = time.perf_counter() - start
        link.handshake(handshake_info(case, first))
        link.send_array(model.interface.vertices)
        link.send_array(model.interface.triangles.astype(np.float64))
        nv = model.interface.nvertices
        link.payload_size = {FORCES: 3 * nv, MOTION: 6 * nv}
        forces = np.zeros(3 * nv)
        series = TimeSeries()
        records = StructureRecords(model, case)
        records.declare(series)
        if saved:
            _restore_series(series, {k[7:]: v for k, v in saved.items() if k.startswith("series_")})
        bar = Progress(case["time"]["end"], progress, label=f"fem {case['case']['name']}")
        guard = EnergyGuard(case)  # ends an unstable staggered run (interface energy growing)
        summary["stability"] = guard.report
        solve_time = exchange_time = 0.0
        for step in range(first, n_steps):
            t1 = (step + 1) * dt_c
            t0 = time.perf_counter()
            if link.receive(FORCES, step, t1, forces, _first_timeout(case, step, first)) == STOP:
                raise CouplingError(f"fem side: the particle program stopped at coupling step {step}")
            t2 = time.perf_counter()
            F = forces.reshape(nv, 3)
            solver.step(F)  # one dt_c: the effective matrix stays factorised
            t3 = time.perf_counter()
            energy = solver.energy()
            guard.check(step, t1, F, solver.interface_displacements(), energy["kinetic"] + energy["strain"])
            motion = np.concatenate([solver.interface_displacements().ravel(), solver.interface_velocities().ravel()])
            _injected_fault("fem", step, motion)
            link.send(MOTION, step, t1, motion)
            exchange_time += (t2 - t0) + (time.perf_counter() - t3)
            solve_time += t3 - t2
            series.sample(t1, records.sample(solver, F, energy, t1))
            if _checkpoint_due(case, step):
                _write_fem_checkpoint(out_dir, step + 1, solver, series)
            bar.update(t1, step + 1)
        end = np.zeros(3 * nv)
        if link.receive(FORCES, n_steps, n_steps * dt_c, end) != STOP:
            raise CouplingError("fem side: expected STOP after the last coupling step")
        bar.close()
        series.write(out_dir / ".timeseries.fem.h5")
        np.save(out_dir / "structure_displacement.npy", solver.u)
        if model.spec["snapshots"]:
            from fem_code.output import write_fields

            write_fields(out_dir / "structure" / "final.vtu", model, solver.u, solver.v)
        summary["design"] = records.design(series)
        summary.update(status="ok", effects=[], steps=n_steps, t_end=n_steps * dt_c,
                       wall_time_s=round(time.perf_counter() - start, 6),
                       particles={}, ranks={"fem": 1}, version=VERSION,
                       structure={"dof": int(model.ndof), "setup_wall_time_s": round(setup_time, 6),
                                  "solve_wall_time_s": round(solve_time, 6),
                                  "exchange_wall_time_s": round(exchange_time, 6),
                                  "factorisations": solver.integrator.factorisations})
        write_fragment(out_dir, "fem", summary)
        return 0
    except BaseException as err:  # noqa: BLE001
        _fail("fem", out_dir, summary, err)
        return 1


def _write_fem_checkpoint(out_dir: Path, step: int, solver, series: TimeSeries) -> None:
    folder = out_dir / "checkpoint"
    folder.mkdir(parents=True, exist_ok=True)
    s = solver.state
    data = {"step": step, "t": s.t, "u": s.u, "v": s.v, "a": s.a, "f": s.f, "work": solver.work,
            "interface_work": solver.interface_work, "f_interface": solver._f_interface,
            "dissipated": solver.dissipated, "e0": solver._e0,
            **{f"series_{k}": v for k, v in _series_state(series).items()}}
    tmp = folder / "fem.tmp.npz"
    np.savez(tmp, **data)
    os.replace(tmp, folder / "fem.npz")
