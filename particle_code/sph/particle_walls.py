"""Fixed or moving wall particles as the fluid's boundary (effect ``particle_walls``).

Layers of wall particles on a lattice of the fluid spacing (enough layers to
fill the kernel support) take part in the fluid's sums.  Their pressure is
extrapolated from the fluid each step, which balances the fluid pressure and the
body force at the wall (Adami, Hu & Adams 2012, JCP 231:7057, eq. 27)::

    p_w = max([sum_f p_f W_wf + (g - a_w) . sum_f rho_f (x_w - x_f) W_wf] / sum_f W_wf, p_b)
    rho_w = rho0 (1 + (p_w - p_b)/B)^(1/7)                          (inverse Tait; rho0 with projection)
    v~_w = 2 v_w - sum_f v_f W_wf / sum_f W_wf                       (no slip, eq. 22-23)

With Tait's equation (WCSPH) the wall pressure is held at the background p_b where the sum falls
below it: a wall pushes and never pulls (the projection has its own rule: a wall particle that would
pull on the liquid is dry, ``projection``).  Extrapolated from a film in tension (p < 0 where a thin layer drains down a wall)
it came out negative and drew fluid particles through the wall rows (measured: the 2D dam
break's film on the left wall, one particle past the first row from 0.49 s at dp = 0.01 m, two
from 0.17 s at 0.005 m; none with the clamp, ``tests/hard_cases/test_sph_violent.py``).

Pa, kg/m^3, m/s.  Continuity, pressure and artificial viscosity use the prescribed
wall velocity v_w, laminar viscosity uses v~_w.  Wall mass m = rho0 dp^dim.
Regions (``[[effects.particle_walls.regions]]``, ``shape``):

- ``"container"``: the walls around the inner box [min, max] (the fluid side),
  ``layers`` thick, open at the top unless ``open_top = false``;
- ``"block"``: a solid block [min, max] filled with wall particles (plates);
- ``"cylinder"`` (3D): the walls around an upright cylinder (``base_center``,
  ``radius``, ``height``), ``layers`` rings outside its side at R + (j + 1/2) dp
  and a ring-filled slab under its base (and over its top unless ``open_top``),
  the images of the fluid's ring fill (``setup.cylinder_rings``) across the wall.

Each region may move with a constant ``velocity`` (m/s); positions wrap on
periodic axes.  a_w = 0 (constant velocity); gravity from ``[effects.gravity]``.
"""
from __future__ import annotations

import math
import time

import numpy as np
from numba import njit

from scene.effects import Effect, register
from scene.schema import Bool, Float, Int, SectionList, Vector

from ..fields import ParticleSet
from .neighbour_search import context
from .pair_engine import SCALAR, VECTOR, PairTerm, pair_law, sum_pairs
from .setup import cylinder_rings, lattice, ring

_REGIONS = {
    "container": {"min": Vector(length="dim", unit="m", doc="inner lower corner (fluid side)"),
                  "max": Vector(length="dim", unit="m", doc="inner upper corner"),
                  "open_top": Bool(default=True, doc="no wall above the inner box")},
    "block": {"min": Vector(length="dim", unit="m"), "max": Vector(length="dim", unit="m")},
    "cylinder": {"base_center": Vector(length=3, unit="m", doc="centre of the inner base (fluid side)"),
                 "radius": Float(positive=True, unit="m", doc="inner radius"),
                 "height": Float(positive=True, unit="m", doc="height of the side wall"),
                 "open_top": Bool(default=True, doc="no wall above the cylinder")},
}


@pair_law(SCALAR, uses="W")
def weight_pair(i, j, dx, dy, dz, r2, r, W, F, a):
    """W_ij (1/m^dim): the Shepard denominator."""
    return W


@pair_law(SCALAR, uses="W")
def pressure_sum_pair(i, j, dx, dy, dz, r2, r, W, F, a):
    """(p_j + rho_j g.x_ij) W_ij (Pa/m^dim), x_ij = x_wall - x_fluid; a = (p_f, rho_f, gx, gy, gz)."""
    pf, rhof, gx, gy, gz = a
    return (pf[j] + rhof[j] * (gx * dx + gy * dy + gz * dz)) * W


@pair_law(VECTOR, uses="W")
def velocity_sum_pair(i, j, dx, dy, dz, r2, r, W, F, a):
    """v_j W_ij (m/s / m^dim); a = (v_f,).  The z component repeats y in 2D (``pairs.relative``)."""
    vf = a[0]
    k = vf.shape[1] - 1
    return vf[j, 0] * W, vf[j, 1] * W, vf[j, k] * W


@njit(cache=True, fastmath=True)
def extrapolated_state(sw, sp, sv, vw, rho0, B, background, pw, rhow, vt):
    """Adami et al. 2012 eq. 22-23, 27 from the Shepard sums: wall pressure pw (at least the background
    with Tait's B > 0), density rhow, no-slip velocity vt."""
    n, dim = vw.shape
    for i in range(n):
        if sw[i] > 0.0:
            p = sp[i] / sw[i]
            if B > 0.0:
                # WCSPH: a wall pushes, never pulls (the projection keeps its own dry walls)
                p = max(p, background)
            pw[i] = p
            # B is NaN without Tait's equation (projection): the walls keep rho0
            rhow[i] = rho0 * max(1.0 + (p - background) / B, 1e-6) ** (1.0 / 7.0) if B > 0.0 else rho0
            for q in range(dim):
                vt[i, q] = 2.0 * vw[i, q] - sv[i, q] / sw[i]
        else:
            pw[i] = background
            rhow[i] = rho0
            for q in range(dim):
                vt[i, q] = vw[i, q]


def region_particles(region: dict, layers: int, dp: float, dim: int) -> np.ndarray:
    """Wall-particle positions (m) of one region, on the lattice of spacing dp."""
    if region["shape"] == "cylinder":
        return cylinder_particles(region, layers, dp, dim)
    lo, hi = np.asarray(region["min"], float), np.asarray(region["max"], float)
    if region["shape"] == "block":
        return lattice(lo, hi, dp)
    t = layers * dp
    top = hi[-1] if region["open_top"] else hi[-1] + t
    outer_lo, outer_hi = lo - t, np.append(hi[:-1] + t, top)
    pts = lattice(outer_lo, outer_hi, dp)
    inside = np.all((pts > lo) & (pts < hi), axis=1)
    return pts[~inside]


def cylinder_particles(region: dict, layers: int, dp: float, dim: int) -> np.ndarray:
    """Wall particles (m) around an upright cylinder: side rings and base (and roof) slabs."""
    if dim != 3:
        raise ValueError(f"particle_walls: a cylinder region needs a 3D case (dimension = {dim})")
    base = np.asarray(region["base_center"], float)
    R, height, t = region["radius"], region["height"], layers * dp
    parts = [cylinder_rings(base - np.array([0.0, 0.0, t]), R + t, t, dp)]
    if not region["open_top"]:
        parts.append(cylinder_rings(base + np.array([0.0, 0.0, height]), R + t, t, dp))
    parts += [ring(base, R + (j + 0.5) * dp, k, dp) for k in range(int(np.floor(height / dp + 1e-9)))
              for j in range(layers)]
    return np.concatenate(parts)


class WallParticles:
    """The wall particles (a ParticleSet of kind "boundary") and their per-step extrapolation."""

    def __init__(self, pset: ParticleSet, fluid_constants, background: float, tait: bool):
        self.pset = pset
        self.fl = fluid_constants
        self.background = background
        # the inverse Tait equation's B, or NaN (walls at rho0) when the pressure is not Tait's (projection)
        self.B = fluid_constants.B if tait else float("nan")
        self.valid = False
        self.wall_time = 0.0
        self.moving = bool(np.any(pset["velocity"] != 0.0))

    def invalidate(self) -> None:
        self.valid = False

    def ensure(self, state) -> ParticleSet:
        """The wall particles with pressure, density and no-slip velocity extrapolated for this step."""
        if not self.valid:
            start = time.perf_counter()
            ctx, fl, b, f = state.sph, self.fl, self.pset, state.fluid
            g = [0.0, 0.0, 0.0]
            g[:fl.dim] = [float(c) for c in getattr(state, "gravity", fl.gravity)]
            sums = {"weight": np.zeros(b.count), "pressure": np.zeros(b.count),
                    "velocity": np.zeros((b.count, fl.dim))}
            terms = [PairTerm(weight_pair, "weight", ()),
                     PairTerm(pressure_sum_pair, "pressure", (f["pressure"], f["density"], *g)),
                     PairTerm(velocity_sum_pair, "velocity", (f["velocity"],))]
            sum_pairs(ctx, b["position"], f["position"], ctx.bf, terms, sums)
            extrapolated_state(sums["weight"], sums["pressure"], sums["velocity"], b["velocity"], fl.rho0, self.B,
                               self.background, b["pressure"], b["density"], b["no_slip_velocity"])
            self.valid = True
            self.wall_time += time.perf_counter() - start
        return self.pset


@register
class ParticleWalls(Effect):
    """Layers of wall particles with Adami-type pressure extrapolation (an alternative to wall weights)."""

    name = "particle_walls"
    phase = "after_step"
    needs = ("fluid",)
    requires = ("fluid_neighbours",)   # and a pressure scheme: tait_eos or projection (schema)
    parameters = {
        "layers": Int(default=None, min=1, doc="wall thickness in spacings; default: enough to cover the support"),
        "regions": SectionList(kind_key="shape", variants=_REGIONS,
                               fields={"velocity": Vector(default=None, length="dim", unit="m/s",
                                                          doc="constant wall velocity; default at rest")},
                               doc="the wall-particle regions"),
    }

    def setup(self, state):
        ctx = context(state)
        fl = ctx.fl
        layers = self.params["layers"] or int(math.ceil(fl.support / fl.dp - 1e-9))
        pos, vel = [], []
        for reg in self.params["regions"]:
            pts = region_particles(reg, layers, fl.dp, fl.dim)
            pos.append(pts)
            v = np.zeros(fl.dim) if reg["velocity"] is None else np.asarray(reg["velocity"], float)
            vel.append(np.tile(v, (len(pts), 1)))
        position = np.concatenate(pos) if pos else np.zeros((0, fl.dim))
        b = ParticleSet("boundary", len(position), fl.dim)
        b.set("position", position, unit="m")
        b.set("velocity", np.concatenate(vel) if vel else np.zeros((0, fl.dim)), unit="m/s")
        b.set("mass", np.full(len(position), fl.mass), unit="kg")
        b.add("density", fill=fl.rho0, unit="kg/m^3")
        b.add("pressure", unit="Pa")
        b.add("no_slip_velocity", "dim", unit="m/s")
        ctx.boundary = WallParticles(b, fl, fl.background_pressure, "tait_eos" in self.case["effects"])
        state.boundary = b
        self.moving = bool(np.any(b["velocity"] != 0.0))

    def run(self, state, t, dt):
        if not self.moving:
            return
        fl = state.sph.fl
        b = state.sph.boundary.pset
        x = b["position"]
        x += dt * b["velocity"]
        for k in range(fl.dim):
            if fl.period[k] > 0:
                x[:, k] = fl.periodic_origin[k] + np.mod(x[:, k] - fl.periodic_origin[k], fl.period[k])
