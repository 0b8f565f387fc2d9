"""Effect ``rolling_resistance``: elastic-plastic spring-dashpot rolling resistance (EPSD).

Model type C of Ai, Chen, Rotter & Ooi (2011, Powder Technol. 206:269), without its
optional dashpot, as in LIGGGHTS' ``rolling_friction epsd2``: a rolling spring torque
on every active contact (sphere-sphere and sphere-wall),

    M_r <- M_r projected on the tangent plane - k_r omega_r dt,   omega_r = omega_i - omega_j,
    k_r = 2.25 k_n mu_r^2 R*^2,        |M_r| <= mu_r R* f_n (the plastic limit),

with k_n the normal stiffness of the law (linear k_n, Hertz S_n), mu_r the pair's
``rolling_friction``.  M_r acts on i, -M_r on j.  A sphere on an incline rolls only
when tan(theta) > mu_r (the limit torque mu_r R m g cos(theta) against the gravity
torque m g R sin(theta)).  The spring's energy |M_r|^2/(2 k_r) is part of the elastic
energy of the contact, its plastic work part of the dissipation (same account as
``laws.contact_response``).

Runs after the contact law in the "forces" phase (it reads this step's normal forces);
``check_case`` refuses the other order.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from scene.effects import Effect, register

from .laws import H_DELTA, H_ER, H_MR, contact_stiffness
from .neighbours import pair_list
from ..walls.loads import scatter_contact_couples
from ..walls.loads import wall_loads as wall_vertex_loads
from .wall_contact import group_starts

_MUR = 4  # rolling friction column of both material tables


@njit(cache=True, inline="always")
def rolling_torque(law_code, table, mi, mj, r_eff, fn, nx, ny, nz, wx, wy, wz, hist, s, dt):
    """Update the rolling spring of contact row hist[s]; return (M_r (3), dissipated energy of the step)."""
    mur = table[mi, mj, _MUR]
    delta = hist[s, H_DELTA]
    if mur <= 0.0 or fn <= 0.0 or delta <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    kr = 2.25 * contact_stiffness(law_code, delta, r_eff, mi, mj, table) * mur * mur * r_eff * r_eff
    wn = wx * nx + wy * ny + wz * nz
    wx -= wn * nx
    wy -= wn * ny
    wz -= wn * nz
    p0, p1, p2 = hist[s, H_MR], hist[s, H_MR + 1], hist[s, H_MR + 2]
    d = p0 * nx + p1 * ny + p2 * nz
    m0, m1, m2 = p0 - d * nx, p1 - d * ny, p2 - d * nz
    m0 -= kr * wx * dt
    m1 -= kr * wy * dt
    m2 -= kr * wz * dt
    mm = math.sqrt(m0 * m0 + m1 * m1 + m2 * m2)
    lim = mur * r_eff * fn
    if mm > lim:
        sc = lim / mm
        m0 *= sc
        m1 *= sc
        m2 *= sc
    er = 0.5 * (m0 * m0 + m1 * m1 + m2 * m2) / kr
    diss = -0.5 * ((p0 + m0) * wx + (p1 + m1) * wy + (p2 + m2) * wz) * dt - (er - hist[s, H_ER])
    hist[s, H_MR] = m0
    hist[s, H_MR + 1] = m1
    hist[s, H_MR + 2] = m2
    hist[s, H_ER] = er
    return m0, m1, m2, diss


@njit(cache=True, parallel=True)
def pair_rolling(law_code, table, pos, omega, radius, material, row_start, col, hist, fnormal, mr, diss, dt):
    n = pos.shape[0]
    for i in prange(n):
        for s in range(row_start[i], row_start[i + 1]):
            j = col[s]
            if fnormal[s] <= 0.0:
                mr[s, 0] = mr[s, 1] = mr[s, 2] = 0.0
                diss[s] = 0.0
                continue
            dx = pos[i, 0] - pos[j, 0]
            dy = pos[i, 1] - pos[j, 1]
            dz = pos[i, 2] - pos[j, 2]
            d = math.sqrt(dx * dx + dy * dy + dz * dz)
            r_eff = radius[i] * radius[j] / (radius[i] + radius[j])
            m0, m1, m2, ds = rolling_torque(law_code, table, material[i], material[j], r_eff, fnormal[s],
                                            dx / d, dy / d, dz / d, omega[i, 0] - omega[j, 0],
                                            omega[i, 1] - omega[j, 1], omega[i, 2] - omega[j, 2], hist, s, dt)
            mr[s, 0] = m0
            mr[s, 1] = m1
            mr[s, 2] = m2
            diss[s] = ds


@njit(cache=True, parallel=True)
def gather_pair_torques(row_start, tstart, tslot, mr, torque):
    """torque_i += sum_{s in row i} M_s - sum_{s: col = i} M_s (gather form)."""
    n = torque.shape[0]
    for i in prange(n):
        t0 = t1 = t2 = 0.0
        for s in range(row_start[i], row_start[i + 1]):
            t0 += mr[s, 0]
            t1 += mr[s, 1]
            t2 += mr[s, 2]
        for a in range(tstart[i], tstart[i + 1]):
            s = tslot[a]
            t0 -= mr[s, 0]
            t1 -= mr[s, 1]
            t2 -= mr[s, 2]
        torque[i, 0] += t0
        torque[i, 1] += t1
        torque[i, 2] += t2


@njit(cache=True, parallel=True)
def wall_rolling(law_code, table, wall_material, group_start, sphere, normal, fnormal, omega, radius, material,
                 hist, diss, couple, torque, dt):
    """Rolling couples of the sphere-wall contacts: into ``torque`` and, per contact, ``couple`` (K, 3)."""
    for g in prange(group_start.shape[0] - 1):
        i = sphere[group_start[g]]
        for s in range(group_start[g], group_start[g + 1]):
            mj = material[i] if wall_material < 0 else wall_material
            m0, m1, m2, ds = rolling_torque(law_code, table, material[i], mj, radius[i], fnormal[s],
                                            normal[s, 0], normal[s, 1], normal[s, 2], omega[i, 0], omega[i, 1],
                                            omega[i, 2], hist, s, dt)
            torque[i, 0] += m0
            torque[i, 1] += m1
            torque[i, 2] += m2
            couple[s, 0], couple[s, 1], couple[s, 2] = m0, m1, m2
            diss[s] = ds


@register
class RollingResistance(Effect):
    """EPSD rolling resistance on sphere-sphere and sphere-wall contacts (Ai et al. 2011, model C)."""

    name = "rolling_resistance"
    phase = "forces"
    parameters = {}
    fields = {"grains": {"angular_velocity": 3, "torque": 3}}
    requires = ("grain_neighbours", "dem_integrator")
    needs = ("granular",)

    def setup(self, state):
        g = state.grains
        self.law_code, self.table, _ = g.dem.law
        g.dem.energy_terms.append(self)
        self.dissipated = 0.0

    def run(self, state, t, dt):
        g = state.grains
        p = pair_list(g)
        if p.pairs:
            mr = np.empty((p.pairs, 3))
            diss = np.empty(p.pairs)
            pair_rolling(self.law_code, self.table, g["position"], g["angular_velocity"], g["radius"],
                         g["material"], p.row_start, p.col, p.hist, p.normal_force, mr, diss, dt)
            gather_pair_torques(p.row_start, p.tstart, p.tslot, mr, g["torque"])
            self.dissipated += float(diss.sum())
        w = g.dem.walls
        if w is not None and w.contacts.hits is not None and len(w.contacts.keys):
            c = w.contacts
            sph = c.sphere
            diss = np.zeros(len(sph))
            couple = np.zeros((len(sph), 3))
            wall_rolling(self.law_code, self.table, w.wall_material, group_starts(sph), sph, c.normal, c.normal_force,
                         g["angular_velocity"], g["radius"], g["material"], c.xi, diss, couple, g["torque"], dt)
            self.dissipated += float(diss.sum())
            # the reaction couples on the wall (the structure's load when the wall is the FEM interface)
            scatter_contact_couples(c.hits.cell, c.normal, couple, state.walls.vertices, state.walls.cells,
                                    wall_vertex_loads(state).force)

    def elastic_energy(self, state) -> float:
        # the rolling springs' energy sits in the history rows; the contact effects report
        # only their own springs, so it is added here
        g = state.grains
        e = float(pair_list(g).hist[:, H_ER].sum())
        w = g.dem.walls
        if w is not None:
            e += float(w.contacts.xi[:, H_ER].sum())
        return e
