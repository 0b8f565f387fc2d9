"""``create_grains(case)``: the ``grains`` particle set (and its rigid bodies) from ``[granular]``.

Fields (SI): position (N, 3) m, velocity (N, 3) m/s, angular_velocity (N, 3)
rad/s, radius (N,) m, mass (N,) kg, inertia (N,) kg m^2 (solid sphere
2/5 m r^2), material (N,) index, body (N,) rigid-body index or -1,
body_offset (N, 3) m (member centre in the body frame), contact_mass (N,) kg
(the mass a contact sees: the body's for members), and the accumulators force,
torque.  Rigid bodies (clumps, blocks) are attached as ``grains.bodies``
(``bodies.RigidBodies``) and the materials as ``grains.materials``; the
contact lists and whatever else the effects share live in ``grains.dem`` (a
``context.DEMContext``, its slots declared there), created here.
"""
from __future__ import annotations

import math

import numpy as np

from ..fields import ParticleSet
from .bodies import (RigidBodies, distribute_mass, polyhedron_mass_properties, principal_frame,
                     quat_from_matrix, rotation_matrix_np, sphere_union_mass_properties)
from .context import DEMContext
from .materials import Materials
from .schema import body_names


def _lattice(spec) -> tuple[np.ndarray, np.ndarray]:
    r = spec["radius"]
    a = spec["spacing"] or 2.02 * r * (1 + spec["radius_spread"])
    rmax = r * (1 + spec["radius_spread"])
    lo = np.array(spec["box_min"]) + rmax
    hi = np.array(spec["box_max"]) - rmax
    axes = [np.arange(lo[k], hi[k] + 1e-12 * a, a) for k in range(3)]
    g = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    rng = np.random.default_rng(spec["seed"])
    radii = r * (1 + spec["radius_spread"] * rng.uniform(-1, 1, len(g)))
    if spec["jitter"] > 0:
        g = g + spec["jitter"] * max(a - 2 * rmax, 0.0) * 0.5 * rng.uniform(-1, 1, g.shape)
    return g, radii


def drop_weight_members(shape, radius, height, member_radius):
    """Member centres (M, 3) of a drop weight with its base at z = 0 (m).

    flat_cylinder: a cylinder of radius ``radius`` and height ``height`` filled with
    spheres of ``member_radius`` on a hexagonal-close lattice whose outer spheres
    touch the cylinder surface; round_bottom: the same with a spherical cap of radius
    ``radius`` as its base (the shape of the Japanese standard drop weight).
    """
    r = member_radius
    a = 1.0 * r  # overlapping members: a smoother surface (overlap is counted once in the mass)
    pts = []
    nz = max(1, int(math.floor((height - 2 * r) / a)) + 1)
    for iz in range(nz):
        z = r + iz * (height - 2 * r) / max(nz - 1, 1)
        ring_r = radius - r
        for ir in range(int(ring_r / a) + 1):
            rr = ring_r - ir * a
            n = max(1, int(round(2 * math.pi * rr / a)))
            for k in range(n if rr > 1e-12 else 1):
                phi = 2 * math.pi * k / n + 0.5 * ir
                pts.append((rr * math.cos(phi), rr * math.sin(phi), z))
    pts = np.array(pts)
    if shape == "round_bottom":
        # keep points inside the cap sphere of centre (0, 0, R) below it, cylinder above
        R = radius
        below = pts[:, 2] < R
        d = np.sqrt(pts[:, 0] ** 2 + pts[:, 1] ** 2 + (pts[:, 2] - R) ** 2)
        pts = pts[~below | (d <= R - r + 1e-12)]
    return pts, np.full(len(pts), r)


def box_mesh(size):
    """Closed box of edge lengths ``size`` centred at the origin: vertices (8, 3), faces (12, 3), outward."""
    hx, hy, hz = 0.5 * np.asarray(size, float)
    v = np.array([[-hx, -hy, -hz], [hx, -hy, -hz], [hx, hy, -hz], [-hx, hy, -hz],
                  [-hx, -hy, hz], [hx, -hy, hz], [hx, hy, hz], [-hx, hy, hz]])
    f = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
                  [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]])
    return v, f


def corner_centres(vertices, faces, rc):
    """Centres of the rounded-corner spheres of a convex block: the sphere of radius rc inscribed in
    each corner, touching the faces that meet there, so the corner's surface stays on the faces.

    The centre is moved inwards along the angle-weighted vertex pseudonormal n_v by
    rc / min_f(n_f . n_v) over the faces f at the vertex (a box: rc (1, 1, 1) inwards)."""
    from ..walls.geometry import cell_normals_and_areas, vertex_pseudonormals

    fn, _ = cell_normals_and_areas(vertices, faces)
    vn = vertex_pseudonormals(vertices, faces, fn)
    out = np.empty_like(vertices)
    for v in range(len(vertices)):
        at = np.any(faces == v, axis=1)
        c = (fn[at] @ vn[v]).min()
        out[v] = vertices[v] - rc / c * vn[v]
    return out


def _min_effective_mass(mass, moments, offsets, radii):
    """min_k 1/(1/M + (|b_k| + r_k)^2 / I_min) (kg): the lightest point mass a contact on the body
    can feel (rotation included); it sets the time step of stiff contacts on bodies."""
    arm = np.linalg.norm(offsets, axis=1) + radii
    return float(np.min(1.0 / (1.0 / mass + arm ** 2 / moments.min())))


class _Builder:
    def __init__(self):
        self.rows = {k: [] for k in ("position", "velocity", "angular_velocity", "radius", "material",
                                     "body", "body_offset", "mass", "contact_mass", "block_corner")}

    def add(self, pos, vel, omega, radius, material, body=-1, offset=None, mass=None, contact_mass=None,
            block_corner=False):
        n = len(radius)
        self.rows["position"].append(np.asarray(pos, float).reshape(n, 3))
        self.rows["velocity"].append(np.broadcast_to(np.asarray(vel, float), (n, 3)))
        self.rows["angular_velocity"].append(np.broadcast_to(np.asarray(omega, float), (n, 3)))
        self.rows["radius"].append(np.asarray(radius, float))
        self.rows["material"].append(np.full(n, material, np.int64))
        self.rows["body"].append(np.full(n, body, np.int64))
        self.rows["body_offset"].append(np.zeros((n, 3)) if offset is None else np.asarray(offset, float))
        self.rows["mass"].append(np.full(n, np.nan) if mass is None else np.asarray(mass, float))
        self.rows["contact_mass"].append(np.full(n, np.nan) if contact_mass is None else
                                         np.full(n, contact_mass, float))
        self.rows["block_corner"].append(np.full(n, block_corner, np.int64))

    def count(self):
        return sum(len(r) for r in self.rows["radius"])

    def stacked(self, key, shape):
        parts = self.rows[key]
        return np.concatenate(parts) if parts else np.zeros(shape)


def _body_state(spec, mats, vol, com, inertia_tensor, mat):
    """Mass, principal moments, attitude quaternion and body-frame L of one body."""
    density = mats.density[mat]
    mass = spec["mass"] or density * vol
    inertia_tensor = inertia_tensor * (mass / (density * vol))
    moments, axes = principal_frame(inertia_tensor)
    R_user = rotation_matrix_np(spec["orientation"])
    R = R_user @ axes                       # principal frame -> world
    q = quat_from_matrix(R)
    X = np.asarray(spec["position"], float) + R_user @ com
    omega = np.asarray(spec["angular_velocity"], float)
    L_body = moments * (R.T @ omega)
    return mass, moments, q, X, L_body, axes


def create_grains(case: dict) -> ParticleSet:
    """Build the ``grains`` set from ``case["granular"]`` (see the module docstring)."""
    from .packing import load_packing

    g = case["granular"]
    mats = Materials(g["materials"])
    bld = _Builder()
    for s in g["spheres"]:
        bld.add([s["position"]], s["velocity"], s["angular_velocity"], [s["radius"]], mats.index[s["material"]])
    for s in g["lattice"]:
        pos, radii = _lattice(s)
        bld.add(pos, s["velocity"], s["angular_velocity"], radii, mats.index[s["material"]])
    for s in g["packing"]:
        pos, radii = load_packing(s["file"])
        pos = pos + np.asarray(s["offset"])
        if s["below"] is not None:
            keep = pos[:, 2] + radii <= s["below"]
            pos, radii = pos[keep], radii[keep]
        bld.add(pos, [0, 0, 0], [0, 0, 0], radii, mats.index[s["material"]])

    names = body_names(g)
    b_kind, b_pos, b_vel, b_q, b_L, b_I, b_m, members, starts, blocks = [], [], [], [], [], [], [], [], [0], []
    body = 0
    m_eff = []
    for spec in g["clumps"]:
        mat = mats.index[spec["material"]]
        if spec["shape"] == "members":
            centres = np.array([m["offset"] for m in spec["members"]])
            radii = np.array([m["radius"] for m in spec["members"]])
        else:
            centres, radii = drop_weight_members(spec["shape"], spec["size_radius"], spec["size_height"],
                                                 spec["member_radius"])
        vol, com, itensor = sphere_union_mass_properties(centres, radii, mats.density[mat], spec["voxels"])
        mass, moments, q, X, L_body, axes = _body_state(spec, mats, vol, com, itensor, mat)
        offsets = (centres - com) @ axes          # body (principal) frame
        m_members = distribute_mass(offsets, radii ** 3, mass)
        R = rotation_matrix_np(q)
        first = bld.count()
        bld.add(X + offsets @ R.T, 0, 0, radii, mat, body, offsets, m_members, mass)
        members += list(range(first, bld.count()))
        starts.append(len(members))
        m_eff.append(_min_effective_mass(mass, moments, offsets, radii))
        b_kind.append(0)
        for lst, v in ((b_pos, X), (b_vel, spec["velocity"]), (b_q, q), (b_L, L_body), (b_I, moments),
                       (b_m, mass)):
            lst.append(v)
        body += 1
    for spec in g["blocks"]:
        mat = mats.index[spec["material"]]
        if spec["shape"] == "box":
            verts, faces = box_mesh(spec["size"])
        else:
            verts = np.array(spec["vertices"], float).reshape(-1, 3)
            faces = np.array(spec["faces"], float).reshape(-1, 3).astype(np.int64)
        vol, com, itensor = polyhedron_mass_properties(verts, faces, mats.density[mat])
        mass, moments, q, X, L_body, axes = _body_state(spec, mats, vol, com, itensor, mat)
        local = (verts - com) @ axes
        extent = local.max(0) - local.min(0)
        rc = spec["vertex_radius"] or 0.02 * extent.min()
        corner = corner_centres(local, faces, rc)
        m_corner = distribute_mass(corner, np.ones(len(corner)), mass)
        R = rotation_matrix_np(q)
        first = bld.count()
        bld.add(X + corner @ R.T, 0, 0, np.full(len(corner), rc), mat, body, corner, m_corner, mass,
                block_corner=True)
        members += list(range(first, bld.count()))
        starts.append(len(members))
        m_eff.append(_min_effective_mass(mass, moments, corner, np.full(len(corner), rc)))
        blocks.append({"body": body, "vertices": local, "faces": faces, "material": mat})
        b_kind.append(1)
        for lst, v in ((b_pos, X), (b_vel, spec["velocity"]), (b_q, q), (b_L, L_body), (b_I, moments),
                       (b_m, mass)):
            lst.append(v)
        body += 1

    n = bld.count()
    pset = ParticleSet("grains", n, 3)
    pset.set("position", bld.stacked("position", (0, 3)).copy(), "m")
    pset.set("velocity", bld.stacked("velocity", (0, 3)).copy(), "m/s")
    pset.set("angular_velocity", bld.stacked("angular_velocity", (0, 3)).copy(), "rad/s")
    radius = bld.stacked("radius", (0,))
    material = bld.stacked("material", (0,)).astype(np.int64)
    mass = bld.stacked("mass", (0,))
    free = np.isnan(mass)
    mass[free] = mats.density[material[free]] * 4 / 3 * np.pi * radius[free] ** 3
    cmass = bld.stacked("contact_mass", (0,))
    cmass[np.isnan(cmass)] = mass[np.isnan(cmass)]
    pset.set("radius", radius, "m")
    pset.set("material", material)
    pset.set("mass", mass, "kg")
    pset.set("contact_mass", cmass, "kg")
    pset.set("inertia", 0.4 * mass * radius ** 2, "kg m^2")
    pset.set("body", bld.stacked("body", (0,)).astype(np.int64))
    pset.set("body_offset", bld.stacked("body_offset", (0, 3)), "m")
    pset.set("block_corner", bld.stacked("block_corner", (0,)).astype(np.int64))
    pset.add("force", "dim", unit="N")
    pset.add("torque", "dim", unit="N m")
    if body:
        pset.bodies = RigidBodies(names, b_kind, b_pos, np.array(b_vel, float), b_q, b_L, b_I, b_m, starts,
                                  members, blocks)
        pset.bodies.min_effective_mass = min(m_eff)
        # members move with their body from the first step on
        for k in range(body):
            sl = pset.bodies.members[pset.bodies.members_start[k]:pset.bodies.members_start[k + 1]]
            w = pset.bodies.angular_velocity()[k]
            r = pset["position"][sl] - pset.bodies.position[k]
            pset["velocity"][sl] = pset.bodies.velocity[k] + np.cross(w, r)
            pset["angular_velocity"][sl] = w
    else:
        from .bodies import empty_bodies
        pset.bodies = empty_bodies()
    pset.materials = mats
    pset.dem = DEMContext()
    return pset
