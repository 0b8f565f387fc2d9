"""The intercommunicator between the particle and the structure program.

Protocol (sequential-staggered, two-way weak coupling; DESIGN.md):

1. ``connect``: each program finds which it is (MPI ``APPNUM`` of the MPMD
   launch, else the program name), splits ``COMM_WORLD`` by program and creates
   an intercommunicator between the two local leaders' groups.
2. ``handshake``: both leaders swap protocol version, case name, a hash of the
   ``[coupling]`` section, the coupling step; the structure sends the interface
   triangles (vertex coordinates, connectivity).  Any difference is an error on
   both sides that says what differs.
3. Every coupling step n the particle side sends ``FORCES`` (the vertex forces
   averaged over its sub-steps, so the impulse is exact), the structure answers
   ``MOTION`` (vertex displacements and velocities: step done) or, in an
   implicit step that has not converged, ``ITERATE`` (the next iterate of the
   motion: run step n again with it).  Each message is a header (kind, step,
   time, payload length, iteration) and a float64 payload of a size fixed at
   the handshake, sent with the upper-case buffer calls.  ``STOP`` ends the run.
4. Every blocking receive has a watchdog: a partner silent for
   ``receive_timeout`` seconds is taken as dead and the job is aborted.
"""
from __future__ import annotations

import hashlib
import json
import time

import numpy as np

PROTOCOL_VERSION = 2
PROGRAMS = ("particle", "fem")
FORCES, MOTION, STOP, CHECKPOINT, ITERATE = 1, 2, 3, 4, 5
KIND_NAMES = {FORCES: "FORCES", MOTION: "MOTION", STOP: "STOP", CHECKPOINT: "CHECKPOINT", ITERATE: "ITERATE"}
TAG_HEADER, TAG_PAYLOAD, TAG_HANDSHAKE = 11, 12, 13


class CouplingError(RuntimeError):
    """The partners disagree or one of them is gone; the message says which and where."""


def coupling_hash(case: dict) -> str:
    text = json.dumps(case["coupling"], sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


class Link:
    """This program's side of the coupling: local communicator and intercommunicator."""

    def __init__(self, program: str, local, inter, timeout: float, startup_timeout: float):
        self.program = program
        self.local = local
        self.inter = inter
        self.timeout = timeout
        self.startup_timeout = startup_timeout  # handshake: the partner may still be building its model
        self.partner = "fem" if program == "particle" else "particle"
        self.header = np.zeros(5)
        self.payload_size: dict[int, int] = {}  # values per message kind, fixed at the handshake

    @property
    def leader(self) -> bool:
        return self.local.rank == 0

    # -- watchdog ------------------------------------------------------------
    def _wait(self, request, what: str, step: int, others=(), patient: bool = True, timeout: float | None = None):
        """Wait for a receive; abort the job if the partner stays silent past the timeout.

        ``patient``: the partner may be computing for long, so poll with a growing
        pause (up to 1 ms) and leave the cores to the computation; otherwise the
        data is on its way and we poll tightly.  Testing ``others`` too lets MPI
        progress a pre-posted payload while we wait for its header.
        """
        limit = self.timeout if timeout is None else timeout
        start = time.monotonic()
        pause = 2e-5
        while not request.Test():
            for r in others:
                r.Test()
            if time.monotonic() - start > limit:
                request.Cancel()
                raise CouplingError(
                    f"{self.program} side, coupling step {step}: no {what} from the {self.partner} program "
                    f"within {limit:g} s (partner dead or hung)")
            if patient:
                time.sleep(pause)
                pause = min(pause * 1.5, 1e-3)

    def _recv(self, buf, tag: int, what: str, step: int) -> None:
        self._wait(self.inter.Irecv(buf, source=0, tag=tag), what, step)

    # -- handshake -----------------------------------------------------------
    def handshake(self, info: dict, step: int = 0) -> dict:
        """Swap ``info`` (a dict of plain values) with the partner; refuse any difference."""
        from mpi4py import MPI

        mine = json.dumps(info, sort_keys=True).encode()
        size = np.array([len(mine)], dtype=np.int64)
        other_size = np.zeros(1, dtype=np.int64)
        req = self.inter.Irecv(other_size, source=0, tag=TAG_HANDSHAKE)
        self.inter.Send(size, dest=0, tag=TAG_HANDSHAKE)
        self._wait(req, "handshake", step, timeout=self.startup_timeout)
        other = bytearray(int(other_size[0]))
        req = self.inter.Irecv([other, MPI.BYTE], source=0, tag=TAG_HANDSHAKE)
        self.inter.Send([mine, MPI.BYTE], dest=0, tag=TAG_HANDSHAKE)
        self._wait(req, "handshake", step)
        theirs = json.loads(bytes(other))
        differ = [f"{k}: {self.program} has {info.get(k)!r}, {self.partner} has {theirs.get(k)!r}"
                  for k in sorted(set(info) | set(theirs)) if info.get(k) != theirs.get(k)]
        if differ:
            raise CouplingError(f"{self.program} side: handshake mismatch with the {self.partner} program: "
                                + "; ".join(differ))
        return theirs

    def send_array(self, array: np.ndarray, step: int = 0) -> None:
        a = np.ascontiguousarray(array, dtype=np.float64)
        self.inter.Send(np.array([a.size], dtype=np.int64), dest=0, tag=TAG_HANDSHAKE)
        self.inter.Send(a, dest=0, tag=TAG_HANDSHAKE)

    def recv_array(self, shape_tail: tuple, step: int = 0, what: str = "array") -> np.ndarray:
        n = np.zeros(1, dtype=np.int64)
        self._recv(n, TAG_HANDSHAKE, what, step)
        a = np.empty(int(n[0]), dtype=np.float64)
        self._recv(a, TAG_HANDSHAKE, what, step)
        return a.reshape((-1,) + tuple(shape_tail))

    # -- step messages ---------------------------------------------------------
    def send(self, kind: int, step: int, t: float, payload: np.ndarray | None = None, iteration: int = 0) -> None:
        size = self.payload_size.get(kind, 0)
        data = np.zeros(size) if payload is None else np.ascontiguousarray(payload, np.float64).ravel()
        if data.size != size:
            raise CouplingError(f"{self.program} side, step {step}: {KIND_NAMES[kind]} payload of {data.size} "
                                f"values, the handshake fixed {size}")
        if not np.all(np.isfinite(data)):
            raise CouplingError(f"{self.program} side, coupling step {step}, t = {t:.6g} s: "
                                f"non-finite values in {KIND_NAMES[kind]} (the {self.program} solution blew up)")
        self.inter.Send(np.array([kind, step, t, data.size, iteration], dtype=np.float64), dest=0, tag=TAG_HEADER)
        self.inter.Send(data, dest=0, tag=TAG_PAYLOAD)

    def receive(self, expect, step: int, t: float, out: np.ndarray, timeout: float | None = None,
                iteration: int | None = None) -> int:
        """Receive a message of kind ``expect`` (a kind or a tuple of kinds of the same payload
        size) for ``step`` at time ``t`` into ``out``; return its kind.

        A ``STOP`` is returned as such (the partner ended cleanly); anything else
        that does not match is an error, never a silent skip.  ``timeout`` (s)
        replaces the link's watchdog limit for this message; ``iteration``, if
        given, must be the message's iteration of the step.
        """
        kinds = expect if isinstance(expect, tuple) else (expect,)
        what = "/".join(KIND_NAMES[k] for k in kinds)
        if not (out.flags.c_contiguous and out.dtype == np.float64 and out.size == self.payload_size[kinds[0]]):
            raise ValueError("receive buffer must be contiguous float64 of the handshake's payload size")
        header = self.inter.Irecv(self.header, source=0, tag=TAG_HEADER)
        payload = self.inter.Irecv(out.reshape(-1), source=0, tag=TAG_PAYLOAD)
        self._wait(header, what, step, others=(payload,), timeout=timeout)
        kind, their_step, their_t, n, their_iteration = self.header
        if int(kind) == STOP or int(n) != out.size:
            payload.Cancel()
            payload.Wait()
            if int(kind) == STOP:
                return STOP
            raise CouplingError(f"{self.program} side, coupling step {step}: {KIND_NAMES.get(int(kind), kind)} "
                                f"carries {int(n)} values, expected {out.size}")
        self._wait(payload, what, step, patient=False)
        if (int(kind) not in kinds or int(their_step) != step or abs(their_t - t) > 1e-9 * max(1.0, abs(t))
                or (iteration is not None and int(their_iteration) != iteration)):
            expected = "" if iteration is None else f", iteration {iteration}"
            raise CouplingError(
                f"{self.program} side: expected {what} of step {step}{expected} at t = {t:.9g} s, got "
                f"{KIND_NAMES.get(int(kind), kind)} of step {int(their_step)}, iteration {int(their_iteration)} "
                f"at t = {their_t:.9g} s")
        if not np.all(np.isfinite(out)):
            raise CouplingError(f"{self.program} side, coupling step {step}: non-finite values received in "
                                f"{KIND_NAMES[int(kind)]} from the {self.partner} program")
        return int(kind)


def connect(program: str, timeout: float, startup_timeout: float | None = None) -> Link:
    """Split COMM_WORLD by program and join the partner through an intercommunicator."""
    from mpi4py import MPI

    world = MPI.COMM_WORLD
    appnum = world.Get_attr(MPI.APPNUM)
    color = appnum if isinstance(appnum, int) and appnum >= 0 else PROGRAMS.index(program)
    colors = world.allgather((color, program))
    programs = {c: p for c, p in colors}
    if len(programs) != 2 or sorted(programs.values()) != sorted(PROGRAMS):
        raise CouplingError(f"{program} side: the job must hold one particle and one fem program, "
                            f"found {sorted(set(p for _, p in colors))}")
    local = world.Split(color, world.rank)
    other = next(c for c in programs if c != color)
    remote_leader = next(i for i, (c, _) in enumerate(colors) if c == other)
    inter = local.Create_intercomm(0, world, remote_leader, tag=77)
    return Link(program, local, inter, timeout, startup_timeout or timeout)


def abort(message: str, code: int = 1, detail: str = "") -> None:
    """End every rank of the job (both programs) with a message (then ``detail``) on stderr."""
    import sys

    sys.stderr.write(f"error: {message}\n{detail}")
    sys.stderr.flush()
    try:
        from mpi4py import MPI

        MPI.COMM_WORLD.Abort(code)
    except ImportError:
        sys.exit(code)
