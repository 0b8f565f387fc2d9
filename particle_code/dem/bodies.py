"""Rigid bodies: clumps of spheres and polyhedral blocks.

State of body b (Tanaka et al.; Allen & Tildesley 2017, ch. 3.3): centre of mass
X_b (m), velocity V_b (m/s), attitude unit quaternion q_b (w, x, y, z) rotating
the body (principal-axis) frame into the world, body-frame angular momentum
L_b (kg m^2/s) and the principal moments I_b (kg m^2).  The world angular
velocity is omega = R(q) (L_b / I_b); the rotation matrix R(q) is rebuilt each
step from the quaternion, which is renormalised, so the attitude never drifts
off SO(3).

Torque-free rotation: the symmetric splitting of the free-rotor Hamiltonian
T = sum_k L_k^2 / (2 I_k) into three exactly integrable rotations about the
principal axes, R1(h/2) R2(h/2) R3(h) R2(h/2) R1(h/2) (Dullweber, Leimkuhler &
McLachlan 1997, J. Chem. Phys. 107:5840; the NO_SQUISH scheme of Miller et al.
2002, J. Chem. Phys. 116:8649).  Each sub-step rotates L_b by -phi and the
attitude by +phi about body axis k, phi = L_k h / I_k: the world angular
momentum is conserved to round-off and the energy error is bounded, O(h^2),
without drift (the scheme is symplectic and time-reversible).

Member spheres of a clump (and the corner spheres of a block) are rows of the
``grains`` set with ``body`` = b and body-frame offsets; their forces and
torques are summed at the centre of mass each step and their positions and
velocities are set from the body after it moves.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange


# ---------------------------------------------------------------- quaternions
@njit(cache=True, inline="always")
def quat_mul(a0, a1, a2, a3, b0, b1, b2, b3):
    """Hamilton product a (x) b of quaternions (w, x, y, z)."""
    return (a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
            a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
            a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
            a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0)


@njit(cache=True)
def rotation_matrix(q, out):
    """R(q) (3, 3) of a unit quaternion (w, x, y, z): body frame -> world frame."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    out[0, 0] = 1 - 2 * (y * y + z * z)
    out[0, 1] = 2 * (x * y - w * z)
    out[0, 2] = 2 * (x * z + w * y)
    out[1, 0] = 2 * (x * y + w * z)
    out[1, 1] = 1 - 2 * (x * x + z * z)
    out[1, 2] = 2 * (y * z - w * x)
    out[2, 0] = 2 * (x * z - w * y)
    out[2, 1] = 2 * (y * z + w * x)
    out[2, 2] = 1 - 2 * (x * x + y * y)


def rotation_matrix_np(q) -> np.ndarray:
    out = np.empty((3, 3))
    rotation_matrix(np.asarray(q, dtype=float), out)
    return out


def quat_from_matrix(r: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a proper rotation matrix (Shepperd's method)."""
    tr = np.trace(r)
    if tr > 0:
        s = 2 * math.sqrt(1 + tr)
        q = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2 * math.sqrt(1 + r[i, i] - r[j, j] - r[k, k])
        q = np.zeros(4)
        q[0] = (r[k, j] - r[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (r[j, i] + r[i, j]) / s
        q[1 + k] = (r[k, i] + r[i, k]) / s
    q = np.asarray(q, dtype=float)
    return q / np.linalg.norm(q)


@njit(cache=True, inline="always")
def _rotate_about_axis(q, L, I, axis, h):
    """Exact free rotation about principal axis ``axis`` for time h (one sub-flow of the splitting)."""
    phi = L[axis] * h / I[axis]
    c = math.cos(0.5 * phi)
    s = math.sin(0.5 * phi)
    # attitude: q <- q (x) (cos phi/2, sin phi/2 e_axis)
    b1 = s if axis == 0 else 0.0
    b2 = s if axis == 1 else 0.0
    b3 = s if axis == 2 else 0.0
    q0, q1, q2, q3 = quat_mul(q[0], q[1], q[2], q[3], c, b1, b2, b3)
    q[0], q[1], q[2], q[3] = q0, q1, q2, q3
    # body angular momentum rotates the other way: L <- Rot_axis(-phi) L
    cp = math.cos(phi)
    sp = math.sin(phi)
    j = (axis + 1) % 3
    k = (axis + 2) % 3
    lj = L[j]
    lk = L[k]
    L[j] = cp * lj + sp * lk
    L[k] = -sp * lj + cp * lk


@njit(cache=True, parallel=True)
def advance_bodies(position, velocity, quat, L_body, inertia, mass, force, torque, dt):
    """Symplectic Euler for rigid bodies: kick V and L with F, T at t, then drift X and free-rotate (q, L_b).

    V += F/M dt; X += V dt; L_b += R^T T dt; then R1(dt/2) R2(dt/2) R3(dt) R2(dt/2) R1(dt/2).
    Units: X m, V m/s, L_b kg m^2/s, F N, T N m (world), dt s.
    """
    nb = position.shape[0]
    for b in prange(nb):
        R = np.empty((3, 3))
        q = quat[b]
        rotation_matrix(q, R)
        for k in range(3):
            velocity[b, k] += force[b, k] / mass[b] * dt
            position[b, k] += velocity[b, k] * dt
        L = L_body[b]
        I = inertia[b]
        for k in range(3):
            L[k] += (R[0, k] * torque[b, 0] + R[1, k] * torque[b, 1] + R[2, k] * torque[b, 2]) * dt
        _rotate_about_axis(q, L, I, 0, 0.5 * dt)
        _rotate_about_axis(q, L, I, 1, 0.5 * dt)
        _rotate_about_axis(q, L, I, 2, dt)
        _rotate_about_axis(q, L, I, 1, 0.5 * dt)
        _rotate_about_axis(q, L, I, 0, 0.5 * dt)
        nq = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
        for k in range(4):
            q[k] /= nq


@njit(cache=True, parallel=True)
def gather_member_loads(members_start, members, pos, force, torque, body_pos,
                        body_force, body_torque):
    """body_force[b] += sum_k F_k; body_torque[b] += sum_k (x_k - X_b) x F_k + T_k over members k of b."""
    nb = body_pos.shape[0]
    for b in prange(nb):
        fx = fy = fz = tx = ty = tz = 0.0
        for a in range(members_start[b], members_start[b + 1]):
            k = members[a]
            rx = pos[k, 0] - body_pos[b, 0]
            ry = pos[k, 1] - body_pos[b, 1]
            rz = pos[k, 2] - body_pos[b, 2]
            f0, f1, f2 = force[k, 0], force[k, 1], force[k, 2]
            fx += f0
            fy += f1
            fz += f2
            tx += ry * f2 - rz * f1 + torque[k, 0]
            ty += rz * f0 - rx * f2 + torque[k, 1]
            tz += rx * f1 - ry * f0 + torque[k, 2]
        body_force[b, 0] += fx
        body_force[b, 1] += fy
        body_force[b, 2] += fz
        body_torque[b, 0] += tx
        body_torque[b, 1] += ty
        body_torque[b, 2] += tz


@njit(cache=True, parallel=True)
def place_members(members_start, members, offsets, body_pos, body_vel, quat, L_body, inertia,
                  pos, vel, omega):
    """x_k = X + R b_k, v_k = V + omega x (R b_k), omega_k = omega = R (L_b / I) for members k."""
    nb = body_pos.shape[0]
    for b in prange(nb):
        R = np.empty((3, 3))
        rotation_matrix(quat[b], R)
        wb0 = L_body[b, 0] / inertia[b, 0]
        wb1 = L_body[b, 1] / inertia[b, 1]
        wb2 = L_body[b, 2] / inertia[b, 2]
        w0 = R[0, 0] * wb0 + R[0, 1] * wb1 + R[0, 2] * wb2
        w1 = R[1, 0] * wb0 + R[1, 1] * wb1 + R[1, 2] * wb2
        w2 = R[2, 0] * wb0 + R[2, 1] * wb1 + R[2, 2] * wb2
        for a in range(members_start[b], members_start[b + 1]):
            k = members[a]
            r0 = R[0, 0] * offsets[k, 0] + R[0, 1] * offsets[k, 1] + R[0, 2] * offsets[k, 2]
            r1 = R[1, 0] * offsets[k, 0] + R[1, 1] * offsets[k, 1] + R[1, 2] * offsets[k, 2]
            r2 = R[2, 0] * offsets[k, 0] + R[2, 1] * offsets[k, 1] + R[2, 2] * offsets[k, 2]
            pos[k, 0] = body_pos[b, 0] + r0
            pos[k, 1] = body_pos[b, 1] + r1
            pos[k, 2] = body_pos[b, 2] + r2
            vel[k, 0] = body_vel[b, 0] + w1 * r2 - w2 * r1
            vel[k, 1] = body_vel[b, 1] + w2 * r0 - w0 * r2
            vel[k, 2] = body_vel[b, 2] + w0 * r1 - w1 * r0
            omega[k, 0] = w0
            omega[k, 1] = w1
            omega[k, 2] = w2


# ---------------------------------------------------------------- mass properties
def sphere_union_mass_properties(centres, radii, density, voxels=48):
    """Volume (m^3), centre (3,) and inertia tensor (3, 3) about it of a union of spheres.

    Midpoint-rule voxel integration over the bounding box (``voxels`` cells along the
    longest axis), so overlapping members are counted once (summing member spheres
    would count the lens of every overlap twice).  A single sphere is exact.
    """
    centres = np.atleast_2d(np.asarray(centres, float))
    radii = np.atleast_1d(np.asarray(radii, float))
    if len(radii) == 1:
        r = radii[0]
        v = 4 / 3 * math.pi * r ** 3
        return v, centres[0].copy(), np.eye(3) * 0.4 * density * v * r * r
    lo = (centres - radii[:, None]).min(0)
    hi = (centres + radii[:, None]).max(0)
    h = (hi - lo).max() / voxels
    axes = [lo[k] + h * (np.arange(int(np.ceil((hi[k] - lo[k]) / h))) + 0.5) for k in range(3)]
    gx, gy, gz = np.meshgrid(*axes, indexing="ij")
    pts = np.stack([gx.ravel(), gy.ravel(), gz.ravel()], 1)
    inside = np.zeros(len(pts), bool)
    for c, r in zip(centres, radii):
        inside |= ((pts - c) ** 2).sum(1) <= r * r
    p = pts[inside]
    dv = h ** 3
    vol = len(p) * dv
    com = p.mean(0)
    d = p - com
    # a voxel's own inertia (h^2/6 per axis pair) matters at coarse resolution
    cov = d.T @ d * dv + np.eye(3) * vol * h * h / 12
    inertia = (np.trace(cov) * np.eye(3) - cov) * density
    return vol, com, inertia


def polyhedron_mass_properties(vertices, faces, density):
    """Volume, centroid and inertia tensor about the centroid of a closed, outward-oriented triangle mesh.

    Sum over the tetrahedra (origin, a, b, c) of signed volume det/6 and second
    moment det * A C0 A^T, C0 = [[2,1,1],[1,2,1],[1,1,2]]/120 the covariance of the
    canonical tetrahedron (Tonon 2004, J. Math. Stat. 1:8; Eberly's formulation).
    I = trace(C) 1 - C (kg m^2).
    """
    v = np.asarray(vertices, float)
    f = np.asarray(faces, np.int64)
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    det = np.einsum("ij,ij->i", a, np.cross(b, c))
    vol = det.sum() / 6.0
    if vol <= 0:
        raise ValueError("block mesh has non-positive volume: faces must be closed with outward normals")
    com = ((a + b + c) * det[:, None]).sum(0) / (24.0 * vol)
    c0 = np.array([[2.0, 1, 1], [1, 2, 1], [1, 1, 2]]) / 120.0
    A = np.stack([a, b, c], axis=2)  # (F, 3, 3), columns the vertices
    cov = np.einsum("f,fij,jk,flk->il", det, A, c0, A)
    cov = cov - vol * np.outer(com, com)
    inertia = (np.trace(cov) * np.eye(3) - cov) * density
    return vol, com, inertia


def principal_frame(inertia):
    """Principal moments (3,) and a proper rotation whose columns are the principal axes."""
    w, vecs = np.linalg.eigh(inertia)
    if np.linalg.det(vecs) < 0:
        vecs[:, 2] *= -1
    return w, vecs


def distribute_mass(offsets, weights, total):
    """Member masses m_k >= 0 with sum m_k = M and sum m_k b_k = 0 (centre of mass at the body origin).

    Gravity acts on the members (the gravity effect pushes m g into every grain), so
    the members' mass must sum to the body's and have its centroid, else gravity
    would exert a torque on the body.  Minimal-norm correction of the volume-
    proportional masses; falls back to them if a member would go negative.
    """
    b = np.asarray(offsets, float)
    m0 = total * np.asarray(weights, float) / np.sum(weights)
    if len(m0) < 4:
        return m0
    A = np.vstack([np.ones(len(m0)), b.T])
    rhs = np.array([total, 0.0, 0.0, 0.0]) - A @ m0
    lam, *_ = np.linalg.lstsq(A @ A.T, rhs, rcond=None)
    m = m0 + A.T @ lam
    if np.all(m > 0) and np.allclose(A @ m, [total, 0, 0, 0], atol=1e-9 * total * (1 + np.abs(b).max())):
        return m
    return m0


class RigidBodies:
    """Arrays of all rigid bodies (clumps first, then blocks) and their member rows in ``grains``."""

    def __init__(self, names, kind, position, velocity, quat, L_body, inertia, mass, members_start, members,
                 blocks=None):
        self.names = list(names)
        self.kind = np.asarray(kind, np.int64)              # 0 clump, 1 block
        self.position = np.ascontiguousarray(position, float)
        self.velocity = np.ascontiguousarray(velocity, float)
        self.quat = np.ascontiguousarray(quat, float)
        self.L_body = np.ascontiguousarray(L_body, float)
        self.inertia = np.ascontiguousarray(inertia, float)
        self.mass = np.ascontiguousarray(mass, float)
        self.members_start = np.asarray(members_start, np.int64)
        self.members = np.asarray(members, np.int64)
        n = len(self.names)
        self.force = np.zeros((n, 3))     # loads not carried by members (block faces), N
        self.torque = np.zeros((n, 3))    # N m about the centre of mass
        self.contact_force = np.zeros((n, 3))   # last step's contact force (probes), N
        self.contact_torque = np.zeros((n, 3))
        # blocks: body index, body-frame vertices, faces (per block lists)
        self.blocks = blocks or []
        self.min_effective_mass = np.inf   # kg, see setup._min_effective_mass

    @property
    def count(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        return self.names.index(name)

    def angular_velocity(self) -> np.ndarray:
        """World angular velocities (B, 3), rad/s."""
        out = np.empty((self.count, 3))
        for b in range(self.count):
            out[b] = rotation_matrix_np(self.quat[b]) @ (self.L_body[b] / self.inertia[b])
        return out

    def kinetic_energy(self) -> float:
        """sum 1/2 M V^2 + 1/2 L_b . (L_b / I) (J)."""
        if self.count == 0:
            return 0.0
        return float(0.5 * np.sum(self.mass * np.sum(self.velocity ** 2, 1))
                     + 0.5 * np.sum(self.L_body ** 2 / self.inertia))

    def angular_momentum(self) -> np.ndarray:
        """World angular momenta about each centre of mass (B, 3), kg m^2/s."""
        return np.array([rotation_matrix_np(self.quat[b]) @ self.L_body[b] for b in range(self.count)])

    def world_vertices(self, i: int) -> np.ndarray:
        """Vertices of block ``i`` (index in ``self.blocks``) in the world frame (m)."""
        blk = self.blocks[i]
        b = blk["body"]
        return self.position[b] + blk["vertices"] @ rotation_matrix_np(self.quat[b]).T

    def world_vertex_velocities(self, i: int) -> np.ndarray:
        blk = self.blocks[i]
        b = blk["body"]
        R = rotation_matrix_np(self.quat[b])
        w = R @ (self.L_body[b] / self.inertia[b])
        r = blk["vertices"] @ R.T
        return self.velocity[b] + np.cross(w, r)


def empty_bodies() -> RigidBodies:
    z = np.zeros((0, 3))
    return RigidBodies([], [], z, z, np.zeros((0, 4)), z, z, np.zeros(0), np.zeros(1, np.int64),
                       np.zeros(0, np.int64))
