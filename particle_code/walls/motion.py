"""Prescribed motion of named walls (effect ``wall_motion``): rigid translation, volume-preserving squeeze.

A case moves the vertices of ``[[walls]]`` regions with one entry per wall::

    [effects.wall_motion]
    [[effects.wall_motion.walls]]
    wall = "vessel"             # a [[walls]] name
    motion = "squeeze"          # or "translate"
    center = [0.0, 0.0, 0.0]    # m, fixed point of the squeeze
    amplitude = 0.2             # a (squeeze: dimensionless; translate: a vector A in m)
    frequency = 2.0             # f, Hz
    profile = "pulse"           # phi(tau): "sine" or "pulse"
    start = 0.1                 # s, the wall is at rest at its built position before

With tau = t - start and omega = 2 pi f, the time function is

    sine:   phi = sin(omega tau),          phi' = omega cos(omega tau)
    pulse:  phi = (1 - cos(omega tau))/2,  phi' = (omega/2) sin(omega tau)   (0 -> 1 -> 0, at rest at both ends)

(phi = phi' = 0 for tau < 0: "sine" starts with its full speed, a jolt the fluid
feels; "pulse" starts and ends at rest) and, for every vertex x0 of the wall as
built:

    translate:  x = x0 + A phi,                            v = A phi'
    squeeze:    x = c + D(s) (x0 - c),  s = 1 + a phi,     v = D'(s) s' (x0 - c),  s' = a phi'
                D = diag(s, s, 1/s^2) in 3D, diag(s, 1/s) in 2D (the last axis is the vertical)

det D = 1, so the squeeze keeps every enclosed volume exactly (a linear map
scales volumes by its determinant), also that of the faceted mesh: the closed
mesh volume is the same at every instant, which is what the deforming-sphere
validation compares the fluid volume with.  The velocities are the exact time
derivatives of the positions (not differences of them).

Phase "after_step": at the end of the step from t to t + dt the walls are put
at x(t + dt), v(t + dt) (and at set-up at the start time), so that between
steps the walls are where the particles' time is (snapshots, probes, a
coupled exchange) and the next step's wall queries (``wall_weight`` in
"density", wall repulsion and DEM wall contacts in "forces") see the wall at
the time of the rates they compute.  The move goes through ``WallMesh.move_to``, the same path as the FEM interface
(``interface.InterfacePatches.move``): it recomputes normals, pseudonormals,
areas and Meyer curvature, and the wall-bin users (``wall_weight.update_sheets``,
``dem.wall_contact``) notice the new vertex array and refresh their bins and
corner normals.  Regions this effect does not move keep their current vertices
and velocities, so it composes with the FEM interface's motion in a coupled run.
"""
from __future__ import annotations

import math

import numpy as np

from scene.effects import Effect, register
from scene.schema import CaseError, Choice, Float, SectionList, Text, Vector

MOTIONS = {
    "translate": {
        "amplitude": Vector(length="dim", unit="m", doc="translation amplitude A: x = x0 + A phi(t)"),
    },
    "squeeze": {
        "center": Vector(length="dim", unit="m", doc="fixed point c of the squeeze"),
        "amplitude": Float(doc="a in s = 1 + a phi(t); the horizontal axes stretch by s, the vertical "
                               "(last) axis by 1/s^2 (3D) or 1/s (2D); |a| < 1 (sine), a > -1 (pulse)"),
    },
}

ENTRY_FIELDS = {
    "wall": Text(doc="name of the [[walls]] entry that moves"),
    "frequency": Float(positive=True, unit="Hz", doc="f of the time function phi(2 pi f (t - start))"),
    "profile": Choice(default="sine", choices=("sine", "pulse"),
                      doc="phi: sin(omega tau), or the pulse (1 - cos(omega tau))/2 (at rest at both ends)"),
    "start": Float(default=0.0, min=0.0, unit="s", doc="time at which the motion begins (at rest before)"),
}

PARAMETERS = {
    "walls": SectionList(kind_key="motion", variants=MOTIONS, fields=ENTRY_FIELDS,
                         doc="one entry per moving wall: translate or squeeze"),
}


def profile(entry: dict, t: float) -> tuple[float, float]:
    """(phi, dphi/dt (1/s)) of one entry at time t (s)."""
    tau = t - entry["start"]
    if tau < 0.0:
        return 0.0, 0.0
    omega = 2.0 * math.pi * entry["frequency"]
    if entry["profile"] == "sine":
        return math.sin(omega * tau), omega * math.cos(omega * tau)
    return 0.5 * (1.0 - math.cos(omega * tau)), 0.5 * omega * math.sin(omega * tau)


def squeeze_factor_range(entry: dict) -> tuple[float, float]:
    """(smallest, largest) s = 1 + a phi over time."""
    a = entry["amplitude"]
    lo, hi = (-1.0, 1.0) if entry["profile"] == "sine" else (0.0, 1.0)
    return min(1.0 + a * lo, 1.0 + a * hi), max(1.0 + a * lo, 1.0 + a * hi)


def moved(entry: dict, x0: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    """Positions (V, dim) m and velocities (V, dim) m/s at t of vertices built at x0 (V, dim)."""
    phi, dphi = profile(entry, t)
    if entry["motion"] == "translate":
        amp = np.asarray(entry["amplitude"], dtype=np.float64)
        return x0 + amp * phi, np.broadcast_to(amp * dphi, x0.shape).copy()
    dim = x0.shape[1]
    c = np.asarray(entry["center"], dtype=np.float64)
    s = 1.0 + entry["amplitude"] * phi
    ds = entry["amplitude"] * dphi
    # D = diag(s, ..., s, s^-(dim-1)), dD/ds = diag(1, ..., 1, -(dim-1) s^-dim)
    scale = np.full(dim, s)
    scale[-1] = s ** (1 - dim)
    rate = np.full(dim, ds)
    rate[-1] = -(dim - 1) * s ** (-dim) * ds
    r = x0 - c
    return c + r * scale, r * rate


def check_case(case: dict, file) -> None:
    """Cross-field checks of ``[effects.wall_motion]``; raises CaseError naming the key."""
    params = case.get("effects", {}).get("wall_motion")
    if params is None:
        return
    walls = {w["name"]: w for w in case.get("walls") or []}
    if not params["walls"]:
        raise CaseError(file, "effects.wall_motion.walls",
                        "missing; give at least one [[effects.wall_motion.walls]] entry")
    seen: dict[str, int] = {}
    for i, e in enumerate(params["walls"]):
        key = f"effects.wall_motion.walls[{i}]"
        name = e["wall"]
        if name not in walls:
            raise CaseError(file, f"{key}.wall",
                            f"unknown wall {name!r}; [[walls]] names: {', '.join(walls) or 'none'}")
        if name in seen:
            raise CaseError(file, f"{key}.wall", f"wall {name!r} is already moved by walls[{seen[name]}]; "
                                                 "one motion per wall")
        seen[name] = i
        if walls[name]["shape"] == "fem_interface":
            raise CaseError(file, f"{key}.wall", f"wall {name!r} is the fem_interface, which the FEM "
                                                 "program moves; it cannot have a prescribed motion")
        if e["motion"] == "squeeze":
            lo, _ = squeeze_factor_range(e)
            if lo <= 0.0:
                allowed = "|a| < 1" if e["profile"] == "sine" else "a > -1"
                raise CaseError(file, f"{key}.amplitude",
                                f"got {e['amplitude']:g}; the squeeze factor s = 1 + a phi reaches "
                                f"{lo:g} <= 0 (degenerate); with profile = {e['profile']!r} need {allowed}")


@register
class WallMotion(Effect):
    """Prescribed motion of named walls (translate, squeeze), set with exact vertex velocities each step."""

    name = "wall_motion"
    phase = "after_step"
    parameters = PARAMETERS

    def __init__(self, params, case):
        super().__init__(params, case)
        check_case(case, case.get("_file"))

    def setup(self, state):
        mesh = state.walls
        self.moves = []
        for e in self.params["walls"]:
            idx = mesh.region_vertices(e["wall"])
            self.moves.append((e, idx, mesh.vertices[idx].copy()))
        self.last = None
        self.run(state, state.t, 0.0)

    def positions(self, mesh, t: float) -> tuple[np.ndarray, np.ndarray]:
        """All wall vertices (V, dim) m and velocities (V, dim) m/s at t; unmoved regions as they are."""
        x = mesh.vertices.copy()
        v = mesh.vertex_velocity.copy()
        for e, idx, x0 in self.moves:
            x[idx], v[idx] = moved(e, x0, t)
        return x, v

    def run(self, state, t, dt):
        # before the start (and while every profile is at rest at the same point) the walls stay
        # where they are: no new vertex array, so the wall queries keep their bins and normals
        now = tuple(profile(e, t) for e, _, _ in self.moves)
        if now == self.last and state.walls.vertices is self.vertices:
            return
        state.walls.move_to(*self.positions(state.walls, t))
        self.last, self.vertices = now, state.walls.vertices
