"""The two sides of the sequential-staggered coupling loop.

Coupling step n covers [t_n, t_{n+1}], t_n = n dt_c:

- particle side: advance the particles over the step in sub-steps (walls where
  the structure last put them), summing the impulse of the vertex forces; send
  FORCES(n) = impulse / dt_c, so the impulse handed to the structure is exact;
- structure side: advance one Newmark step to t_{n+1} under those forces; send
  MOTION(n) = vertex displacements and velocities at t_{n+1};
- particle side: move the patches; next step.

After the last step the particle side sends STOP.  An exception on either side
writes that side's summary as failed and aborts the whole job (no hang).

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

import numpy as np

from scene.records import TimeSeries, VERSION, write_fragment

from .link import FORCES, MOTION, PROTOCOL_VERSION, STOP, CouplingError, abort, connect, coupling_hash


def handshake_info(case: dict) -> dict:
    c = case["coupling"]
    return {"protocol": PROTOCOL_VERSION, "version": VERSION, "case": case["case"]["name"],
            "coupling_hash": coupling_hash(case), "dt": c["dt"], "steps": coupling_steps(case),
            "scheme": c["scheme"]}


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


def run_particle_side(case: dict, out_dir: Path, progress: str) -> int:
    from particle_code.interface import InterfacePatches
    from particle_code.program import Simulation
    from scene.records import Progress

    out_dir = Path(out_dir)
    summary = {"program": "particle", "status": "failed", "ranks": {"particle": 1}}
    link = None
    step = 0
    try:
        link = connect("particle", case["coupling"]["receive_timeout"])
        link.handshake(handshake_info(case))
        vertices = link.recv_array((3,), what="interface vertices")
        triangles = link.recv_array((3,), what="interface triangles").astype(np.int64)
        nv = len(vertices)
        link.payload_size = {FORCES: 3 * nv, MOTION: 6 * nv}
        sim = Simulation(case, interface=InterfacePatches(vertices, triangles))
        state, patches = sim.state, sim.state.interface
        dt_c, n_steps = case["coupling"]["dt"], coupling_steps(case)
        impulse = np.zeros((nv, 3))
        motion = np.zeros(6 * nv)
        series = TimeSeries()
        series.declare("interface_force", "N", "total force of the particles on the interface (x, y, z)")
        series.declare("interface_moment", "N m", "total moment about the origin of the interface forces")
        for name, probe in sim.probes:
            series.declare(name, probe.unit, getattr(probe, "doc", ""))
        bar = Progress(case["time"]["end"], progress, label=f"particle {case['case']['name']}")
        start = time.perf_counter()
        exchange_time = 0.0
        for step in range(n_steps):
            t1 = (step + 1) * dt_c
            impulse.fill(0.0)
            elapsed, substeps = 0.0, 0
            while state.t < t1 * (1 - 1e-12):
                limit = sim.step.max_time_step(state)
                dt = min(case["time"]["dt"] or case["time"]["cfl"] * limit, t1 - state.t)
                sim.advance(dt)
                impulse += patches.vertex_force * dt
                elapsed += dt
                substeps += 1
            state.t = t1  # the sub-steps land on t1 up to round-off
            # the mean force over the step carries its impulse; one sub-step is its own mean
            forces = patches.vertex_force.copy() if substeps == 1 else impulse / elapsed
            _injected_fault("particle", step, forces)
            t0 = time.perf_counter()
            link.send(FORCES, step, t1, forces)
            if link.receive(MOTION, step, t1, motion) == STOP:
                raise CouplingError(f"particle side: the structure stopped at coupling step {step}")
            exchange_time += time.perf_counter() - t0
            m = motion.reshape(2, nv, 3)
            patches.move(m[0], m[1])
            x = patches.vertices
            series.sample(t1, {"interface_force": forces.sum(axis=0),
                               "interface_moment": np.cross(x, forces).sum(axis=0),
                               **sim.sample_probes()})
            bar.update(t1, step + 1)
        link.send(STOP, n_steps, state.t)
        bar.close()
        sim.wall_time = time.perf_counter() - start
        series.write(out_dir / ".timeseries.particle.h5")
        summary = sim.summary("ok")
        summary["coupling"] = {"steps": n_steps, "dt": dt_c, "interface_vertices": nv,
                               "exchange_wall_time_s": round(exchange_time, 6)}
        write_fragment(out_dir, "particle", summary)
        return 0
    except BaseException as err:  # noqa: BLE001 - every fault must end the whole job
        _fail("particle", out_dir, summary, err)
        return 1


def run_structure_side(case: dict, out_dir: Path, progress: str) -> int:
    from fem_code.model import StructuralModel, StructuralSolver
    from scene.records import Progress

    out_dir = Path(out_dir)
    summary = {"program": "fem", "status": "failed", "ranks": {"fem": 1}}
    step = 0
    try:
        link = connect("fem", case["coupling"]["receive_timeout"])
        start = time.perf_counter()
        model = StructuralModel(case)
        if model.interface is None:
            raise CouplingError("fem side: [structure.interface] names no region, nothing to couple")
        dt_c, n_steps = case["coupling"]["dt"], coupling_steps(case)
        solver = StructuralSolver(model, dt_c)
        solver.init(0.0)
        setup_time = time.perf_counter() - start
        link.handshake(handshake_info(case))
        link.send_array(model.interface.vertices)
        link.send_array(model.interface.triangles.astype(np.float64))
        nv = model.interface.nvertices
        link.payload_size = {FORCES: 3 * nv, MOTION: 6 * nv}
        forces = np.zeros(3 * nv)
        series = TimeSeries()
        series.declare("reaction", "N", "total support reaction on the structure per axis")
        series.declare("applied_force", "N", "total interface force received (x, y, z)")
        series.declare("energy_balance", "J", "kinetic + strain - initial - external work + damping loss")
        for name in model.monitors:
            series.declare(f"{name}_displacement", "m", f"displacement at monitor {name}")
        bar = Progress(case["time"]["end"], progress, label=f"fem {case['case']['name']}")
        solve_time = exchange_time = 0.0
        for step in range(n_steps):
            t1 = (step + 1) * dt_c
            t0 = time.perf_counter()
            if link.receive(FORCES, step, t1, forces) == STOP:
                raise CouplingError(f"fem side: the particle program stopped at coupling step {step}")
            t2 = time.perf_counter()
            F = forces.reshape(nv, 3)
            solver.step(F, t1)
            t3 = time.perf_counter()
            motion = np.concatenate([solver.interface_displacements().ravel(), solver.interface_velocities().ravel()])
            _injected_fault("fem", step, motion)
            link.send(MOTION, step, t1, motion)
            exchange_time += (t2 - t0) + (time.perf_counter() - t3)
            solve_time += t3 - t2
            u = solver.u.reshape(-1, 3)
            series.sample(t1, {"reaction": solver.reactions(), "applied_force": F.sum(axis=0),
                               "energy_balance": solver.energy()["balance"],
                               **{f"{n}_displacement": u[k] for n, k in model.monitors.items()}})
            bar.update(t1, step + 1)
        end = np.zeros(3 * nv)
        if link.receive(FORCES, n_steps, n_steps * dt_c, end) != STOP:
            raise CouplingError("fem side: expected STOP after the last coupling step")
        bar.close()
        series.write(out_dir / ".timeseries.fem.h5")
        np.save(out_dir / "structure_displacement.npy", solver.u)
        summary.update(status="ok", effects=[], steps=n_steps, t_end=n_steps * dt_c,
                       wall_time_s=round(time.perf_counter() - start, 6),
                       particles={}, ranks={"fem": 1}, version=VERSION,
                       structure={"dof": int(model.ndof), "setup_wall_time_s": round(setup_time, 6),
                                  "solve_wall_time_s": round(solve_time, 6),
                                  "exchange_wall_time_s": round(exchange_time, 6)})
        write_fragment(out_dir, "fem", summary)
        return 0
    except BaseException as err:  # noqa: BLE001
        _fail("fem", out_dir, summary, err)
        return 1
