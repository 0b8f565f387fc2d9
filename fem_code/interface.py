"""The wet surface as triangle patches, and the load/motion transfer across it.

Patches: the boundary facets of the named interface region.  Vertices are the
corner nodes of those facets (mesh vertices); a quadrilateral facet (hexahedral
mesh) is split along its shorter diagonal into two triangles.  Triangles are
ordered counter-clockwise seen from the fluid side, so (b - a) x (c - a) is the
outward normal of the structure (pointing into the fluid).

Quadratic elements: mid-side (and face-centre) nodes are NOT patch vertices.
Forces F_v given at the vertices are turned into a traction field tau that is
linear (bilinear on quadrilateral faces) between the corner nodes, by solving
M_s tau = F with the consistent surface mass M_s,ab = int_S phi_a phi_b dA of the
corner-node (P1/Q1) face functions.  Then tau is integrated against every
basis function of the structural element, corner and mid-side alike:
f_i = int_S N_i tau dA.  Because sum_i N_i = 1 and sum_i x_i N_i = x
(the element reproduces linear fields) and the same quadrature builds M_s and
f, sum_i f_i = sum_v F_v and sum_i x_i x f_i = sum_v x_v x F_v to round-off
(shown in tests/fem/test_interface.py).  ``transfer="nodal"`` instead puts F_v
directly on the corner node (also exact in force and moment; mid-side nodes get
nothing, a coarser load distribution).  Motion goes out at the same vertices:
the corner-node displacement and velocity.  Units: m, N, m/s.
"""
from __future__ import annotations

import numpy as np
from scipy.sparse.linalg import splu
from skfem import BilinearForm, FacetBasis

from .assembly import scalar_element
from .supports import region_facets


class Interface:
    """Triangle patches of a region and the vertex-force -> load-vector map."""

    def __init__(self, mesh, order: int, region: str, transfer: str = "consistent"):
        facets = region_facets(mesh, region)
        if len(facets) == 0:
            raise ValueError(f"interface region {region!r} has no facets")
        self.region = region
        self.transfer = transfer
        corners = mesh.facets[:, facets]
        self.nodes = np.unique(corners)               # mesh vertex numbers of the patch vertices
        self.vertices = mesh.p[:, self.nodes].T.copy()  # (V, 3) m
        local = np.searchsorted(self.nodes, corners)
        self.triangles = _triangulate(mesh, facets, local, self.vertices)  # (T, 3) int
        self.ndof = 3 * _nscalar(mesh, order)
        self.dofs = (3 * self.nodes[:, None] + np.arange(3)[None, :])      # (V, 3) global DOFs
        if transfer == "consistent" and corners.shape[0] == 4:
            Ms, self._B = _triangle_hat_maps(mesh, order, facets, self.vertices, self.triangles)
            self._Ms = splu(Ms.tocsc(), permc_spec="MMD_AT_PLUS_A")
        elif transfer == "consistent":
            q1 = scalar_element(mesh, 1)
            qn = scalar_element(mesh, order)
            fb1 = FacetBasis(mesh, q1, facets=facets, intorder=2 * order + 2)
            fbn = FacetBasis(mesh, qn, facets=facets, intorder=2 * order + 2)
            mass = BilinearForm(lambda u, v, w: u * v)
            Ms = mass.assemble(fb1).tocsr()[self.nodes][:, self.nodes]
            self._Ms = splu(Ms.tocsc(), permc_spec="MMD_AT_PLUS_A")
            self._B = mass.assemble(fb1, fbn).tocsr()[:, self.nodes]  # (N_scalar, V)
        elif transfer != "nodal":
            raise ValueError(f"unknown transfer {transfer!r}; use 'consistent' or 'nodal'")

    @property
    def nvertices(self) -> int:
        return len(self.nodes)

    def load_vector(self, forces: np.ndarray) -> np.ndarray:
        """Global load vector (N) from vertex forces ``forces`` (V, 3) in N."""
        F = np.asarray(forces, dtype=float).reshape(self.nvertices, 3)
        f = np.zeros(self.ndof)
        if self.transfer == "nodal":
            f[self.dofs] = F
            return f
        tau = self._Ms.solve(F)                      # (V, 3) N/m^2
        for c in range(3):
            f[c::3] = self._B @ tau[:, c]
        return f

    def gather(self, field: np.ndarray) -> np.ndarray:
        """Vertex values (V, 3) of a full-length DOF vector (displacement, velocity)."""
        return field[self.dofs]

    def triangle_forces_to_vertices(self, tractions: np.ndarray) -> np.ndarray:
        """Per-triangle uniform tractions (T, 3) in Pa -> vertex forces (V, 3) in N:
        a third of A_T t_T to each vertex, which keeps force and moment (the
        resultant of a uniform traction acts at the centroid)."""
        a, b, c = (self.vertices[self.triangles[:, k]] for k in range(3))
        area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
        F = np.zeros((self.nvertices, 3))
        for k in range(3):
            np.add.at(F, self.triangles[:, k], (area[:, None] * tractions) / 3.0)
        return F


def _nscalar(mesh, order: int) -> int:
    from skfem import Basis

    return Basis(mesh, scalar_element(mesh, order), intorder=1).N


def _triangle_hat_maps(mesh, order: int, facets, verts, triangles):
    """Surface mass M_s (V, V) and load map B (N_scalar, V) of the triangle hats on quad facets.

    The particle side computes its vertex loads on the exported triangles (two
    per quadrilateral facet), i.e. against the hat functions phi_a that are
    linear on each triangle.  The traction is reconstructed in the same space:
    M_s,ab = int phi_a phi_b dA, f_i = int N_i tau dA with tau = sum_b phi_b tau_b.
    (With the facets' bilinear Q1 functions instead, the triangle loads of a
    uniform pressure come back as a checkerboard traction.)  The hats are
    evaluated at the facet quadrature points through the barycentric
    coordinates of the point's projection on the facet's nearer triangle;
    sum_a phi_a = 1 at every point, so total force and moment stay exact in the
    discrete sense whatever the quadrature error of the kinked integrand.
    """
    from scipy.sparse import coo_matrix

    fbn = FacetBasis(mesh, scalar_element(mesh, order), facets=facets, intorder=2 * order + 6)
    x = np.asarray(fbn.global_coordinates())      # (3, F, Q)
    w = fbn.dx                                    # (F, Q) quadrature weights times the area element
    nf, nq = w.shape
    nv = len(verts)
    tri = triangles.reshape(nf, 2, 3)             # _triangulate writes two triangles per quad, in facet order
    best = np.full((nf, nq), -np.inf)
    lam = np.zeros((nf, nq, 3))
    who = np.zeros((nf, nq, 3), dtype=np.int64)
    for h in range(2):
        a, b, c = (verts[tri[:, h, k]] for k in range(3))   # (F, 3)
        e1, e2 = b - a, c - a
        d = np.moveaxis(x, 0, -1) - a[:, None, :]            # (F, Q, 3)
        g11, g12, g22 = (e1 * e1).sum(1), (e1 * e2).sum(1), (e2 * e2).sum(1)
        det = g11 * g22 - g12 * g12
        r1, r2 = (d * e1[:, None]).sum(2), (d * e2[:, None]).sum(2)
        l1 = (g22[:, None] * r1 - g12[:, None] * r2) / det[:, None]
        l2 = (g11[:, None] * r2 - g12[:, None] * r1) / det[:, None]
        bary = np.stack([1 - l1 - l2, l1, l2], axis=-1)     # (F, Q, 3)
        worst = bary.min(axis=-1)
        take = worst > best
        best = np.where(take, worst, best)
        lam[take] = bary[take]
        who[take] = np.broadcast_to(tri[:, h, None, :], (nf, nq, 3))[take]
    lam = np.clip(lam, 0.0, None)
    lam /= lam.sum(axis=-1, keepdims=True)
    # M_s: sum over points of w phi_a phi_b for the three hats of the point's triangle
    rows = np.repeat(who, 3, axis=-1).ravel()
    cols = np.tile(who, (1, 1, 3)).ravel()
    vals = (w[..., None, None] * lam[..., :, None] * lam[..., None, :]).reshape(nf, nq, 9).ravel()
    Ms = coo_matrix((vals, (rows, cols)), shape=(nv, nv)).tocsr()
    # B: sum over points of w N_i phi_b
    r, c, v = [], [], []
    for k in range(fbn.element_dofs.shape[0]):
        Nk = np.asarray(fbn.basis[k][0])                     # (F, Q)
        r.append(np.broadcast_to(fbn.element_dofs[k][:, None, None], (nf, nq, 3)).ravel())
        c.append(who.ravel())
        v.append(((w * Nk)[..., None] * lam).ravel())
    B = coo_matrix((np.concatenate(v), (np.concatenate(r), np.concatenate(c))), shape=(fbn.N, nv)).tocsr()
    return Ms, B


def _triangulate(mesh, facets, local, verts) -> np.ndarray:
    """Triangles (T, 3) over the facets, counter-clockwise seen from outside the solid."""
    centroid_el = mesh.p[:, mesh.t[:, mesh.f2t[0, facets]]].mean(axis=1).T  # (F, 3)
    tris = []
    for j in range(local.shape[1]):
        ids = local[:, j]
        P = verts[ids]
        if len(ids) == 4:
            # order the quad's corners cyclically around its centre
            c = P.mean(axis=0)
            n = np.cross(P[1] - P[0], P[2] - P[0])
            if np.linalg.norm(n) < 1e-14 * np.ptp(P) ** 2:
                n = np.cross(P[1] - P[0], P[3] - P[0])
            e1 = P[0] - c
            e2 = np.cross(n, e1)
            ang = np.arctan2((P - c) @ e2, (P - c) @ e1)
            ids, P = ids[np.argsort(ang)], P[np.argsort(ang)]
            if np.linalg.norm(P[2] - P[0]) <= np.linalg.norm(P[3] - P[1]):
                cand = [(ids[0], ids[1], ids[2]), (ids[0], ids[2], ids[3])]
            else:
                cand = [(ids[0], ids[1], ids[3]), (ids[1], ids[2], ids[3])]
        else:
            cand = [tuple(ids)]
        for tri in cand:
            a, b, cc = verts[list(tri)]
            if np.cross(b - a, cc - a) @ (a - centroid_el[j]) < 0:
                tri = (tri[0], tri[2], tri[1])
            tris.append(tri)
    return np.asarray(tris, dtype=np.int64)
