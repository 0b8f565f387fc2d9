"""Effect ``block_contact``: spheres against the triangle faces of polyhedral blocks.

The thesis had no polyhedral contact; here each block's faces, moved with the
block every step, are a small triangle mesh (``WallMesh``) and every sphere that
is not part of the block touches them through the same sphere-triangle routine
as the walls (``walls.query.sphere_contacts``: plane distance, inside-triangle,
edge, vertex; one contact per feature) and the same contact law (``laws``), with
m* = m_i M/(m_i + M) and the surface velocity V + omega x (q - X) of the block
at the contact point q (exact by barycentric interpolation: a rigid motion is
affine).  The reaction -F acts on the block at the point where F acts on the sphere
(q - delta/2 n, n towards the sphere), so that action and reaction have no net moment.

Block-wall and block-block contact go through the block's rounded corners:
spheres of radius ``vertex_radius`` whose surface passes through each vertex,
members of the block that touch walls (``sphere_wall_contact``) and the faces of
other blocks (this effect), never other spheres.  A face resting on a wall is
carried by its corners: exact for the statics and the sliding threshold of a
flat face.  What the corners miss against a wall -- its convex edges and corners
(a ridge, a step, an obstacle's top) meeting a block face or edge between the
block's corners -- this effect adds when the grains touch the walls
(``sphere_wall_contact`` on): point contacts where each convex wall edge lies
inside the block (``block_wall_edges``).  Edge-on-edge contact of two blocks is
not detected (a limitation).
"""
from __future__ import annotations

import numpy as np

from scene.effects import Effect, register
from scene.schema import Float

from ..walls.loads import scatter_contact_reactions
from ..walls.loads import wall_loads as wall_vertex_loads
from ..walls.mesh import WallMesh
from ..walls.query import build_wall_bins, refresh_wall_bins, sphere_contacts
from ..walls.schema import body_regions
from .block_wall_edges import EdgeContactList, block_edge_hits, convex_edges, point_contact_forces
from .wall_contact import WallContactList, group_starts, wall_contact_forces


@register
class BlockContact(Effect):
    """Sphere-face contact of polyhedral blocks ([[granular.blocks]]) with every other sphere."""

    name = "block_contact"
    phase = "forces"
    parameters = {"skin": Float(default=0.5, positive=True,
                                doc="block-face bin skin, fraction of the largest sphere radius")}
    fields = {"grains": {"position": "dim", "velocity": "dim", "angular_velocity": 3, "force": "dim",
                         "torque": 3}}
    requires = ("dem_integrator",)
    needs = ("granular",)

    def setup(self, state):
        g = state.grains
        self.bodies = g.bodies
        self.rmax = float(g["radius"].max()) if g.count else 1.0
        self.meshes, self.bins, self.lists = [], [], []
        for i, blk in enumerate(self.bodies.blocks):
            mesh = WallMesh(self.bodies.world_vertices(i), blk["faces"])
            self.meshes.append(mesh)
            self.bins.append(build_wall_bins(mesh, self.rmax, self.params["skin"] * self.rmax))
            self.lists.append(WallContactList())
        # wall edges: each block's corner radius (R* of its point contacts) and reach from its centre
        self.corner_radius = [float(g["radius"][g["body"] == blk["body"]][0]) for blk in self.bodies.blocks]
        self.reach = [float(np.linalg.norm(blk["vertices"], axis=1).max()) for blk in self.bodies.blocks]
        self.edge_lists = [EdgeContactList() for _ in self.bodies.blocks]
        self.edge_mesh = None
        g.dem.blocks = self
        g.dem.energy_terms.append(self)
        self.dissipated = 0.0
        self.elastic = 0.0

    def run(self, state, t, dt):
        g = state.grains
        b = self.bodies
        law_code, table, no_tension = g.dem.law
        self.elastic = 0.0
        for i, blk in enumerate(b.blocks):
            body = blk["body"]
            mesh = self.meshes[i]
            mesh.move_to(b.world_vertices(i), b.world_vertex_velocities(i))
            self.bins[i] = refresh_wall_bins(self.bins[i], mesh)
            hits = sphere_contacts(g["position"], g["radius"], mesh, self.bins[i])
            keep = g["body"][hits.sphere] != body
            hits = type(hits)(*(a[keep] for a in hits))
            c = self.lists[i]
            hits = c.update(hits, mesh.n_features, g, dt)
            self.dissipated += c.released
            if len(hits.sphere) == 0:
                continue
            wall_contact_forces(law_code, table, blk["material"], float(b.mass[body]), group_starts(hits.sphere),
                                hits.sphere, hits.normal, hits.overlap, hits.wall_velocity, g["velocity"],
                                g["angular_velocity"], g["radius"], g["contact_mass"], g["material"], c.xi,
                                c.force, c.normal_force, c.dissipated_step, c.energy, g["force"], g["torque"],
                                dt, no_tension)
            # reaction on the block at the contact points, taken where the sphere's force acts (mid-overlap,
            # a = r - delta/2 from its centre) so that the pair exerts no net moment
            f = -c.force
            point = hits.point - 0.5 * hits.overlap[:, None] * hits.normal
            b.force[body] += f.sum(axis=0)
            b.torque[body] += np.cross(point - b.position[body], f).sum(axis=0)
            self.dissipated += float(c.dissipated_step.sum())
            self.elastic += float(c.energy.sum())
        if g.dem.walls is not None and state.walls is not None:
            self.wall_edges(state, dt)

    def wall_edges(self, state, dt):
        """The blocks' point contacts with the walls' convex edges and corners (``block_wall_edges``)."""
        g, b, mesh = state.grains, self.bodies, state.walls
        if mesh is not self.edge_mesh:
            body = body_regions(mesh)      # wetted blocks' own faces are walls of the fluid only
            self.edge_mesh = mesh
            self.edges, self.edge_cell = convex_edges(mesh, np.isin(mesh.cell_region, body) if body else None)
        if len(self.edges) == 0:
            return
        law_code, table, no_tension = g.dem.law
        wall_material = g.dem.walls.wall_material
        reactions = wall_vertex_loads(state).force
        omega = b.angular_velocity()
        for i, blk in enumerate(b.blocks):
            body = blk["body"]
            X, V, w = b.position[body], b.velocity[body], omega[body]
            hits = block_edge_hits(mesh, self.edges, self.edge_cell, self.meshes[i], X, self.reach[i])
            ends = mesh.vertex_velocity[mesh.edges[hits.edge]]
            u = (1.0 - hits.t)[:, None] * ends[:, 0] + hits.t[:, None] * ends[:, 1]
            c = self.edge_lists[i]
            self.dissipated += c.update(hits, u, body, V, w, X, dt)
            if len(hits.key) == 0:
                continue
            energy, dissipated = np.zeros(len(hits.key)), np.zeros(len(hits.key))
            F, T = point_contact_forces(law_code, table, blk["material"], wall_material, float(b.mass[body]),
                                        self.corner_radius[i], X, V, w, hits.point, hits.normal, hits.overlap, u,
                                        c.xi, c.force, energy, dissipated, dt, no_tension)
            b.force[body] += F
            b.torque[body] += T
            self.dissipated += float(dissipated.sum())
            self.elastic += float(energy.sum())
            scatter_contact_reactions(hits.cell, hits.point, hits.normal, hits.overlap, c.force, mesh.vertices,
                                      mesh.cells, reactions)

    def elastic_energy(self, state) -> float:
        return self.elastic
