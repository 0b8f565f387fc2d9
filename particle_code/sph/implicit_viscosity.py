"""Implicit (backward-Euler) laminar viscosity (effect ``implicit_viscosity``), for liquids so viscous that the
explicit limit 0.125 h^2/nu would force tiny steps.

The same Morris Laplacian as ``laminar_viscosity`` (which it replaces), taken at the end of the step:

    v^{n+1}_i = v^n_i + dt a_i + dt sum_j c_ij (v^{n+1}_j - v^{n+1}_i),
    c_ij = -m_j nu (rho_i + rho_j) / (rho_i rho_j) F_ij >= 0      (Morris, Fox & Zhu 1997, eq. 8)

with a_i every other acceleration of the step (pressure, gravity, ...: the effect runs last in the forces
phase).  The solved v^{n+1} goes back as the viscous acceleration (v^{n+1} - v^n)/dt - a_i, so that the
integrator's kick (``leapfrog``'s v += dt a, the predictor of ``projection``) lands on it: with
``projection`` the predictor v* is implicit in the viscous term (the viscous step of Shao & Lo 2003 taken
backward).  One sparse system, solved once per velocity component (``linear_solve``):

- fluid row i: (1 + dt sum_j c_ij + dt r_i) v_i - dt sum_j c_ij v_j = v^n_i + dt a_i + dt s_i;
- particle walls (``particle_walls``): their no-slip velocities v~_w are unknowns too, with the row of
  Adami et al.'s (2012, eq. 22-23) extrapolation, v~_w sum_f W_wf + sum_f W_wf v_f = 2 v_w sum_f W_wf, so
  the wall's no-slip image follows the fluid's new velocity within the step (held at the step's start,
  it is an explicit coupling that the large step would not survive);
- walls of triangle patches (``wall_weight``): the mirror fluid's viscous term -2 nu N_k (v_a - v_w,k)
  (``wall_terms``) is diagonal in the particle, r_i = 2 nu sum_k N_k, s_i = 2 nu sum_k N_k v_w,k; its
  reaction, at v^{n+1}, goes to the wall vertices as with ``wall_viscosity`` (which it replaces).

Backward Euler is first order in time and unconditionally stable: no viscous limit on the step (the
other effects' limits stay); it damps the fast viscous modes, so a start-up transient decays a little
slower than the exact one (the slowest mode's rate by 1/(1 + lambda dt)), the steady state is exact.
The matrix is unsymmetric with particle walls (BiCGSTAB, GMRES; CG without them).  One linear system
over the whole fluid: one particle rank.  Each solve's iterations and residual are on
``state.viscous_solve`` and in ``summary.json`` (``particle.viscous_solve``).  Units: m/s, m/s^2, s.
"""
from __future__ import annotations

import time

import numpy as np
import scipy.sparse
from numba import njit

from scene.effects import Effect, register

from .kernels import shape_fac, shape_w
from .linear_solve import SOLVER_PARAMETERS, SolveRecord, check_converged, solve_system
from .neighbour_search import context
from .pairs import kernel_args, separation
from .wall_sheets import _views, sheets
from .wall_terms import MIRROR_AT_WALL_VELOCITY, wall_viscous_acceleration
from .wall_weight import _scatter


@njit(cache=True, inline="always")
def _viscous_weight(code, fscale, inv_h, x, i, xs, j, per, nu, mass_j, rho_i, rho_j):
    """c_ij = -m_j nu (rho_i + rho_j) / (rho_i rho_j) F_ij >= 0 (1/s)."""
    dx, dy, dz = separation(x, i, xs, j, per)
    F = fscale * shape_fac(code, np.sqrt(dx * dx + dy * dy + dz * dz) * inv_h)
    return -mass_j * nu * (rho_i + rho_j) / (rho_i * rho_j) * F


@njit(cache=True)
def assemble_viscous(code, wscale, fscale, inv_h, x, xb, per, ff_start, ff_pairs, fb_start, fb_pairs, bf_start,
                     bf_pairs, mass, rho, wall_mass, wall_rho, nu, dt, wall_rate):
    """CSR (indptr, indices, data) of the backward-Euler viscous system over fluid then wall-particle rows
    (module docstring; a wall row divided by its sum_f W_wf) and each wall row's sum_f W_wf (1/m^dim; 0: no
    fluid in reach, the row is v~_w = v_w).
    ``wall_rate`` r_i (1/s): the triangle-patch walls' diagonal."""
    n = x.shape[0]
    nb = xb.shape[0]
    indptr = np.zeros(n + nb + 1, dtype=np.int64)
    for i in range(n):
        indptr[i + 1] = indptr[i] + 1 + (ff_start[i + 1] - ff_start[i]) + (fb_start[i + 1] - fb_start[i])
    for w in range(nb):
        indptr[n + w + 1] = indptr[n + w] + 1 + (bf_start[w + 1] - bf_start[w])
    indices = np.empty(indptr[-1], dtype=np.int64)
    data = np.empty(indptr[-1])
    weight_sum = np.zeros(nb)
    for i in range(n):
        at = indptr[i]
        indices[at] = i
        diag = 1.0 + dt * wall_rate[i]
        slot = at + 1
        for k in range(ff_start[i], ff_start[i + 1]):
            j = ff_pairs[k]
            c = dt * _viscous_weight(code, fscale, inv_h, x, i, x, j, per, nu, mass[j], rho[i], rho[j])
            diag += c
            indices[slot] = j
            data[slot] = -c
            slot += 1
        for k in range(fb_start[i], fb_start[i + 1]):
            w = fb_pairs[k]
            c = dt * _viscous_weight(code, fscale, inv_h, x, i, xb, w, per, nu, wall_mass[w], rho[i], wall_rho[w])
            diag += c
            indices[slot] = n + w
            data[slot] = -c
            slot += 1
        data[at] = diag
    for w in range(nb):
        # divided by sum_f W_wf: a row of the same scale as the fluid's (as sums of W, the wall rows' 1/m^dim
        # outweighed them so far that the relative residual was met before the fluid rows moved)
        at = indptr[n + w]
        indices[at] = n + w
        wsum = 0.0
        for k in range(bf_start[w], bf_start[w + 1]):
            f = bf_pairs[k]
            dx, dy, dz = separation(xb, w, x, f, per)
            W = wscale * shape_w(code, np.sqrt(dx * dx + dy * dy + dz * dz) * inv_h)
            wsum += W
            indices[at + 1 + k - bf_start[w]] = f
            data[at + 1 + k - bf_start[w]] = W
        data[at] = 1.0
        if wsum > 0.0:
            for k in range(at + 1, indptr[n + w + 1]):
                data[k] /= wsum
        weight_sum[w] = wsum
    return indptr, indices, data, weight_sum


@register
class ImplicitViscosity(Effect):
    """Backward-Euler Morris viscosity: one sparse solve a step, no viscous time-step limit."""

    name = "implicit_viscosity"
    phase = "forces"
    order = 2               # after every other force of the step: it solves for the velocity they lead to
    one_rank = True
    needs = ("fluid",)
    requires = ("fluid_neighbours",)
    excludes = ("laminar_viscosity", "wall_viscosity")
    parameters = {**SOLVER_PARAMETERS}
    fields = {"fluid": {"acceleration": "dim", "velocity": "dim", "density": 1, "mass": 1}}

    def setup(self, state):
        state.viscous_solve = SolveRecord(tolerance=self.params["tolerance"])

    def run(self, state, t, dt):
        ctx = context(state)
        fl, f, rec, P = ctx.fl, state.fluid, state.viscous_solve, self.params
        clock = time.perf_counter()
        x, v, acc = f["position"], f["velocity"], f["acceleration"]
        n, dim = v.shape
        explicit = v + dt * acc                      # where the step's other forces take the velocity
        rate, pull = np.zeros(n), np.zeros((n, dim))
        wc = sheets(state) if state.wall_sph is not None else None
        if wc is not None:
            wall_d, _, wall_v, _ = _views(f, dim)
            on = np.arange(wc.N.shape[1])[None, :] < wc.count[:, None]
            N = np.where(on, wc.N, 0.0)
            rate = 2.0 * fl.nu * N.sum(axis=1)
            pull = 2.0 * fl.nu * np.einsum("ik,ikd->id", N, wall_v)
        b = ctx.boundary.ensure(state) if ctx.boundary is not None else None
        if b is None:
            xb, mb, rhob, vb, vt = np.zeros((0, dim)), np.zeros(0), np.ones(0), np.zeros((0, dim)), np.zeros((0, dim))
            fb = (np.zeros(n + 1, dtype=np.int64), np.zeros(0, dtype=np.int64))
            bf = (np.zeros(1, dtype=np.int64), np.zeros(0, dtype=np.int64))
        else:
            xb, mb, rhob, vb, vt = b["position"], b["mass"], b["density"], b["velocity"], b["no_slip_velocity"]
            fb, bf = (ctx.fb.start, ctx.fb.pairs), (ctx.bf.start, ctx.bf.pairs)
        indptr, indices, data, wsum = assemble_viscous(
            *kernel_args(fl), x, xb, ctx.period, ctx.ff.start, ctx.ff.pairs, *fb, *bf, f["mass"], f["density"],
            mb, rhob, fl.nu, dt, rate)
        size = n + xb.shape[0]
        A = scipy.sparse.csr_matrix((data, indices, indptr), shape=(size, size))
        rhs = np.concatenate([explicit + dt * pull, np.where(wsum[:, None] > 0, 2.0, 1.0) * vb])
        start = np.concatenate([v, vt])
        now = time.perf_counter()
        rec.seconds["assembly"] += now - clock
        solved = np.empty((size, dim))
        for d in range(dim):
            solved[:, d], its, res = solve_system(A, rhs[:, d], start[:, d], P["solver"], P["preconditioner"],
                                                  P["tolerance"], P["max_iterations"])
            rec.add(its, res, size)
            check_converged(rec, P, state, f"implicit_viscosity: the viscous solve (component {'xyz'[d]})",
                            "raise effects.implicit_viscosity.max_iterations or use preconditioner = \"amg\"")
        rec.seconds["solve"] += time.perf_counter() - now
        v_new = solved[:n]
        acc += (v_new - explicit) / dt
        if b is not None:
            vt[:] = solved[n:]
        if wc is not None:   # the walls' reaction at the solved velocity (the acceleration is already in)
            force = np.zeros_like(wc.force)
            wall_viscous_acceleration(fl.nu, v_new, f["mass"], wc.count, wall_v, wc.N, fl.h, wall_d,
                                      *MIRROR_AT_WALL_VELOCITY, np.zeros_like(acc), force)
            wc.force += force
            _scatter(state, wc, force)
