"""Each program's end of the coupling: a small participant API, as preCICE offers its adapters.

Both programs keep their own time loop and call, every pass over a coupling step:

    while p.ongoing:
        if p.requires_writing_checkpoint: saved = save my state
        if p.requires_reading_checkpoint: restore saved       (the step is repeated)
        data = p.read_data()        # particle: interface motion; structure: interface forces
        ... advance my physics over [p.window_start, p.window_end] ...
        p.write_data(mine)          # particle: vertex forces; structure: vertex motion
        p.advance()                 # the exchange (and, on the structure, convergence and acceleration)
        if p.window_complete: output, checkpoint files, progress

The coupling scheme lives here, not in the programs.  ``sequential_staggered``
(the default): one pass per step; the particles use the motion at the start of
the step, the structure their forces.  ``implicit`` (serial-implicit, strong
coupling): the step is repeated until the structure's motion x~_k = S(F(x_k))
equals the motion x_k the particles used, within ``tolerance`` (relative change
of the interface displacement, and of the interface force from the previous
iteration); the structure accelerates the iterates (coupling/acceleration.py).
The particles of iteration k use x_k for the whole step (the structure's
position at the end of the step: an implicit step), x_0 = the last step's motion.
A step still unconverged after ``max_iterations`` ends the run
(``not_converged = "stop"``), or is taken as it is with a warning ("warn").

The structure side (the second participant) does the convergence test and the
acceleration; the particle side learns the verdict from the message kind
(``MOTION``: step done, ``ITERATE``: again with this motion).  With several
particle ranks the leader exchanges and broadcasts.
"""
from __future__ import annotations

import sys
import time

import numpy as np

from .acceleration import make_acceleration
from .link import FORCES, ITERATE, MOTION, STOP, CouplingError, connect


class NotConverged(CouplingError):
    """An implicit coupling step did not converge within ``max_iterations``."""


class Participant:
    """One program's end of the coupling (``program``: ``"particle"`` or ``"fem"``)."""

    def __init__(self, program: str, case: dict, first_step: int = 0):
        from .sides import coupling_steps

        c = case["coupling"]
        self.program, self.case = program, case
        self.link = connect(program, c["receive_timeout"], c["startup_timeout"])
        self.local = self.link.local
        self.leader = self.link.leader
        self.dt, self.steps = c["dt"], coupling_steps(case)
        self.step, self.first_step = first_step, first_step
        self.iteration = 0
        self.implicit = c["scheme"] == "implicit"
        self.tolerance, self.max_iterations = c["tolerance"], c["max_iterations"]
        self.warn_only = c["not_converged"] == "warn"
        self.acceleration = make_acceleration(c) if self.implicit and program == "fem" else None
        self.acceleration_name = (c["acceleration"] or "iqn-ils") if self.implicit else None
        self.ongoing = first_step < self.steps
        self.window_complete = False
        self.vertices = self.triangles = None
        self._data = None         # what read_data returns
        self._written = None      # what write_data gave
        self._sent = None         # structure: the motion the particles are using this iteration
        self._last_forces = None  # structure: the forces of the previous iteration of this step
        # per completed step (structure side): iterations and the residuals that ended it
        self.history = {"iterations": [], "displacement_residual": [], "force_residual": []}
        self.residuals = (np.nan, np.nan)
        self.unconverged_steps = 0
        self.algebra_time = 0.0   # s in the convergence test and the acceleration (structure side)

    # -- the step window ------------------------------------------------------
    @property
    def window_start(self) -> float:
        return self.step * self.dt

    @property
    def window_end(self) -> float:
        return (self.step + 1) * self.dt

    @property
    def requires_writing_checkpoint(self) -> bool:
        """Save your state now: the first pass of an implicit step (it may be repeated)."""
        return self.implicit and self.iteration == 0

    @property
    def requires_reading_checkpoint(self) -> bool:
        """Restore the saved state now: this pass repeats the step."""
        return self.implicit and self.iteration > 0

    def keep_state(self, save, restore, saved):
        """At the start of a pass: ``save()`` the state (first pass of an implicit step) or
        ``restore(saved)`` it (a repeated pass); returns what is saved."""
        if self.requires_writing_checkpoint:
            saved = save()
        if self.requires_reading_checkpoint:
            restore(saved)
        return saved

    def _timeout(self) -> float | None:
        """The watchdog limit of a receive: longer for the first, which holds the partner's set-up."""
        first = self.step == self.first_step and self.iteration == 0
        return self.case["coupling"]["startup_timeout"] if first else None

    # -- set-up ---------------------------------------------------------------
    def initialize(self, info: dict, vertices=None, triangles=None, motion=None):
        """Handshake; the structure gives the interface mesh, the particle side gets it
        (returned on every particle rank).  ``motion``: the particle side's starting
        interface motion (6 V values; zero, or the restart's)."""
        link = self.link
        if self.program == "fem":
            link.handshake(info)
            link.send_array(vertices)
            link.send_array(np.asarray(triangles, dtype=np.float64))
        elif self.leader:
            link.handshake(info)
            vertices = link.recv_array((3,), what="interface vertices")
            triangles = link.recv_array((3,), what="interface triangles").astype(np.int64)
        if self.program == "particle":
            vertices, triangles = self.local.bcast((vertices, triangles), root=0)
        self.vertices, self.triangles = vertices, np.asarray(triangles, dtype=np.int64)
        nv = len(vertices)
        link.payload_size = {FORCES: 3 * nv, MOTION: 6 * nv, ITERATE: 6 * nv}
        if self.program == "particle":
            self._data = np.zeros(6 * nv) if motion is None else np.array(motion, dtype=float).ravel()
        else:
            self._data = np.zeros(3 * nv)
            self._sent = np.zeros(6 * nv) if motion is None else np.array(motion, dtype=float).ravel()
            if self.ongoing:
                self._receive_forces()
        return self.vertices, self.triangles

    # -- data -----------------------------------------------------------------
    def read_data(self) -> np.ndarray:
        """Particle side: the interface motion (2, V, 3: displacements m, velocities m/s) to use
        over this pass; structure side: the interface vertex forces (V, 3) N."""
        return self._data.reshape(2, -1, 3) if self.program == "particle" else self._data.reshape(-1, 3)

    def write_data(self, data: np.ndarray) -> None:
        """Particle side: the mean vertex forces (V, 3) N over the pass (leader's are sent);
        structure side: the vertex motion (2, V, 3) at the end of the step."""
        self._written = np.ascontiguousarray(data, dtype=np.float64).ravel()

    # -- the exchange ---------------------------------------------------------
    def advance(self) -> None:
        """Swap the written data for the partner's; decide whether the step is done."""
        if self.program == "particle":
            self._advance_particle()
        else:
            self._advance_structure()

    def _advance_particle(self) -> None:
        link, t1 = self.link, self.window_end
        kind = np.zeros(1)
        if self.leader:
            link.send(FORCES, self.step, t1, self._written, self.iteration)
            got = link.receive((MOTION, ITERATE), self.step, t1, self._data, self._timeout(), self.iteration)
            if got == STOP:
                raise CouplingError(f"particle side: the structure stopped at coupling step {self.step}")
            kind[0] = got
        if self.local.size > 1:
            self.local.Bcast(kind, root=0)
            self.local.Bcast(self._data, root=0)
        if int(kind[0]) == ITERATE:
            self.iteration += 1
            self.window_complete = False
            return
        self._complete()
        if not self.ongoing and self.leader:
            link.send(STOP, self.steps, self.steps * self.dt)

    def _advance_structure(self) -> None:
        link, t1 = self.link, self.window_end
        motion = self._written
        if self.implicit:
            start = time.perf_counter()
            nv3 = len(motion) // 2
            d, d_used = motion[:nv3], self._sent[:nv3]
            rd = _relative(d - d_used, d)
            rf = np.nan if self._last_forces is None else _relative(self._data - self._last_forces, self._data)
            self.residuals = (rd, rf)
            converged = rd <= self.tolerance and (self._last_forces is None or rf <= self.tolerance)
            if not converged and self.iteration + 1 >= self.max_iterations:
                message = (f"fem side, coupling step {self.step}, t = {t1:.6g} s: the implicit step did not "
                           f"converge in {self.max_iterations} iterations (coupling.max_iterations): relative "
                           f"displacement change {rd:.3g}, force change {rf:.3g}, tolerance {self.tolerance:g}")
                if not self.warn_only:
                    raise NotConverged(message + "; raise max_iterations or tolerance, or set "
                                       "coupling.not_converged = \"warn\" to go on")
                print(f"warning: {message}; going on (coupling.not_converged = \"warn\")", file=sys.stderr)
                self.unconverged_steps += 1
                converged = True
            if not converged:
                if self.iteration == 0:
                    self.acceleration.begin_step()
                nxt = self.acceleration.next_iterate(self._sent, motion, slice(0, nv3))
                self._last_forces = self._data.copy()
                self._sent = nxt
                self.algebra_time += time.perf_counter() - start
                link.send(ITERATE, self.step, t1, nxt, self.iteration)
                self.iteration += 1
                self.window_complete = False
                self._receive_forces()
                return
            self.acceleration.end_step()
            self.algebra_time += time.perf_counter() - start
        link.send(MOTION, self.step, t1, motion, self.iteration)
        self._sent = motion.copy()
        self._last_forces = None
        self._complete()
        if self.ongoing:
            self._receive_forces()
        else:
            end = np.zeros_like(self._data)
            if link.receive(FORCES, self.steps, self.steps * self.dt, end) != STOP:
                raise CouplingError("fem side: expected STOP after the last coupling step")

    def _complete(self) -> None:
        h = self.history
        h["iterations"].append(self.iteration + 1)
        h["displacement_residual"].append(self.residuals[0])
        h["force_residual"].append(self.residuals[1])
        self.window_complete = True
        self.step += 1
        self.iteration = 0
        self.residuals = (np.nan, np.nan)
        self.ongoing = self.step < self.steps

    def _receive_forces(self) -> None:
        if self.link.receive(FORCES, self.step, self.window_end, self._data, self._timeout(),
                             self.iteration) == STOP:
            raise CouplingError(f"fem side: the particle program stopped at coupling step {self.step}")

    # -- reports --------------------------------------------------------------
    def last_step(self) -> dict:
        """Iterations and final residuals of the step just completed (for the time series)."""
        h = self.history
        return {"iterations": h["iterations"][-1], "displacement_residual": h["displacement_residual"][-1],
                "force_residual": h["force_residual"][-1]}

    def report(self) -> dict:
        """The scheme and, for an implicit one, iteration counts over the run (summary.json)."""
        c = self.case["coupling"]
        out = {"scheme": c["scheme"]}
        if self.implicit:
            its = np.asarray(self.history["iterations"], dtype=float)
            out.update(acceleration=self.acceleration_name, tolerance=self.tolerance,
                       max_iterations=self.max_iterations, unconverged_steps=self.unconverged_steps,
                       mean_iterations=round(float(its.mean()), 4) if len(its) else None,
                       max_iterations_taken=int(its.max()) if len(its) else None,
                       total_iterations=int(its.sum()))
            if self.program == "fem":
                out["algebra_wall_time_s"] = round(self.algebra_time, 6)
        return out

    def acceleration_state(self) -> dict:
        """What the acceleration carries from step to step (arrays, for the checkpoint file)."""
        return {} if self.acceleration is None else self.acceleration.state()

    def acceleration_load(self, saved: dict) -> None:
        if self.acceleration is not None and saved:
            self.acceleration.load_state(saved)


def _relative(change: np.ndarray, value: np.ndarray) -> float:
    """|change| / |value| (2-norms), 0 when both vanish."""
    a, b = float(np.linalg.norm(change)), float(np.linalg.norm(value))
    return 0.0 if a == 0.0 else (a / b if b > 0.0 else np.inf)
