"""``WallMesh``: the triangle-patch (3D) or line-segment (2D) wall shared by SPH and DEM.

A wall mesh is arrays: vertex coordinates (m), cell connectivity, vertex
velocities (m/s) and a region per cell (which case-file wall the cell came from,
used for force probes and prescribed motion).  Topology (unique edges) is
derived once; geometry (normals, areas, pseudonormals, curvature) is derived
again by ``move_to`` whenever the vertices move (prescribed motion or the FEM
interface displacements).  The arithmetic lives in ``geometry`` and
``curvature``; this class only wires it.

Orientation: the cell normal points INTO the domain, the side where particles
live.  3D triangle (a, b, c): n = (b - a) x (c - a) normalised (right-hand rule).
2D segment (a, b): the left normal of b - a (a counter-clockwise polygon has
inward normals).  All generators in ``shapes`` follow this.

Feature ids (DEM contacts, ``query.sphere_contacts``): one integer per face,
edge and vertex of the whole mesh, so that a contact with a shared edge or
vertex is one contact whichever triangle found it:

    face c   -> c
    edge e   -> n_cells + e                 (3D only; in 2D the cells are the edges)
    vertex v -> n_cells + n_edges + v
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import curvature as _curv
from . import geometry as _geo

FEATURE_FACE, FEATURE_EDGE, FEATURE_VERTEX = 0, 1, 2


@dataclass(eq=False)
class WallMesh:
    """Wall cells and their derived topology and geometry.

    Given: ``vertices`` (V, dim) float64 m; ``cells`` (C, dim) int64 (triangles in
    3D, segments in 2D; vertical axis = last); ``vertex_velocity`` (V, dim) m/s
    (default 0); ``cell_region`` (C,) int32 index into ``region_names``
    (default all 0, one region "wall"); ``crease_angle`` rad, the normal jump
    above which an edge counts as sharp for the curvature.

    Derived once (topology): ``edges`` (E, 2) int64 unique sorted vertex pairs and
    ``cell_edges`` (C, 3) int64 (edge of ab, bc, ca), ``edge_cell_count`` (E,);
    in 2D ``edges`` is (0, 2) and ``cell_edges`` (C, 0).

    Derived by ``move_to`` (geometry): ``cell_normal`` (C, dim) unit, into the
    domain; ``cell_area`` (C,) m^2 (m in 2D); ``vertex_normal`` (V, dim)
    angle-weighted pseudonormal and ``edge_normal`` (E, dim) edge pseudonormal
    (Baerentzen & Aanaes 2005); ``vertex_curvature`` (V,) signed mean curvature
    1/m and ``curvature_normal`` (V, dim) (Meyer et al. 2003, see
    ``curvature``); ``crease`` (V,) bool; ``corner_curvature`` (C, dim), the
    value each cell uses at its corners.
    """

    vertices: np.ndarray
    cells: np.ndarray
    vertex_velocity: np.ndarray | None = None
    cell_region: np.ndarray | None = None
    region_names: list[str] = field(default_factory=lambda: ["wall"])
    crease_angle: float = _curv.DEFAULT_CREASE_ANGLE

    edges: np.ndarray = field(init=False, repr=False)
    cell_edges: np.ndarray = field(init=False, repr=False)
    edge_cell_count: np.ndarray = field(init=False, repr=False)
    cell_normal: np.ndarray = field(init=False, repr=False)
    cell_area: np.ndarray = field(init=False, repr=False)
    vertex_normal: np.ndarray = field(init=False, repr=False)
    edge_normal: np.ndarray = field(init=False, repr=False)
    vertex_curvature: np.ndarray = field(init=False, repr=False)
    curvature_normal: np.ndarray = field(init=False, repr=False)
    crease: np.ndarray = field(init=False, repr=False)
    corner_curvature: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        v = np.ascontiguousarray(self.vertices, dtype=np.float64)
        if v.ndim != 2 or v.shape[1] not in (2, 3):
            raise ValueError(f"WallMesh: vertices must be (V, 2) or (V, 3); got shape {v.shape}")
        dim = v.shape[1]
        c = np.ascontiguousarray(self.cells, dtype=np.int64)
        if c.ndim != 2 or c.shape[1] != dim:
            kind = "triangles (C, 3)" if dim == 3 else "segments (C, 2)"
            raise ValueError(f"WallMesh: in {dim}D the cells must be {kind}; got shape {c.shape}")
        if c.size and (c.min() < 0 or c.max() >= v.shape[0]):
            raise ValueError(f"WallMesh: cell vertex index out of range 0..{v.shape[0] - 1}")
        if not np.all(np.isfinite(v)):
            raise ValueError("WallMesh: vertices contain NaN or inf")
        if self.cell_region is None:
            self.cell_region = np.zeros(c.shape[0], dtype=np.int32)
        self.cell_region = np.ascontiguousarray(self.cell_region, dtype=np.int32)
        if self.cell_region.shape != (c.shape[0],):
            raise ValueError(f"WallMesh: cell_region must be ({c.shape[0]},); got {self.cell_region.shape}")
        if c.shape[0] and (self.cell_region.min() < 0 or self.cell_region.max() >= len(self.region_names)):
            raise ValueError(f"WallMesh: cell_region refers to a region beyond region_names "
                             f"{self.region_names}")
        self.region_names = list(self.region_names)
        self.vertices, self.cells = v, c
        if dim == 3:
            self.edges, self.cell_edges = _geo.unique_edges(c)
        else:
            self.edges = np.zeros((0, 2), dtype=np.int64)
            self.cell_edges = np.zeros((c.shape[0], 0), dtype=np.int64)
        self.edge_cell_count = _geo.edge_cell_count(self.cell_edges, self.edges.shape[0])
        self.move_to(v, self.vertex_velocity)

    # -- shape ----------------------------------------------------------------
    @property
    def dim(self) -> int:
        return self.vertices.shape[1]

    @property
    def n_vertices(self) -> int:
        return self.vertices.shape[0]

    @property
    def n_cells(self) -> int:
        return self.cells.shape[0]

    @property
    def n_edges(self) -> int:
        return self.edges.shape[0]

    @property
    def n_features(self) -> int:
        """Number of feature ids (faces + edges + vertices)."""
        return self.n_cells + self.n_edges + self.n_vertices

    # -- geometry ---------------------------------------------------------------
    def move_to(self, new_vertices, new_velocities=None) -> None:
        """Put the vertices at ``new_vertices`` (V, dim) m with velocities (V, dim) m/s.

        ``new_velocities=None`` means the wall is at rest.  Topology is kept; every
        derived geometric array is recomputed.
        """
        v = np.ascontiguousarray(new_vertices, dtype=np.float64)
        if v.shape != self.vertices.shape:
            raise ValueError(f"move_to: vertices must keep shape {self.vertices.shape}; got {v.shape}")
        if new_velocities is None:
            vel = np.zeros_like(v)
        else:
            vel = np.ascontiguousarray(new_velocities, dtype=np.float64)
            if vel.shape != v.shape:
                raise ValueError(f"move_to: velocities must have shape {v.shape}; got {vel.shape}")
        self.vertices, self.vertex_velocity = v, vel
        self.cell_normal, self.cell_area = _geo.cell_normals_and_areas(v, self.cells)
        self.vertex_normal = _geo.vertex_pseudonormals(v, self.cells, self.cell_normal)
        self.edge_normal = _geo.edge_pseudonormals(self.cell_edges, self.cell_normal, self.n_edges)
        self.vertex_curvature, self.curvature_normal = _curv.vertex_mean_curvature(
            v, self.cells, self.vertex_normal)
        self.crease = _curv.crease_vertices(v, self.cells, self.cell_normal, self.cell_edges,
                                            self.edges, self.crease_angle)
        self.corner_curvature = _curv.corner_curvature(self.cells, self.vertex_curvature, self.crease)

    # -- regions and features --------------------------------------------------
    def region_index(self, name: str) -> int:
        try:
            return self.region_names.index(name)
        except ValueError:
            raise KeyError(f"no wall region {name!r}; known: {', '.join(self.region_names)}") from None

    def region_cells(self, name: str) -> np.ndarray:
        """Indices of the cells of one region."""
        return np.nonzero(self.cell_region == self.region_index(name))[0]

    def region_vertices(self, name: str) -> np.ndarray:
        """Indices of the vertices used by the cells of one region."""
        return np.unique(self.cells[self.region_cells(name)])

    def decode_feature(self, feature_id):
        """(kind, index) arrays for feature ids: kind 0 face (cell), 1 edge, 2 vertex."""
        fid = np.asarray(feature_id, dtype=np.int64)
        kind = np.where(fid < self.n_cells, FEATURE_FACE,
                        np.where(fid < self.n_cells + self.n_edges, FEATURE_EDGE, FEATURE_VERTEX))
        index = fid - np.where(kind == FEATURE_FACE, 0,
                               np.where(kind == FEATURE_EDGE, self.n_cells, self.n_cells + self.n_edges))
        return kind, index

    def misoriented_edges(self) -> np.ndarray:
        """Shared edges walked the same way by both cells (normals flip across them)."""
        return _geo.misoriented_edges(self.cells, self.cell_edges, self.n_edges)

    def copy(self) -> "WallMesh":
        return WallMesh(self.vertices.copy(), self.cells.copy(), self.vertex_velocity.copy(),
                        self.cell_region.copy(), list(self.region_names), self.crease_angle)
