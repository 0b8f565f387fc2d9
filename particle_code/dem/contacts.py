"""Effects ``linear_spring_dashpot`` and ``hertz_mindlin``: sphere-sphere contact forces.

One pair driver (``sphere_pair_forces``) over the Verlet list of
``grain_neighbours``, called with the law's code (``laws.LINEAR`` or
``laws.HERTZ``); one gather (``gather_pair_loads``) sums each grain's pair
forces and torques in race-free gather form.  The formulas are in ``laws``.

Geometry of pair (i, j): n = (x_i - x_j)/|x_i - x_j| (towards i), overlap
delta = r_i + r_j - |x_i - x_j|, contact point at distance a_i = r_i - delta/2 from
x_i along -n (a_j = r_j - delta/2 from x_j along +n); velocity of i relative to j
at the contact: v = v_i - v_j - a_i omega_i x n - a_j omega_j x n; torques
T_i = -a_i n x F, T_j = -a_j n x F.  m* = m_i m_j/(m_i + m_j) with the contact
masses (a clump member contributes its body's mass), R* = r_i r_j/(r_i + r_j).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from scene.effects import Effect, register
from scene.schema import Bool

from .context import ContactLaw
from .laws import (HERTZ, LINEAR, contact_law, contact_release, contact_response, max_time_step_linear,
                   rayleigh_time_step)
from .neighbours import pair_list


@njit(cache=True, parallel=True, fastmath=True)
def sphere_pair_forces(law_code, table, pos, vel, omega, radius, cmass, material, row_start, col, hist,
                       pf, ti, tj, fnormal, diss, energy, dt, no_tension):
    """Per-pair force on i, torques on i and j, normal force, dissipated and elastic energy (see module doc)."""
    n = pos.shape[0]
    for i in prange(n):
        for s in range(row_start[i], row_start[i + 1]):
            j = col[s]
            dx = pos[i, 0] - pos[j, 0]
            dy = pos[i, 1] - pos[j, 1]
            dz = pos[i, 2] - pos[j, 2]
            d = math.sqrt(dx * dx + dy * dy + dz * dz)
            rs = radius[i] + radius[j]
            delta = rs - d
            nx, ny, nz = dx / d, dy / d, dz / d
            ai = radius[i] - 0.5 * delta
            aj = radius[j] - 0.5 * delta
            wi0 = omega[i, 1] * nz - omega[i, 2] * ny
            wi1 = omega[i, 2] * nx - omega[i, 0] * nz
            wi2 = omega[i, 0] * ny - omega[i, 1] * nx
            wj0 = omega[j, 1] * nz - omega[j, 2] * ny
            wj1 = omega[j, 2] * nx - omega[j, 0] * nz
            wj2 = omega[j, 0] * ny - omega[j, 1] * nx
            vx = vel[i, 0] - vel[j, 0] - ai * wi0 - aj * wj0
            vy = vel[i, 1] - vel[j, 1] - ai * wi1 - aj * wj1
            vz = vel[i, 2] - vel[j, 2] - ai * wi2 - aj * wj2
            if delta <= 0.0:
                vn = vx * nx + vy * ny + vz * nz
                diss[s] = contact_release(hist, s, delta, vx - vn * nx, vy - vn * ny, vz - vn * nz, dt)
                for k in range(3):
                    pf[s, k] = 0.0
                    ti[s, k] = 0.0
                    tj[s, k] = 0.0
                fnormal[s] = 0.0
                energy[s] = 0.0
                continue
            m_eff = cmass[i] * cmass[j] / (cmass[i] + cmass[j])
            r_eff = radius[i] * radius[j] / rs
            fel, cn, kt, ct, mu, un = contact_law(law_code, delta, m_eff, r_eff, material[i], material[j], table)
            fx, fy, fz, fn, dis, el = contact_response(nx, ny, nz, vx, vy, vz, delta, fel, cn, kt, ct, mu, un,
                                                       hist, s, dt, no_tension)
            pf[s, 0] = fx
            pf[s, 1] = fy
            pf[s, 2] = fz
            c0 = ny * fz - nz * fy
            c1 = nz * fx - nx * fz
            c2 = nx * fy - ny * fx
            ti[s, 0] = -ai * c0
            ti[s, 1] = -ai * c1
            ti[s, 2] = -ai * c2
            tj[s, 0] = -aj * c0
            tj[s, 1] = -aj * c1
            tj[s, 2] = -aj * c2
            fnormal[s] = fn
            diss[s] = dis
            energy[s] = el


@njit(cache=True, parallel=True, fastmath=True)
def gather_pair_loads(row_start, tstart, tslot, pf, ti, tj, force, torque):
    """force_i += sum_{s in row i} F_s - sum_{s: col = i} F_s; torque likewise with T_i / T_j (gather form)."""
    n = force.shape[0]
    for i in prange(n):
        f0 = f1 = f2 = t0 = t1 = t2 = 0.0
        for s in range(row_start[i], row_start[i + 1]):
            f0 += pf[s, 0]
            f1 += pf[s, 1]
            f2 += pf[s, 2]
            t0 += ti[s, 0]
            t1 += ti[s, 1]
            t2 += ti[s, 2]
        for a in range(tstart[i], tstart[i + 1]):
            s = tslot[a]
            f0 -= pf[s, 0]
            f1 -= pf[s, 1]
            f2 -= pf[s, 2]
            t0 += tj[s, 0]
            t1 += tj[s, 1]
            t2 += tj[s, 2]
        force[i, 0] += f0
        force[i, 1] += f1
        force[i, 2] += f2
        torque[i, 0] += t0
        torque[i, 1] += t1
        torque[i, 2] += t2


class SphereContacts(Effect):
    """Common part of the sphere-sphere contact laws: run the pair driver with ``law_code`` and gather."""

    phase = "forces"
    parameters = {"no_tension": Bool(default=False,
                                     doc="cut the normal force at zero (no dashpot pull at the end of a contact); "
                                         "off: the restitution is exactly e(zeta)")}
    fields = {"grains": {"position": "dim", "velocity": "dim", "angular_velocity": 3, "force": "dim",
                         "torque": 3, "radius": 1, "contact_mass": 1}}
    requires = ("grain_neighbours", "dem_integrator")
    needs = ("granular",)
    law_code = None

    def table(self, materials):
        raise NotImplementedError

    def setup(self, state):
        g = state.grains
        self.tab = self.table(g.materials)
        self.no_tension = bool(self.params["no_tension"])
        g.dem.law = ContactLaw(type(self).law_code, self.tab, self.no_tension)   # walls and blocks use the same law
        g.dem.energy_terms.append(self)
        self.dissipated = 0.0

    def run(self, state, t, dt):
        g = state.grains
        p = pair_list(g)
        if p.pairs == 0:
            return
        sphere_pair_forces(self.law_code, self.tab, g["position"], g["velocity"], g["angular_velocity"],
                           g["radius"], g["contact_mass"], g["material"], p.row_start, p.col, p.hist,
                           p.force, p.torque_i, p.torque_j, p.normal_force, p.dissipated, p.energy, dt,
                           self.no_tension)
        gather_pair_loads(p.row_start, p.tstart, p.tslot, p.force, p.torque_i, p.torque_j,
                          g["force"], g["torque"])
        self.dissipated += float(p.dissipated.sum())

    def elastic_energy(self, state) -> float:
        return float(pair_list(state.grains).energy.sum())

    def _present(self, g):
        # materials never change during a run: find them once (the driver asks every step)
        if getattr(self, "_materials_present", None) is None:
            self._materials_present = np.unique(g["material"]) if g.count else np.zeros(0, np.int64)
        return self._materials_present


@register
class LinearSpringDashpot(SphereContacts):
    """Linear spring-dashpot (Kelvin-Voigt) normal and tangential contact with a Coulomb slider."""

    name = "linear_spring_dashpot"
    excludes = ("hertz_mindlin",)
    law_code = LINEAR

    def table(self, materials):
        return materials.linear_table()

    def max_time_step(self, state):
        g = state.grains
        if not g.count:
            return math.inf
        if getattr(self, "_limit", None) is None:
            # masses and stiffnesses are fixed during a run: the limit is computed once
            free = g["body"] < 0
            m = min(float(g["contact_mass"][free].min(initial=np.inf)), g.bodies.min_effective_mass)
            self._limit = max_time_step_linear(self.tab, self._present(g), m)
        return self._limit


@register
class HertzMindlin(SphereContacts):
    """Hertz normal, Mindlin no-slip tangential contact with Tsuji damping and a Coulomb slider."""

    name = "hertz_mindlin"
    excludes = ("linear_spring_dashpot",)
    law_code = HERTZ

    def table(self, materials):
        return materials.hertz_table()

    def max_time_step(self, state):
        g = state.grains
        if not g.count:
            return math.inf
        mats = g.materials
        out = math.inf
        for m in self._present(g):
            r = float(g["radius"][g["material"] == m].min())
            out = min(out, rayleigh_time_step(r, mats.density[m], mats.shear_modulus(m),
                                              mats.specs[m]["poisson_ratio"]))
        return out
