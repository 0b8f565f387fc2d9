"""Wall-weight boundary of the SPH fluid against triangle-patch walls (Harada et al. 2007 type).

Three effects, so that a case turns each wall term on by name:

- ``wall_weight`` (phase "density"): finds, for every fluid particle, the wall
  sheets within the kernel support (``wall_sheets``: the nearest wall point and,
  near a concave crease, the nearest point of each other face group that faces
  it), their table weights Z, G, N (``wall_tables``, continuous integrals or
  wall-particle lattice sums, ``table``), and adds the wall term of the
  continuity equation to the ``density_rate``.
- ``wall_pressure`` (phase "forces"): the wall's share of the symmetric pressure
  gradient into ``acceleration``: the mirror fluid at the particle's pressure,
  plus its hydrostatic rise with depth under gravity and base excitation.
- ``wall_viscosity`` (phase "forces"): the Morris no-slip viscous term with the
  wall velocity into ``acceleration``.

The formulas, their sources and units are those of the kernels in
``wall_terms``; this module wires them to the case and the state.  Every wall
force on a particle is also scattered with the opposite sign to the wall
vertices (``walls.loads``, ``state.wall_loads.force``, the interface load of the
coupling); its sum equals minus the total wall force on the fluid to round-off
(``tests/sph/test_wall_weight.py``).
"""
from __future__ import annotations

import math

import numpy as np

from scene.effects import Effect, register
from scene.schema import Bool, Choice, Float

from ..walls.loads import scatter_reaction, wall_loads
from . import wall_tables as wt
from .neighbour_search import context
from .wall_sheets import _views, locate_sheets, sheet_fields, sheets
from .wall_terms import (MIRROR_AT_WALL_VELOCITY, sheet_weights, wall_density_rate, wall_pressure_acceleration,
                         wall_viscous_acceleration)

CANDIDATE_SKIN = 0.25   # default skin of the wall candidates, a fraction of the kernel support


def update_sheets(state, cutoff: float, crease_angle: float, curvature: bool, tables, overlap: bool,
                  candidate_skin: float = CANDIDATE_SKIN):
    """Find the wall sheets of every fluid particle and their table weights (once per step);
    ``candidate_skin`` is that of the wall candidates, a fraction of ``cutoff``."""
    wc = locate_sheets(state, cutoff, candidate_skin * cutoff, crease_angle, curvature, tables.k_max)
    spheres = getattr(state, "solid_sheets", None)   # the exact surfaces of wetted DEM spheres
    if spheres is not None:
        spheres.add_sheets(state, wc, cutoff, tables.k_max, curvature)
    f = state.fluid
    dist, normal, _, kap = _views(f, f.dim)
    fl = context(state).fl
    oz = state.wall_quadrant_tables
    sheet_weights(fl.h, wc.count, dist, kap, normal, overlap, *tables.arrays(), *oz.arrays(),
                  wc.Z, wc.G, wc.N, f["wall_weight"])
    wc.corner_overlap = overlap
    wc.force.fill(0.0)
    wc.step = state.steps
    return wc


def weight_tables(state, kind: str):
    """The tables the wall effects of this run use (``wall_weight.table``)."""
    fl = context(state).fl
    if kind == "lattice":
        tables = wt.lattice_wall_tables(fl.kernel.name, fl.dim, round(fl.h / fl.dp, 12))
        state.wall_quadrant_tables = wt.lattice_quadrant_tables(fl.kernel.name, fl.dim, round(fl.h / fl.dp, 12))
    else:
        tables = wt.wall_tables(fl.kernel.name, fl.dim)
        state.wall_quadrant_tables = wt.quadrant_tables(fl.kernel.name, fl.dim)
    state.wall_tables = tables
    return tables


@register
class WallWeight(Effect):
    """Harada-type wall weights against the triangle-patch walls: sheets, weights, density rate."""

    name = "wall_weight"
    phase = "density"
    needs = ("fluid", "walls|granular")       # the granular spheres' surfaces (wet_spheres) are walls too
    requires = ("fluid_neighbours",)
    parameters = {
        "curvature": Bool(default=True, doc="correct the weights for the walls' Meyer mean curvature"),
        "crease_angle": Float(default=45.0, positive=True, max=90.0, unit="deg",
                              doc="normal jump above which two walls count as separate sheets (a crease)"),
        "corner_overlap": Bool(default=True,
                               doc="count the quadrant behind two walls meeting at ~90 deg once, not twice"),
        "table": Choice(default="lattice", choices=("lattice", "continuous"),
                        doc="wall weights as sums over a wall-particle lattice at spacing dp (Harada "
                            "et al. 2007; consistent with the fluid's own discrete sums) or as exact "
                            "kernel integrals (independent of dp)"),
        "density_rate": Bool(default=True,
                             doc="add the wall term to the continuity equation (off: weights only)"),
        "candidate_skin": Float(default=CANDIDATE_SKIN, min=0.0, max=2.0,
                                doc="each particle's wall candidates are the cells within (1 + this) "
                                    "kernel supports, listed again when its motion plus the wall's "
                                    "could exceed the excess: a larger one lists more cells, less often "
                                    "(a cost setting; the sheets are the same)"),
    }

    def __init__(self, params, case):
        super().__init__(params, case)
        dim = case["case"]["dimension"]
        self.fields = {"fluid": {"position": "dim", "velocity": "dim", "density": 1, "density_rate": 1,
                                 **sheet_fields(dim)}}

    def setup(self, state):
        # The walls may be attached after setup (tests, or the FEM interface at the handshake);
        # run() refuses a state without them.
        self.tables = weight_tables(state, self.params["table"])

    def run(self, state, t, dt):
        if state.walls is None and state.solid_sheets is None:
            raise RuntimeError("effect wall_weight needs walls ([[walls]] or wet spheres), the case has none")
        fl = context(state).fl
        wc = update_sheets(state, fl.support, math.radians(self.params["crease_angle"]),
                           self.params["curvature"], self.tables, self.params["corner_overlap"],
                           self.params["candidate_skin"])
        if self.params["density_rate"]:
            f = state.fluid
            _, normal, wvel, _ = _views(f, f.dim)
            wall_density_rate(f["density"], f["velocity"], wc.count, normal, wvel, wc.G, f["density_rate"])


def _scatter(state, wc, mass_force):
    mesh = state.walls
    if mesh is None:        # only sphere sheets (``fluid_solid.wet_spheres`` takes their reaction)
        return
    if state.decomposition is not None:  # a ghost's reaction belongs to the rank that owns it
        mass_force = state.decomposition.owned_only(state.fluid, mass_force)
    scatter_reaction(mass_force, wc.count, wc.cell, wc.bary, mesh.cells, wall_loads(state).force)


def body_acceleration(fl, motion, t) -> np.ndarray:
    """b = g - a_g(t) (m/s^2): what the hydrostatic mirror pressure rises with."""
    b = np.array(fl.gravity, dtype=float)
    if motion is not None:
        b = b - motion(t)
    return b


def body_accelerations(state, t) -> np.ndarray:
    """(N, dim) b_a = g - a_g(t) plus, in a turning tank (``frame_rotation``), its inertial
    accelerations at each particle (m/s^2)."""
    f, fl = state.fluid, context(state).fl
    body = np.empty((f.count, fl.dim))
    body[:] = body_acceleration(fl, state.ground_motion, t)
    rotation = state.tank_rotation
    if rotation is not None:
        from ..frame_rotation import frame_accelerations

        frame_accelerations(rotation, np.asarray(fl.gravity, float), f["position"], f["velocity"], t, body)
    return body


def _mirror_kernel(state, p, body, curved_tangent, acc):
    """``wall_pressure_acceleration`` on this step's sheets; returns the per-sheet forces (N).
    ``body`` (m/s^2): one vector for every particle, or (N, dim) one each."""
    wc = sheets(state)
    f = state.fluid
    if body.ndim == 1:
        body = np.ascontiguousarray(np.broadcast_to(body, (f.count, f.dim)))
    fl = context(state).fl
    T = state.wall_tables
    dist, normal, _, _ = _views(f, f.dim)
    force = np.zeros_like(wc.force)
    wall_pressure_acceleration(fl.h, p, f["density"], f["mass"], wc.count, dist, normal, wc.G, wc.Z, body,
                               T.q0, T.dq, T.z, T.mnn, T.mtt, T.support_ratio, curved_tangent,
                               wc.corner_overlap,
                               *state.wall_quadrant_tables.moments(), acc, force)
    return force


def mirror_pressure(state, body, curved_tangent, acc) -> None:
    """The mirror fluid's pressure force into ``acc`` (m/s^2) and its reaction into the wall loads."""
    wc = sheets(state)
    force = _mirror_kernel(state, state.fluid["pressure"], body, curved_tangent, acc)
    wc.force += force
    _scatter(state, wc, force)


def mirror_moment(state, curved_tangent) -> np.ndarray:
    """(n, dim, dim) the hydrostatic mirror's moment tensor M_w per particle (dimensionless): its
    acceleration is M_w b, linear in b, so column d is that acceleration for b = e_d and p = 0."""
    f = state.fluid
    dim = f.dim
    out = np.zeros((f.count, dim, dim))
    p0 = np.zeros(f.count)
    for d in range(dim):
        e = np.zeros(dim)
        e[d] = 1.0
        col = np.zeros((f.count, dim))
        _mirror_kernel(state, p0, e, curved_tangent, col)
        out[:, :, d] = col
    return out


@register
class WallPressure(Effect):
    """Pressure of the mirror fluid behind the wall: 2 (p/rho) G n per sheet, and its reaction on the wall."""

    name = "wall_pressure"
    phase = "forces"
    needs = ("fluid",)
    requires = ("wall_weight",)
    parameters = {"mirror": Choice(default="hydrostatic", choices=("hydrostatic", "particle"),
                                   doc="pressure of the mirror fluid behind the wall: the particle's own "
                                       "plus the hydrostatic rise with depth (gravity and base "
                                       "excitation), or the particle's own only (Harada et al. 2007)"),
                  "curved_tangent": Bool(default=False,
                                         doc="the mirror's tangential moment follows the wall curvature "
                                             "(M_tt = -Z(d, kappa) along a cylinder's axis); off: the flat "
                                             "wall's")}
    fields = {"fluid": {"acceleration": "dim", "pressure": 1, "density": 1, "mass": 1}}

    def run(self, state, t, dt):
        fl = context(state).fl
        if self.params["mirror"] == "particle":
            body = np.zeros(fl.dim)
        else:
            body = body_accelerations(state, t)
        mirror_pressure(state, body, self.params["curved_tangent"], state.fluid["acceleration"])


@register
class WallViscosity(Effect):
    """Morris no-slip viscous term against the wall moving with its vertex velocities."""

    name = "wall_viscosity"
    phase = "forces"
    needs = ("fluid",)
    requires = ("wall_weight",)
    parameters = {"alpha": Float(default=0.0, min=0.0,
                                 doc="artificial part: adds alpha c0 h / (2 (dim + 2)) to the fluid's nu"),
                  "mirror_velocity": Choice(default="wall", choices=("wall", "extrapolated"),
                                            doc="velocity of the mirror fluid behind the wall: the wall's, or "
                                                "extrapolated linearly through it (Morris 1997; no slip)")}
    fields = {"fluid": {"acceleration": "dim", "velocity": "dim", "mass": 1}}

    def setup(self, state):
        fl = context(state).fl
        self.beta = (wt.extrapolation_table(fl.kernel.name, fl.dim) if self.params["mirror_velocity"] == "extrapolated"
                     else MIRROR_AT_WALL_VELOCITY)

    def nu(self, state) -> float:
        fl = context(state).fl
        alpha = self.params["alpha"]
        # without an artificial part no sound speed is needed (the projection has none)
        return fl.nu + (alpha * fl.c0 * fl.h / (2.0 * (fl.dim + 2)) if alpha > 0 else 0.0)

    def run(self, state, t, dt):
        wc = sheets(state)
        f = state.fluid
        dist, _, wvel, _ = _views(f, f.dim)
        force = np.zeros_like(wc.force)
        wall_viscous_acceleration(self.nu(state), f["velocity"], f["mass"], wc.count, wvel, wc.N,
                                  context(state).fl.h, dist, *self.beta, f["acceleration"], force)
        wc.force += force
        _scatter(state, wc, force)

    def max_time_step(self, state):
        # Morris et al. 1997 eq. 10 with the same raw-limit convention as laminar_viscosity
        # (0.5 h^2/nu raw, times time.cfl = 0.25 gives 0.125 h^2/nu)
        nu = self.nu(state)
        h = context(state).fl.h
        return 0.5 * h * h / nu if nu > 0 else float("inf")
