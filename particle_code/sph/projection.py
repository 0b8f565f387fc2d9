"""Incompressible SPH by projection (effect ``projection``): a pressure Poisson equation each step.

The second pressure scheme, next to the weakly compressible one (``tait_eos`` +
``pressure_gradient`` + ``leapfrog``), which it excludes; it needs no sound speed.  One step
from x^n, v^n (Cummins & Rudman 1999, JCP 152:584; Shao & Lo 2003, Adv. Water Res. 26:787):

1. predictor: v* = v^n + dt a*, with a* the step's body and viscous accelerations
   (the ``forces`` phase: gravity, laminar viscosity, ...; no pressure);
2. pressure Poisson equation (Morris 1997 Laplacian, rho = rho0)::

       lap p_i = sum_j 2 V_j (p_i - p_j) F_ij r^2/(r^2 + 0.01 h^2) = rho0 S_i

   with the source term chosen in the case (``source_term``):

   - ``"velocity_divergence"``: S = div v*_i / dt (Cummins & Rudman 1999),
     div v*_i = -sum_j V_j (v*_i - v*_j) . grad_i W_ij;
   - ``"density_invariance"``: S = (1 - C*_i) / dt^2 (Shao & Lo 2003), C*_i the kernel
     sum at the predicted positions x^n + dt v* over that of a full lattice (rho*/rho0);
   - ``"mixed"``: S = div v*_i / dt + gamma (1 - C^n_i) / dt^2, the velocity-divergence
     term with the density error of the step's start relaxed at the rate ``relaxation``
     = gamma (Tanaka & Masunaga 2010, JCP 229:4279; Kondo & Koshizuka 2011, IJNMF 65:638;
     gamma = 0.01 by default, the order of their values).

   The density terms aim at C = 1 only where the support is full; a particle whose
   support a free surface cuts keeps its C (its C < 1 is where it is, not a compression:
   aiming at 1 there sucked the surface layer into the one below);
3. corrector: v^{n+1} = v* - (dt/rho0) grad p, x^{n+1} = x^n + dt v^{n+1}, grad p in the
   symmetric form (``pressure_gradient``'s pair law; momentum to round-off) divided by the
   full lattice's moment m (``lattice_moment``; 0.9974 at h = 1.5 dp), so that a linear
   pressure on the lattice is exact.  The renormalised difference form (Bonet & Lok 1999),
   exact for a linear pressure on any packing, was tried and blew the column at rest up
   within 1 s (it is not the adjoint of the divergence: the step does not conserve energy).

Free surface (``free_surface``):

- ``"mirror"`` (default): every particle is an unknown.  Where a free surface cuts a
  particle's support (void weight C_full - C above ``MIRROR_MIN_VOID``), the void is
  filled with the odd mirror of its pressure about the surface, p(s) = p_i (1 - s.n/d_i),
  so that p = 0 on the surface itself: d_i from the void weight by the flat table of the
  lattice (``wall_tables.lattice_wall_tables``: void particles at (j + 1/2) dp past the
  surface, exact for a lattice row), n_i from the gradient of C.  Its Laplacian row gains
  p_i |m_i| / d_i (m_i = sum_j c_ij (x_j - x_i), the void's moment being -m_i), and its
  pressure force the difference between the odd mirror and the symmetric form's implicit
  void p = -p_i (``add_surface_mirror``).  Hydrostatic pressure is then exact on the
  lattice to round-off, surface particles included.  A particle with at most half a
  support of liquid (kernel sum C <= ``SPRAY_KERNEL_SUM`` = 0.5: on or past any plane
  through the liquid, a film, a jet's tip, spray) is held at p = 0, the mirror's value on
  the surface: as an unknown its row, a few wall or fluid neighbours and a small mirror
  term, was nearly singular;
- ``"dirichlet"`` (the thesis's): p = 0 on the particles whose kernel sum C^n
  (``free_surface.surface_sums``) is below ``free_surface_threshold`` (0.95-0.97).  The
  surface then sits on the top particle row, dp/2 below the liquid's surface: the column
  comes out dp/(2H) short (2.5 % at H/dp = 20), and the cut supports of the rows below
  the flagged one leave the surface layer out of balance.
- neither (liquid filling a closed or periodic domain, the Couette flow): nothing sets the pressure's
  level and the system is singular; one particle (the fullest support's first) is held at p = 0.

Particle walls (``particle_walls``) are unknowns of the same system: each wall particle's
row is Adami et al.'s (2012) extrapolation with the acceleration the wall must give the
fluid, (v*_f - v_w)/dt in place of g - a_w (the projection's Neumann condition
dp/dn = rho0 (v* - v_w) . n / dt; = rho0 g . n for liquid at rest):

    p_w sum_f W_wf - sum_f W_wf p_f = rho0 sum_f W_wf (v*_f - v_w)/dt . (x_w - x_f),

and the divergence of v* sees the wall particles with v* extrapolated to them (the wall
rows carry the flux; with v_w there it counted twice: the column came out 1.5 x
hydrostatic).  A wall cannot pull the liquid: a wall particle whose extrapolated
pressure is negative (above the free surface, or where the liquid leaves the wall) is
dry: held at p = 0 and left out of the fluid's sums (its volume taken as 0), so that the
liquid there sees air.  The step solves again while the set changes (at most
``MAX_WALL_PASSES`` solves; 2.4 a step in the dam break): with the set one step late, or
late only for the walls drying, the dam break blew up at the wall impact.  Without it the dry wall above the column's surface drew the liquid
up (corner speeds 0.09 m/s after 2 s).  The wall rows make the system unsymmetric
(BiCGSTAB or GMRES; CG only without particle walls; a BiCGSTAB that breaks down hands
over to GMRES from its best iterate).

Wall-weight walls (``wall_weight``: triangle patches, segments in 2D; the tables of
``wall_tables``, the sheets of ``wall_sheets``) are no unknowns.  Behind each of a particle's
wall sheets k (distance d_k, normal n_k into the liquid, wall velocity v_w,k; weight Z_k,
gradient G_k, mirror moment M_k) lies mirror liquid of density rho0 at the particle's own
pressure extrapolated with the acceleration the wall must give it,

    p_j = p_i + rho0 a_i . (x_j - x_i),   a_i . n_k = (v*_i - v_w,k) . n_k / dt   on every sheet

(the Neumann condition; where two or three sheets meet a Gram solve, ``mirror_acceleration``),
its components along the walls those of g - a_ground (+ a turning tank's inertial terms,
``wall_weight.body_accelerations``): the tangential part of (v* - v_w)/dt is the slip over dt,
not a pressure gradient.  For liquid at rest a_i = g: ``wall_pressure``'s hydrostatic mirror.

- Laplacian row i: the mirror's part sum_mirror c_ij (p_i - p_j) = -rho0 a_i . sum_mirror c_ij
  (x_j - x_i) holds no unknown and goes to the right-hand side.  sum_mirror c_ij (x_j - x_i) =
  -2 sum_k L_k n_k with L_k = G_k + the share of the regularisation r^2/(r^2 + 0.01 h^2) (2-4 %
  of G within a spacing of the wall at h = 2 dp, on the tables' wall lattice,
  ``poisson_walls.flux_correction``; left out, the column's Neumann flux came out that much
  short), so the row is sum_j c_ij (p_i - p_j) = -rho0 S_i - 2 rho0 sum_k L_k a_i . n_k (at the
  floor at rest a_i . n = -g: the pressure rises towards the floor).  The mirror's moment is in
  m_i of the free-surface term.
- Source: the mirror moves with v*_i (no jump at the wall: the Neumann term carries the flux,
  as v* extrapolated to wall particles does), so its part of div v* is 0 and its weight at the
  predicted positions Z; the kernel sums C and C* count Z (``free_surface.surface_sums``), else
  every particle next to a wall looked compressed, or like a free-surface particle.
- Corrector: -grad p / rho0 gains the mirror's 2 (p_i/rho0) G_k n_k + M_k a_i per sheet
  (``wall_terms.wall_pressure_acceleration`` with body = a_i), divided by the lattice moment m like
  the fluid's symmetric part (with the lattice tables the two together balance g on the
  lattice at rest), its reaction scattered to the wall vertices (``state.wall_loads``, the
  coupling's load; ``state.wall_sph.force``).
- Creases: the quadrant behind two orthogonal sheets counted once (``wall_terms``; its share of
  the regularisation too, ``quadrant_flux_correction``); in 3D the octant behind three (a box
  corner) added back as a lattice sum (``poisson_walls._octant``; without it the corner
  particles' force was 0.6 g off and the whole column's slope 3 %).
- A wall cannot pull: mirror liquid in tension is air.  A sheet whose mirror pressure at the wall
  point, p_i - rho0 d_k (v*_i - v_w,k) . n_k / dt, is negative is dry: its weight, gradient and
  moment are out, and the particle sees a void there (the free-surface mirror).  Along a wet
  sheet the mirror pressure falls to 0 at delta = p_w / (rho0 |a_t|) along -a_t
  (``poisson_walls.sheet_cuts``): beside a side wall under a free surface the mirror would
  count the dry wall above the water as liquid (the column's corner particles then moved at
  0.03-0.06 sqrt(gH)); the quadrant behind the wall and past that line is air (the quadrant
  tables; with two sheets' quadrants along one edge, their shared octant counted once), and
  the void's distance is read with it.  Where the liquid leaves a wall ((v*_i - v_w,k) . n_k / dt
  at least |a_t|) the mirror pressure falls with depth instead, to 0 at e = p_i dt / (rho0
  (v*_i - v_w,k) . n_k):
  the mirror past that depth is air, a flat sheet at e taken off (a slab).  So no wet mirror
  liquid is in tension and every wall force on a particle pushes (measured in the column leaving
  a wall at 0.15 m/s).  The solve repeats while the dry sheets change or a quadrant's or slab's
  edge moves by more than ``CUT_TOLERANCE`` h (at most ``MAX_WALL_PASSES``).  First
  guess: the last step's pressure, at a run's first solve the quadrants past the free surface
  from the kernel sums (``surface_cuts``, exact at rest).  The column's slow corner mode grows
  from what the first steps leave: from p = 0 with three passes 5e-2 sqrt(gH) at 2 s, with that
  guess 4e-6; with the kernel-sum quadrants in every solve (no pressure) it grew to 6e-4.  In the
  dam break the quadrants do not settle within the passes (2.9 solves a step); no particle leaves
  through the impact, but from 0.82 s one at the foot of the far wall sits 3e-5 m (dp/300)
  behind it, the tables' weights past the wall (to d = -h) holding it there: nothing but the
  approximate projection keeps a particle off a wall, no repulsion.
- ``wall_pressure`` is refused (the corrector is the walls' pressure: with it the mirror counted
  twice), so is ``wall_repulsion`` (a spring in the predictor that the Neumann condition takes
  back out; its default stiffness needs a sound speed, its time-step limit would set the step).
  ``wall_viscosity`` is a predictor force like ``laminar_viscosity`` (the schema asks for a sound
  speed for its artificial part: give one and alpha = 0).  Without it the walls are free-slip.

The matrix is assembled in CSR by a numba kernel over the step's pair lists and solved
by scipy (``pressure_poisson``, ``linear_solve``) with a Jacobi or an algebraic-multigrid
preconditioner (pyamg, Ruge-Stuben, set up for each solve), warm-started from the last
pressure.  A solve that does not reach ``tolerance`` (relative residual ||b - A p|| / ||b||)
in ``max_iterations`` ends the run with the step and the residual.  Each solve's iterations and residual are on ``state.pressure_solve`` (probe kind
``pressure_solve``), with the seconds spent in the predictor, assembly, solve and corrector.

Time step (raw, times ``time.cfl``): min(h / |v|max, sqrt(h / |a*|max), h / sqrt(|g| D)) (CFL,
force and surface-wave limits; no sound speed), with ``laminar_viscosity``'s 0.5 h^2/nu beside
it.  The third is the CFL of the long surface gravity wave over the liquid's depth D (its extent
along gravity, ``surface_wave_step``): the fastest signal of a liquid at rest, where the first
limit is void; without it a column at rest broke up once h < cfl^2 D (the 2D box at dp = 0.005 m:
max speed 1.4 sqrt(gD) by 0.2 s; ``tests/hard_cases/test_projection_rest.py``).
Units: Pa, m/s, s.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse
from numba import njit

from scene.effects import Effect, register
from scene.schema import Bool, Choice, Float

from .consistent_pressure import flat_distance
from .continuity import continuity_pair
from .free_surface import surface_sums
from .kernels import shape_w
from .neighbour_search import context
from .pair_engine import SCALAR, PairTerm, pair_law, sum_pairs
from .pairs import kernel_args, relative
from .particle_walls import velocity_sum_pair, weight_pair
from .pressure_gradient import pressure_pair
from .linear_solve import SOLVER_PARAMETERS, SolveRecord, check_converged, solve_system
from .poisson_walls import SURFACE_CUT_COS, flux_correction, quadrant_flux_correction, surface_cuts
from .projection_sheets import SheetTerms, WallSheets
from .pressure_poisson import assemble_poisson, extrapolate_walls
from .sums import volume_gradient, volume_moment, volume_weight
from . import wall_tables as wt
from .wall_weight import _scatter

SOURCE_TERMS = ("velocity_divergence", "density_invariance", "mixed")
MAX_WALL_PASSES = 3        # solves of a step while the set of dry walls (particles, sheets, quadrants) changes
MIN_SURFACE_DISTANCE = 0.25     # dp: the nearest a particle's free surface is taken to be
MIRROR_MIN_VOID = 1e-3     # void weight (of a full support's) from which a particle gets the surface mirror
SPRAY_KERNEL_SUM = 0.5     # kernel sum (of a full support's) at or below which a particle is spray: p = 0


@dataclass
class PressureSystem:
    """What the corrector needs from the solve: the kernel arguments, the wall masses with the dry ones 0, each
    particle's distance to the free surface (0: full support), the wall sheets' terms (None without them)."""

    kernel: tuple
    wall_mass: np.ndarray | None
    void_distance: np.ndarray
    sheet_terms: SheetTerms | None = None


@pair_law(SCALAR)
def approach_pair(i, j, dx, dy, dz, r2, r, W, F, a):
    """max(0, m_j (v_i - v_j) . x_ij F) (kg/(m^3 s)): the continuity term of a dry wall particle, counted only
    while the liquid closes in on it; a = (v, v of the walls, m of the walls)."""
    v, vs, ms = a
    wx, wy, wz = relative(v, i, vs, j)
    return max(0.0, ms[j] * F * (wx * dx + wy * dy + wz * dz))


def wall_velocity(ctx, b, v_star, x) -> np.ndarray:
    """v* extrapolated to the wall particles (Shepard; m/s): the divergence sees no jump at the wall, whose
    flux the wall rows carry."""
    sums = {"w": np.zeros(b.count), "v": np.zeros((b.count, x.shape[1]))}
    sum_pairs(ctx, b["position"], x, ctx.bf, [PairTerm(weight_pair, "w", ()),
                                              PairTerm(velocity_sum_pair, "v", (v_star,))], sums)
    w = sums["w"][:, None]
    return np.divide(sums["v"], w, out=np.zeros_like(sums["v"]), where=w > 0)


@njit(cache=True)
def surface_distance(void, q0, dq, ztab, h, min_void, min_distance):
    """Distance (m) to the free surface of the particles whose void weight C_full - C exceeds ``min_void``, from
    the flat table of the void's weight against distance, at least ``min_distance`` (0 elsewhere).  The floor
    is for a particle with more than half its support empty (a splash, a thin jet), where the flat table
    reads a negative distance: without a mirror term such a particle had only its wall neighbours' rows
    and the system was singular (the dam break at the wall impact)."""
    out = np.zeros(void.shape[0])
    for i in range(void.shape[0]):
        if void[i] > min_void:
            out[i] = max(h * flat_distance(void[i], q0, dq, ztab), min_distance)
    return out


@njit(cache=True, fastmath=True)
def predict(v, a, dt, out):
    """out = v + dt a (m/s); returns max |a|^2."""
    amax = 0.0
    for i in range(v.shape[0]):
        sa = 0.0
        for k in range(v.shape[1]):
            out[i, k] = v[i, k] + dt * a[i, k]
            sa += a[i, k] * a[i, k]
        amax = max(amax, sa)
    return amax


@njit(cache=True, fastmath=True)
def correct_and_drift(x, v, v_star, ap, dt, origin, period):
    """v = v* + dt a_p; x += dt v; wrap periodic axes.  Returns max |v|^2."""
    vmax = 0.0
    for i in range(x.shape[0]):
        s = 0.0
        for k in range(x.shape[1]):
            v[i, k] = v_star[i, k] + dt * ap[i, k]
            x[i, k] += dt * v[i, k]
            if period[k] > 0.0:
                x[i, k] = origin[k] + (x[i, k] - origin[k]) % period[k]
            s += v[i, k] * v[i, k]
        vmax = max(vmax, s)
    return vmax


def lattice_moment(fl) -> float:
    """m of a full support on the fluid's lattice, sum_j V_j grad_i W_ij (x) (x_j - x_i) = m I (dimensionless;
    1 for the continuous integral, 0.9974 for Wendland C2 at h = 1.5 dp).  The symmetric form's gradient of a
    linear pressure is m grad p: divided by m, the column at rest balances gravity exactly on the lattice."""
    n = int(np.ceil(fl.support / fl.dp)) + 1
    ax = np.arange(-n, n + 1) * fl.dp
    grid = np.stack(np.meshgrid(*([ax] * fl.dim), indexing="ij"), axis=-1).reshape(-1, fl.dim)
    r = np.linalg.norm(grid, axis=1)
    fac = np.array([fl.kernel.fac[fl.dim](float(ri), fl.h) if ri > 0 else 0.0 for ri in r])
    return float(-(fl.dp ** fl.dim) * np.sum(fac * grid[:, 0] ** 2))


@njit(cache=True)
def add_surface_mirror(p, void_distance, grad_c, moment, inv_rho0, m_full, acc):
    """The symmetric form's void is the mirror -p_i; the PPE's is the odd mirror p_i (1 - s.n/d) (p = 0 on the
    surface): acc_i += p_i/rho0 [2 grad C_i + (m_full I - M_i) n_i / d_i], n_i = -grad C_i / |grad C_i|, for
    the particles whose support the surface cuts (void_distance > 0; m/s^2; before the division by m_full).
    From sum_void V grad W = -grad C and sum_void V grad W (x) s = m_full I - M (a full support's moment)."""
    n, dim = acc.shape
    for i in range(n):
        d = void_distance[i]
        if d <= 0.0:
            continue
        gn = 0.0
        for a in range(dim):
            gn += grad_c[i, a] * grad_c[i, a]
        if gn == 0.0:
            continue
        gn = np.sqrt(gn)
        for a in range(dim):
            t = 2.0 * grad_c[i, a]
            for e in range(dim):
                t += ((m_full if a == e else 0.0) - moment[i, a, e]) * (-grad_c[i, e] / gn) / d
            acc[i, a] += p[i] * inv_rho0 * t


def surface_wave_step(position, gravity, h: float) -> float:
    """h / sqrt(|g| D) (s): the CFL limit of the long surface gravity wave, sqrt(g D) m/s, over the
    liquid's depth D (m), its extent along ``gravity`` (m/s^2); inf without gravity or fluid."""
    g = float(np.linalg.norm(gravity))
    if g == 0.0 or len(position) == 0:
        return np.inf
    height = position @ (-np.asarray(gravity) / g)
    depth = float(height.max() - height.min())
    return h / np.sqrt(g * max(depth, h))


@register
class Projection(Effect):
    """Projection ISPH: predictor, pressure Poisson equation, corrector (the fluid's integrator)."""

    name = "projection"
    phase = "integrate"
    one_rank = True
    needs = ("fluid",)
    requires = ("fluid_neighbours",)
    excludes = ("leapfrog", "tait_eos", "pressure_gradient", "continuity_density", "delta_sph",
                "consistent_pressure_gradient", "artificial_viscosity", "wall_pressure", "wall_repulsion")
    parameters = {
        "source_term": Choice(default="mixed", choices=SOURCE_TERMS,
                              doc="right-hand side of the pressure Poisson equation (module docstring)"),
        "relaxation": Float(default=0.01, min=0.0, max=1.0,
                            doc="gamma of the mixed source term: the share of the density error of the step's "
                                "start corrected per step"),
        "free_surface": Choice(default="mirror", choices=("dirichlet", "mirror"),
                               doc="dirichlet: p = 0 on the flagged particles (the thesis); mirror: every particle "
                                   "an unknown, the cut part of its support filled by the odd mirror of its "
                                   "pressure about the surface (p = 0 on it), the surface distance from the kernel sum"),
        "free_surface_threshold": Float(default=0.95, positive=True, max=1.0,
                                        doc="the free-surface particles: kernel sum over a full lattice's below this "
                                            "(the thesis: 0.95-0.97); dirichlet: their p = 0; both: the density "
                                            "terms hold their kernel sum instead of aiming at 1, and the "
                                            "free_surface field"),
        "negative_pressure": Choice(default="keep", choices=("keep", "zero"),
                                    doc="zero: the solved pressure's negative values set to 0 before the force "
                                        "(the liquid takes no tension; MPS practice)"),
        "curved_tangent": Bool(default=True,
                               doc="wall weights: the wall mirror's tangential moment follows the wall curvature "
                                   "(M_tt = -Z(d, kappa), exact along a cylinder's axis; wall_pressure's option); "
                                   "no effect on flat walls"),
        **SOLVER_PARAMETERS,
    }
    fields = {"fluid": {"position": "dim", "velocity": "dim", "acceleration": "dim", "pressure": 1,
                        "density": 1, "free_surface": 1, "kernel_sum": 1}}

    def setup(self, state):
        fl = context(state).fl
        self.full = wt.lattice_sum(fl.kernel.name, fl.dim, round(fl.h / fl.dp, 12))
        # the void behind a free surface on the fluid's lattice (void particles at (j + 1/2) dp past the
        # surface): a lattice row's distance comes out exact (the continuous tables gave +8 %, and the
        # surface particles' force 3.5 % short of gravity)
        self.moment_full = lattice_moment(fl)
        self.tables = wt.lattice_wall_tables(fl.kernel.name, fl.dim, round(fl.h / fl.dp, 12))
        self.amax = float(np.linalg.norm(fl.gravity))
        self.vmax = 0.0
        self.flux = None
        self.solved = False     # a pressure solved in this run: the wall sheets' first guess
        if "wall_weight" in state.case["effects"]:
            # the Laplacian's regularisation behind a flat wall on the wall tables' grid (flux_correction)
            T = wt.wall_tables(fl.kernel.name, fl.dim)
            code, _, fscale, inv_h = kernel_args(fl)
            qs = T.q0 + T.dq * np.arange(T.z.size)
            O = wt.quadrant_tables(fl.kernel.name, fl.dim)
            oqs = O.q0 + O.dq * np.arange(O.z.shape[0])
            eta2 = 0.01 * fl.h * fl.h
            self.flux = (T.q0, T.dq, flux_correction(code, fscale, inv_h, eta2, fl.dp, fl.dim, fl.support, qs, fl.h),
                         quadrant_flux_correction(code, fscale, inv_h, eta2, fl.dp, fl.dim, fl.support, oqs, fl.h))
        state.pressure_solve = SolveRecord(tolerance=self.params["tolerance"],
                                          parts=("predictor", "assembly", "solve", "corrector"))

    def run(self, state, t, dt):
        ctx = context(state)
        fl, f, rec = ctx.fl, state.fluid, state.pressure_solve
        clock = time.perf_counter()
        v = f["velocity"]
        v_star = np.empty_like(v)
        a2 = predict(v, f["acceleration"], dt, v_star)
        self.amax = float(np.sqrt(a2))
        b = ctx.boundary.ensure(state) if ctx.boundary is not None else None
        # the same in every solve of the step (v* does not change between them)
        v_extrapolated = None if b is None else wall_velocity(ctx, b, v_star, f["position"])
        ws = None if self.flux is None else WallSheets(state, t, v_star, dt, self.flux, self.solved)
        rec.seconds["predictor"] += time.perf_counter() - clock
        dry = np.zeros(0, dtype=np.bool_) if b is None else self.dry_walls(b)
        for _ in range(MAX_WALL_PASSES):
            system = self.solve_pressure(state, ctx, b, ws, v_star, v_extrapolated, dt, dry)
            changed = False
            if b is not None:
                would_be = extrapolate_walls(*system.kernel, f["position"], b["position"], ctx.period,
                                             ctx.bf.start, ctx.bf.pairs, f["pressure"], fl.rho0, v_star,
                                             b["velocity"], dt)
                b["solved_pressure"][:] = would_be
                # the walls that would pull on the liquid are dry, the others wet: solve again until the set holds
                now_dry = would_be < 0.0
                changed = not np.array_equal(now_dry, dry)
                dry = now_dry
            if ws is not None:
                changed = ws.update(f["pressure"]) or changed
            if not changed:
                break
        self.solved = True
        clock = time.perf_counter()
        ap = self.pressure_acceleration(state, ctx, f, b, system, ws)
        v2 = correct_and_drift(f["position"], v, v_star, ap, dt, fl.periodic_origin, fl.period)
        self.vmax = float(np.sqrt(v2))
        rec.seconds["corrector"] += time.perf_counter() - clock

    def solve_pressure(self, state, ctx, b, ws, v_star, v_extrapolated, dt, dry) -> "PressureSystem":
        """Assemble and solve the pressure system with the wall particles ``dry`` held at p = 0 and left out of
        the fluid's sums, and the wall sheets ``ws`` (``WallSheets``, None without wall weights) over their wet
        set; the pressures go into the fluid's (and walls') ``pressure``.  ``v_extrapolated``: v*
        extrapolated to the wall particles (``wall_velocity``; None without walls)."""
        fl, f, rec, P = ctx.fl, state.fluid, state.pressure_solve, self.params
        clock = time.perf_counter()
        x = f["position"]
        n = x.shape[0]
        wall_mass = np.where(dry, 0.0, b["mass"]) if b is not None else None
        conc, _ = surface_sums(state, wall_mass)
        terms = None
        if ws is not None:
            conc, terms = self.sheet_surface(ctx, f, b, ws, wall_mass, conc, dt)
        surface = conc < P["free_surface_threshold"]
        if P["free_surface"] == "mirror":
            void_distance = surface_distance(self.full * (1.0 - conc), self.tables.q0, self.tables.dq,
                                             self.tables.z, fl.h, MIRROR_MIN_VOID * self.full,
                                             MIN_SURFACE_DISTANCE * fl.dp)
            dirichlet = conc <= SPRAY_KERNEL_SUM      # spray: p = 0 (module docstring)
        else:
            void_distance = np.zeros(n)
            dirichlet = surface.copy()
        if not dirichlet.any() and not np.any(void_distance > 0.0):
            # liquid filling a closed (or periodic) domain: no free surface sets the pressure's level and the
            # system is singular (BiCGSTAB diverged at the first step of the Couette flow); one particle, the
            # first of the fullest support, is held at p = 0
            dirichlet[np.argmax(conc)] = True
        f["free_surface"][:] = surface
        f["kernel_sum"][:] = conc   # the density stays rho0: surface_sums reads the volumes m / rho
        source = self.source(state, ctx, b, wall_mass, terms, v_star, v_extrapolated, conc, void_distance, dt)
        now = time.perf_counter()
        rec.seconds["predictor"] += now - clock
        clock = now

        kernel = kernel_args(fl)
        if b is None:
            xb, wall_volume, v_wall = np.zeros((0, fl.dim)), np.zeros(0), v_star
            fb = (np.zeros(n + 1, dtype=np.int64), np.zeros(0, dtype=np.int64))
            bf = (np.zeros(1, dtype=np.int64), np.zeros(0, dtype=np.int64))
        else:
            xb, wall_volume, v_wall = b["position"], wall_mass / fl.rho0, b["velocity"]
            fb, bf = (ctx.fb.start, ctx.fb.pairs), (ctx.bf.start, ctx.bf.pairs)
        sheet_moment, sheet_rhs = (np.zeros((n, 3)), np.zeros(n)) if terms is None else (terms.moment, terms.rhs)
        indptr, indices, data, rhs = assemble_poisson(
            *kernel, 0.01 * fl.h * fl.h, x, xb, ctx.period, ctx.ff.start, ctx.ff.pairs, *fb, *bf,
            f["mass"] / fl.rho0, wall_volume, dirichlet, void_distance, dry, source, fl.rho0, v_star, v_wall, dt,
            sheet_moment, sheet_rhs)
        size = n + xb.shape[0]
        A = scipy.sparse.csr_matrix((data, indices, indptr), shape=(size, size))
        now = time.perf_counter()
        rec.seconds["assembly"] += now - clock
        clock = now

        x0 = np.concatenate([f["pressure"], b["pressure"] if b is not None else np.zeros(0)])
        x0[:n][dirichlet] = 0.0
        p, its, res = solve_system(A, rhs, x0, P["solver"], P["preconditioner"], P["tolerance"], P["max_iterations"])
        rec.add(its, res, size)
        rec.surface = int(surface.sum())
        rec.seconds["solve"] += time.perf_counter() - clock
        check_converged(rec, P, state, "projection: the pressure Poisson solve",
                        "raise effects.projection.max_iterations, use preconditioner = \"amg\" or reduce time.cfl")
        if P["negative_pressure"] == "zero":
            p = np.maximum(p, 0.0)
        f["pressure"][:] = p[:n]
        if b is not None:
            b["pressure"][:] = p[n:]
            b["density"][:] = fl.rho0
        return PressureSystem(kernel, wall_mass, void_distance, terms)

    def sheet_surface(self, ctx, f, b, ws, wall_mass, conc, dt):
        """(C, SheetTerms) with the wall sheets' mirror over the wet sheets less their dry quadrants; ``conc`` from
        ``surface_sums`` (every sheet's whole weight in it).  The run's first solve takes the quadrants past the
        free surface (``poisson_walls.surface_cuts``), every later one ``ws.update``'s."""
        fl = ctx.fl
        whole = ws.terms(dt, *ws.no_cuts())
        conc = conc + (whole.Z - f["wall_weight"]) / self.full      # a dry sheet is air
        if ws.cut is None:
            x = f["position"]
            sums = {"g": np.zeros((f.count, fl.dim))}
            sum_pairs(ctx, x, x, ctx.ff, [PairTerm(volume_gradient, "g", (f["mass"] / fl.rho0,))], sums)
            if b is not None:
                sum_pairs(ctx, x, b["position"], ctx.fb, [PairTerm(volume_gradient, "g", (wall_mass / fl.rho0,))],
                          sums)
            ws.cut, ws.cut_dir, ws.slab = ws.no_cuts()
            T = self.tables
            surface_cuts(self.full * (1.0 - conc), sums["g"] + whole.grad, ws.wc.count, ws.dist, ws.normal, ws.wet,
                         fl.h, T.q0, T.dq, T.z, MIRROR_MIN_VOID * self.full, MIN_SURFACE_DISTANCE * fl.dp,
                         SURFACE_CUT_COS, *ws.quadrant.arrays(), T.support_ratio, ws.kern, ws.cut, ws.cut_dir)
        terms = ws.terms(dt, ws.cut, ws.cut_dir, ws.slab)
        return conc + (terms.Z - whole.Z) / self.full, terms

    def dry_walls(self, b) -> np.ndarray:
        """The wall particles whose pressure came out negative at the end of the last step (the first guess
        of this step's dry set)."""
        if "solved_pressure" not in b:   # the wall set's own field: it follows the set's permutations
            b.add("solved_pressure", unit="Pa")
        return b["solved_pressure"] < 0.0

    def pressure_acceleration(self, state, ctx, f, b, system, ws) -> np.ndarray:
        """-grad p / rho0 (m/s^2) of the solved pressure: the symmetric form over m_full, with the wall sheets'
        mirror (its reaction to the wall loads) and the surface particles' mirror (``add_surface_mirror``)."""
        fl = ctx.fl
        wall_mass, void_distance = system.wall_mass, system.void_distance
        x, p = f["position"], f["pressure"]
        n, dim = x.shape
        pr = p / fl.rho0 ** 2
        mirror = self.params["free_surface"] == "mirror"
        sums = {"a": np.zeros((n, dim)), "g": np.zeros((n, dim)), "m": np.zeros((n, dim, dim))}
        sources = [(x, ctx.ff, pr, f["mass"])]
        if b is not None:
            sources.append((b["position"], ctx.fb, b["pressure"] / fl.rho0 ** 2, wall_mass))
        for xs, pairs, prs, ms in sources:
            terms = [PairTerm(pressure_pair, "a", (pr, prs, ms))]
            if mirror:
                terms += [PairTerm(volume_gradient, "g", (ms / fl.rho0,)), PairTerm(volume_moment, "m", (ms / fl.rho0,))]
            sum_pairs(ctx, x, xs, pairs, terms, sums)
        if ws is not None:
            curved = self.params["curved_tangent"]
            acc, force = ws.acceleration(p, system.sheet_terms, f["mass"], curved)
            sums["a"] += acc
            force /= self.moment_full
            ws.wc.force += force
            _scatter(state, ws.wc, force)
            if mirror:
                st = system.sheet_terms
                sums["g"] += st.grad
                sums["m"] += ws.moment_tensor(st, f["mass"], curved)
        if mirror:
            add_surface_mirror(p, void_distance, sums["g"], sums["m"], 1.0 / fl.rho0, self.moment_full, sums["a"])
        return sums["a"] / self.moment_full

    def source(self, state, ctx, b, wall_mass, sheet_terms, v_star, v_extrapolated, conc, void_distance,
               dt) -> np.ndarray:
        """S_i of the chosen source term (1/s^2); rho0 S is the Laplacian's right-hand side (Pa/m^2).

        The density terms aim at C = 1 where the support is full and, where a free surface cuts it, at no
        change in the step (a surface particle's C < 1 is where it is, not a compression).  Wet wall particles
        enter with v* extrapolated to them (their flux is in the wall rows), dry ones with their own velocity
        and only while the liquid closes in on them: a dry wall takes no pressure but is no less solid, and
        liquid moving onto it is a compression (left out, liquid in tension next to a dry wall went through
        it: 18 particles by 2 s in the dam break), liquid moving off it no expansion (the column at rest's
        surface next to the dry wall above it then fell away under the gravity step)."""
        fl, f = ctx.fl, state.fluid
        kind, gamma = self.params["source_term"], self.params["relaxation"]
        x, m = f["position"], f["mass"]
        interior = (void_distance == 0.0) & (conc >= self.params["free_surface_threshold"])
        target = np.where(interior, 1.0, conc)
        if b is not None:
            dry = wall_mass == 0.0
            vb = np.where(dry[:, None], b["velocity"], v_extrapolated)
            dry_mass = np.where(dry, b["mass"], 0.0)
        if kind == "density_invariance":
            x_star = x + dt * v_star
            vol = m / fl.rho0
            sums = {"c": vol * (kernel_args(fl)[1] * shape_w(fl.kernel.code, 0.0)), "dry": np.zeros(f.count),
                    "dry_star": np.zeros(f.count)}
            sum_pairs(ctx, x_star, x_star, ctx.ff, [PairTerm(volume_weight, "c", (vol,))], sums)
            closing = 0.0
            if b is not None:
                xb_star = b["position"] + dt * vb
                sum_pairs(ctx, x_star, xb_star, ctx.fb, [PairTerm(volume_weight, "c", (wall_mass / fl.rho0,)),
                                                         PairTerm(volume_weight, "dry_star", (dry_mass / fl.rho0,))],
                          sums)
                sum_pairs(ctx, x, b["position"], ctx.fb, [PairTerm(volume_weight, "dry", (dry_mass / fl.rho0,))],
                          sums)
                closing = np.maximum(sums["dry_star"] - sums["dry"], 0.0)   # moving off a dry wall: no expansion
            if sheet_terms is not None:
                # the wet mirror moves with the particle: its weight is the step's start's
                sums["c"] += sheet_terms.Z
                closing = closing + dt * sheet_terms.approach
            return (target - (sums["c"] + closing) / self.full) / (dt * dt)
        rate = {"d": np.zeros(f.count)}
        sum_pairs(ctx, x, x, ctx.ff, [PairTerm(continuity_pair, "d", (v_star, v_star, m))], rate)
        if b is not None:
            sum_pairs(ctx, x, b["position"], ctx.fb, [PairTerm(continuity_pair, "d", (v_star, vb, wall_mass)),
                                                      PairTerm(approach_pair, "d", (v_star, vb, dry_mass))], rate)
        if sheet_terms is not None:    # the wet mirror moves with v*_i: no divergence; the dry sheets approached
            rate["d"] += fl.rho0 * sheet_terms.approach
        s = -rate["d"] / (fl.rho0 * dt)
        if kind == "mixed":
            s += gamma * (target - conc) / (dt * dt)
        return s

    def max_time_step(self, state):
        fl = context(state).fl
        limits = [fl.h / self.vmax if self.vmax > 0 else np.inf,
                  np.sqrt(fl.h / self.amax) if self.amax > 0 else np.inf,
                  surface_wave_step(state.fluid["position"], fl.gravity, fl.h)]
        return float(min(limits))
