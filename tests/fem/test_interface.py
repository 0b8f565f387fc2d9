"""Wet-surface triangle patches: force and moment transfer, orientation, motion out, file import."""
import numpy as np
import pytest

from tests.fem.conftest import STEEL, make_case
from fem_code.model import StructuralModel, StructuralSolver


def small_tank(**iface):
    return make_case({
        "geometry": {"kind": "cylindrical_tank", "radius": 1.0, "height": 0.6, "wall_thickness": 0.02,
                     "base_thickness": 0.02, "roof": "open", "base": "clamped", "sector": "quarter"},
        "mesh": {"circumferential": 8, "elements_per_bending_length": 2, "element_size": 0.2},
        "material": dict(STEEL), "interface": {"region": "wetted", **iface}})


def resultants(x, f):
    return f.sum(0), np.cross(x, f).sum(0)


@pytest.mark.parametrize("transfer", ["consistent", "nodal"])
def test_vertex_forces_keep_force_and_moment(transfer):
    m = StructuralModel(small_tank(transfer=transfer))
    I = m.interface
    F = np.random.default_rng(1).normal(size=(I.nvertices, 3)) * 100.0
    f = I.load_vector(F)
    x = m.basis.doflocs[:, 0::3].T                         # node of every scalar DOF
    Fa, Ma = resultants(I.vertices, F)
    Fb, Mb = resultants(x, f.reshape(-1, 3))
    scale = np.abs(F).sum()
    print(f"{transfer}: force error {np.abs(Fa - Fb).max() / scale:.1e}, moment error "
          f"{np.abs(Ma - Mb).max() / scale:.1e} (relative to sum |F|)")
    assert np.abs(Fa - Fb).max() < 1e-12 * scale
    assert np.abs(Ma - Mb).max() < 1e-12 * scale * 2.0   # lever arms up to ~1.4 m


def test_patches_face_the_liquid_and_motion_comes_out_at_the_vertices():
    m = StructuralModel(small_tank())
    I = m.interface
    assert I.triangles.shape[1] == 3 and I.triangles.max() < I.nvertices
    a, b, c = (I.vertices[I.triangles[:, k]] for k in range(3))
    n = np.cross(b - a, c - a)
    centre = (a + b + c) / 3
    on_base = np.abs(centre[:, 2]) < 1e-9
    assert np.all(n[on_base, 2] > 0)                         # base: normal up, into the liquid
    radial = np.einsum("ij,ij->i", n[~on_base, :2], centre[~on_base, :2])
    assert np.all(radial < 0)                                # wall: normal toward the axis
    # every wetted facet is covered once: patch area = wetted area of the faceted mesh
    area = 0.5 * np.linalg.norm(n, axis=1).sum()
    from fem_code.loads import region_area
    assert area == pytest.approx(region_area(m.basis, m.mesh, "wetted"), rel=1e-12)
    # a uniform traction on the patches moves the wall; vertex motion = nodal DOFs
    solver = StructuralSolver(m, dt=1e-4)
    solver.init()
    F = I.triangle_forces_to_vertices(np.tile([0.0, 0.0, -1000.0], (len(I.triangles), 1)))
    assert F.sum(0)[2] == pytest.approx(-1000.0 * area)
    solver.step(F)
    d = solver.interface_displacements()
    assert d.shape == (I.nvertices, 3)
    assert np.array_equal(d, solver.u.reshape(-1, 3)[I.nodes])
    assert np.array_equal(solver.interface_velocities(), solver.v.reshape(-1, 3)[I.nodes])


def test_tet_mesh_file_import(tmp_path):
    """A P2 tetrahedral cantilever read from a .vtu file: regions from planes, tip load."""
    import meshio
    from skfem import MeshTet

    x = np.linspace(0, 1.0, 13)
    y = np.linspace(0, 0.1, 3)
    mesh = MeshTet.init_tensor(x, y, y)
    meshio.write_points_cells(tmp_path / "beam.vtu", mesh.p.T, [("tetra", mesh.t.T)])
    case = make_case({
        "geometry": {"kind": "mesh_file", "file": str(tmp_path / "beam.vtu"),
                     "regions": [{"name": "root", "axis": "x", "value": 0.0},
                                 {"name": "tip", "axis": "x", "value": 1.0}]},
        "material": dict(STEEL), "supports": [{"region": "root"}],
        "loads": [{"kind": "traction", "region": "tip", "force": [0, 0, -1000.0]}],
        "interface": {"region": "tip"}})
    m = StructuralModel(case)
    u = m.static()
    w = -m.vertex_field(u)[np.isclose(m.mesh.p[0], 1.0), 2].mean()
    ref = 1000.0 / (3 * STEEL["E"] * 0.1 ** 4 / 12)
    print(f"P2 tet cantilever tip deflection / Euler-Bernoulli: {w / ref:.4f}")
    assert 0.95 < w / ref < 1.05
    assert len(m.interface.triangles) == len(m.mesh.boundaries["tip"])   # one triangle per tet facet
