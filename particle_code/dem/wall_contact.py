"""Effect ``sphere_wall_contact``: grains against the triangle-patch walls (walls may move).

Contacts come from ``particle_code.walls.query`` (the thesis steps: plane
distance, inside-triangle test, edge, vertex; one contact per mesh feature,
shadow contacts at neighbouring edges removed), evaluated every step only
against each grain's wall candidates: the cells within r_i + s of it (s the
Verlet skin of the pair list), listed whenever the pair list is rebuilt
(``WallCandidateList``; Verlet 1967 applied to the wall).  A grain moves at most
s/2 between rebuilds, so no other cell can come within r_i of it; a moving wall
(``wall_motion``, the FEM interface) shortens that: the list is made anew as soon
as a grain's displacement plus the largest wall-vertex displacement since it was
made could exceed s (the distance to a triangle changes by at most the largest
displacement of its vertices).  The contacts are those of the full search over
the wall bins to the bit (the same kernel over the same cells in the same order).

Each contact is a pair (sphere, feature id) with normal n (wall -> sphere),
overlap delta, wall point q and wall velocity u(q) (barycentric from the vertex
velocities).  The force is
the same law as the sphere-sphere contacts (``laws``) with m* = m_i (the wall is
rigid: its motion is prescribed or given by the FEM program) and R* = r_i:

    v = v_i - a omega_i x n - u(q),  a = r_i - delta/2,  T_i = -a n x F.

Tangential history: a persistent list keyed by (sphere, feature id).  When a
sphere passes from one feature to the next (face -> shared edge -> next face),
the new contact inherits the spring of the old contact of that sphere which
vanished in the same step and has the nearest normal (n_old . n_new > 0.9), so
that rolling or sliding across a floor of many triangles keeps one continuous
spring, as on one large triangle.

The reaction -F acts on the wall at the point p = q - (delta/2) n where F acts
on the sphere: ``wall_loads`` gives its sum over a wall region and box, for the
``wall_force`` probe, and every step it is scattered to the vertices of the
contact's cell (``state.wall_loads``, ``walls.loads.scatter_contact_reactions``,
force- and moment-exact), as the SPH wall terms scatter theirs: grains on an
``fem_interface`` wall load the structure, and spheres, clumps and blocks (through
their corner spheres) alike.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from scene.effects import Effect, register
from scene.schema import Float, Text

from .laws import H_DELTA, HISTORY_WIDTH, contact_law, contact_release, contact_response
from ..walls.loads import scatter_contact_reactions
from ..walls.loads import wall_loads as wall_vertex_loads
from ..walls.query import WallCandidateList, build_wall_bins, candidate_contacts, refresh_wall_bins
from ..walls.schema import body_regions


@njit(cache=True)
def carry_wall_history(new_keys, new_sphere, new_normal, new_overlap, new_wall_vel, old_keys, old_sphere,
                       old_normal, old_hist, new_hist, min_cos, vel, omega, radius, dt, released):
    """History rows of the new contact list from the old one; the energy released by ended contacts.

    A new contact takes the row of the same (sphere, feature) key, else of the best-aligned
    unclaimed old contact of the same sphere with n_old . n_new > min_cos (the sphere moved on to
    the next feature), else starts fresh with the previous overlap delta + v_n dt (what the grain
    moved through in the step, so the energy account sees the whole step).  Keys unique and
    sorted ascending (sphere-major), old and new: the same keys are found by a merge.
    released[0] = dissipation of the ended contacts (``laws.contact_release``, with the
    relative velocity of the sphere at the old contact).
    """
    nk = new_keys.shape[0]
    no = old_keys.shape[0]
    claimed = np.zeros(no, dtype=np.bool_)
    matched = np.full(nk, -1, dtype=np.int64)
    a = 0
    for k in range(nk):
        while a < no and old_keys[a] < new_keys[k]:
            a += 1
        if a < no and old_keys[a] == new_keys[k]:
            matched[k] = a
            claimed[a] = True
    for k in range(nk):
        a = matched[k]
        s = new_sphere[k]
        if a < 0:
            lo = np.searchsorted(old_sphere, s)
            best = -1
            best_c = min_cos
            for b in range(lo, no):
                if old_sphere[b] != s:
                    break
                if claimed[b]:
                    continue
                c = (old_normal[b, 0] * new_normal[k, 0] + old_normal[b, 1] * new_normal[k, 1]
                     + old_normal[b, 2] * new_normal[k, 2])
                if c > best_c:
                    best_c = c
                    best = b
            if best >= 0:
                claimed[best] = True
                a = best
        if a >= 0:
            for q in range(new_hist.shape[1]):
                new_hist[k, q] = old_hist[a, q]
        else:
            for q in range(new_hist.shape[1]):
                new_hist[k, q] = 0.0
            vn = 0.0
            for q in range(3):
                vn += (vel[s, q] - new_wall_vel[k, q]) * new_normal[k, q]
            new_hist[k, H_DELTA] = new_overlap[k] + vn * dt
    d = 0.0
    for b in range(no):
        if not claimed[b]:
            i = old_sphere[b]
            nx, ny, nz = old_normal[b, 0], old_normal[b, 1], old_normal[b, 2]
            ar = radius[i] - 0.5 * old_hist[b, H_DELTA]
            vx = vel[i, 0] - ar * (omega[i, 1] * nz - omega[i, 2] * ny)
            vy = vel[i, 1] - ar * (omega[i, 2] * nx - omega[i, 0] * nz)
            vz = vel[i, 2] - ar * (omega[i, 0] * ny - omega[i, 1] * nx)
            vn = vx * nx + vy * ny + vz * nz
            row = old_hist[b:b + 1].copy()
            d += contact_release(row, 0, old_hist[b, H_DELTA] - vn * dt, vx - vn * nx, vy - vn * ny,
                                 vz - vn * nz, dt)
    released[0] = d


@njit(cache=True, parallel=True)
def wall_contact_forces(law_code, table, wall_material, other_mass, group_start, sphere, normal, overlap, wall_vel,
                        vel, omega, radius, cmass, material, xi, out_force, out_fn, out_diss, out_energy,
                        force, torque, dt, no_tension):
    """Forces of the contacts of each sphere (one group per sphere: no races) into force/torque (N, N m).

    ``other_mass`` is the mass of what the spheres touch (inf for a wall; a block's mass)."""
    for g in prange(group_start.shape[0] - 1):
        i = sphere[group_start[g]]
        for s in range(group_start[g], group_start[g + 1]):
            nx, ny, nz = normal[s, 0], normal[s, 1], normal[s, 2]
            delta = overlap[s]
            a = radius[i] - 0.5 * delta
            w0 = omega[i, 1] * nz - omega[i, 2] * ny
            w1 = omega[i, 2] * nx - omega[i, 0] * nz
            w2 = omega[i, 0] * ny - omega[i, 1] * nx
            vx = vel[i, 0] - a * w0 - wall_vel[s, 0]
            vy = vel[i, 1] - a * w1 - wall_vel[s, 1]
            vz = vel[i, 2] - a * w2 - wall_vel[s, 2]
            mj = material[i] if wall_material < 0 else wall_material
            m_eff = cmass[i] if other_mass == np.inf else cmass[i] * other_mass / (cmass[i] + other_mass)
            fel, cn, kt, ct, mu, un = contact_law(law_code, delta, m_eff, radius[i], material[i], mj, table)
            fx, fy, fz, fn, dis, et = contact_response(nx, ny, nz, vx, vy, vz, delta, fel, cn, kt, ct, mu, un,
                                                       xi, s, dt, no_tension)
            out_force[s, 0] = fx
            out_force[s, 1] = fy
            out_force[s, 2] = fz
            out_fn[s] = fn
            out_diss[s] = dis
            out_energy[s] = et
            force[i, 0] += fx
            force[i, 1] += fy
            force[i, 2] += fz
            torque[i, 0] -= a * (ny * fz - nz * fy)
            torque[i, 1] -= a * (nz * fx - nx * fz)
            torque[i, 2] -= a * (nx * fy - ny * fx)


def group_starts(sphere) -> np.ndarray:
    """(G + 1,) int64: where each sphere's run of contacts starts in ``sphere`` (sorted), and the end."""
    cut = np.flatnonzero(sphere[1:] != sphere[:-1]) + 1
    return np.concatenate(([0], cut, [len(sphere)])).astype(np.int64)


class WallContactList:
    """Persistent sphere-feature contacts of one mesh, with their springs and last forces."""

    def __init__(self):
        self.keys = np.zeros(0, np.int64)
        self.sphere = np.zeros(0, np.int64)
        self.normal = np.zeros((0, 3))
        self.xi = np.zeros((0, HISTORY_WIDTH))
        self.hits = None
        self.force = np.zeros((0, 3))      # on the sphere, N (the wall feels -force)
        self.normal_force = np.zeros(0)
        self.energy = np.zeros(0)
        self.dissipated_step = np.zeros(0)
        self.released = 0.0

    def update(self, hits, n_features, grains, dt):
        """Take this step's contacts (``SphereContacts``), carrying the springs over; returns them by key."""
        keys = hits.sphere * n_features + hits.feature
        if not np.all(keys[1:] > keys[:-1]):
            # the wall queries give them by sphere and feature already; a filtered or merged list may not
            order = np.argsort(keys, kind="stable")
            hits = type(hits)(*(np.ascontiguousarray(a[order]) for a in hits))
            keys = keys[order]
        xi = np.zeros((len(keys), HISTORY_WIDTH))
        released = np.zeros(1)
        carry_wall_history(keys, hits.sphere, hits.normal, hits.overlap, hits.wall_velocity, self.keys,
                           self.sphere, self.normal, self.xi, xi, 0.9, grains["velocity"],
                           grains["angular_velocity"], grains["radius"], dt, released)
        self.released = float(released[0])
        self.keys, self.sphere, self.normal, self.xi, self.hits = keys, hits.sphere, hits.normal, xi, hits
        k = len(keys)
        self.force = np.zeros((k, 3))
        self.normal_force = np.zeros(k)
        self.energy = np.zeros(k)
        self.dissipated_step = np.zeros(k)
        return hits


def wall_loads(contacts: WallContactList, mesh, region: str | None = None, box_min=None, box_max=None):
    """Total force (3,) N that the grains put on the wall cells of ``region`` with contact point in the box."""
    h = contacts.hits
    if h is None or len(h.sphere) == 0:
        return np.zeros(3)
    sel = np.ones(len(h.sphere), bool)
    if region is not None:
        sel &= mesh.cell_region[h.cell] == mesh.region_index(region)
    if box_min is not None:
        sel &= np.all(h.point >= np.asarray(box_min), axis=1)
    if box_max is not None:
        sel &= np.all(h.point <= np.asarray(box_max), axis=1)
    return -contacts.force[sel].sum(axis=0)


@register
class SphereWallContact(Effect):
    """Sphere-triangle contact of the grains with the [[walls]] (same law as the sphere-sphere contacts)."""

    name = "sphere_wall_contact"
    phase = "forces"
    parameters = {
        "material": Text(default=None, doc="granular material of the walls; default: each grain's own"),
        "skin": Float(default=0.5, positive=True,
                      doc="wall-bin skin, fraction of the largest radius (walls may move this far "
                          "before the bins are rebuilt)"),
    }
    fields = {"grains": {"position": "dim", "velocity": "dim", "angular_velocity": 3, "force": "dim",
                         "torque": 3}}
    requires = ("dem_integrator",)
    needs = ("granular",)

    def setup(self, state):
        g = state.grains
        mname = self.params["material"]
        if mname is not None and mname not in g.materials.index:
            from scene.schema import CaseError
            raise CaseError(self.case.get("_file"), "effects.sphere_wall_contact.material",
                            f"unknown material {mname!r}; defined: {', '.join(g.materials.names)}")
        self.wall_material = -1 if mname is None else g.materials.index[mname]
        self.rmax = float(g["radius"].max()) if g.count else 1.0
        self.mesh = None
        self.bins = None
        self._vertices = None
        # the pair list's skin (grain_neighbours), also without it
        skin = self.case["granular"]["skin"] * float(g["radius"].min()) if g.count else 0.0
        self.candidates = WallCandidateList(skin)
        self.contacts = WallContactList()
        g.dem.walls = self
        g.dem.energy_terms.append(self)
        self.dissipated = 0.0
        self.elastic = 0.0

    def run(self, state, t, dt):
        g = state.grains
        mesh = state.walls
        if mesh is None or g.count == 0:
            return
        reactions = wall_vertex_loads(state).force  # zeroed once a step: no contact, no load
        if mesh is not self.mesh:
            self.mesh = mesh
            # bins for the candidate search (reach r_max + skin), valid while the wall moves up to their skin
            self.bins = build_wall_bins(mesh, self.rmax + self.candidates.skin, self.params["skin"] * self.rmax)
            self.candidates.lists = None
            # the faces of wetted blocks are walls of the fluid only: grains touch them through block_contact
            body = body_regions(mesh)
            self.body_cell = np.isin(mesh.cell_region, body) if body else None
        elif mesh.vertices is not self._vertices:
            self.bins = refresh_wall_bins(self.bins, mesh)
        self._vertices = mesh.vertices
        pos, radius = g["position"], g["radius"]
        pairs = g.dem.pairs
        builds = None if pairs is None else pairs.builds
        if self.candidates.stale(pos, mesh, builds):
            # made at a pair-list build whose rebuild test keeps the grains within skin/2: synced
            synced = (pairs is not None and pairs.ref is not None and 0.5 * pairs.skin <= self.candidates.skin
                      and np.array_equal(pos, pairs.ref))
            self.candidates.build(pos, radius, mesh, self.bins, builds, synced)
        hits = candidate_contacts(pos, radius, mesh, self.bins, self.candidates.lists)
        if self.body_cell is not None:
            keep = ~self.body_cell[hits.cell]
            hits = type(hits)(*(a[keep] for a in hits))
        law_code, table, no_tension = g.dem.law
        c = self.contacts
        hits = c.update(hits, mesh.n_features, g, dt)
        self.dissipated += c.released
        if len(hits.sphere) == 0:
            self.elastic = 0.0
            return
        wall_contact_forces(law_code, table, self.wall_material, np.inf, group_starts(hits.sphere), hits.sphere,
                            hits.normal, hits.overlap, hits.wall_velocity, g["velocity"], g["angular_velocity"],
                            g["radius"], g["contact_mass"], g["material"], c.xi, c.force, c.normal_force,
                            c.dissipated_step, c.energy, g["force"], g["torque"], dt, no_tension)
        self.dissipated += float(c.dissipated_step.sum())
        self.elastic = float(c.energy.sum())
        scatter_contact_reactions(hits.cell, hits.point, hits.normal, hits.overlap, c.force, mesh.vertices,
                                  mesh.cells, reactions)

    def elastic_energy(self, state) -> float:
        return self.elastic
