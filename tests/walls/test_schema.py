"""The [[walls]] case section: validation, cross-field checks naming the key, build_walls."""
import numpy as np
import pytest

from particle_code.walls import shapes
from particle_code.walls.schema import SECTIONS, build_walls, check_case
from scene.schema import CaseError, _Context, validate_table


def _case(walls, dimension=3, structure=None, base_dir="."):
    from pathlib import Path
    ctx = _Context(file="case.toml", base_dir=Path(base_dir), dimension=dimension)
    case = validate_table({"walls": walls}, SECTIONS, ctx)
    case["case"] = {"dimension": dimension}
    case["structure"] = structure
    check_case(case, "case.toml")
    return case


def _error(walls, **kw):
    with pytest.raises(CaseError) as err:
        _case(walls, **kw)
    return err.value


TANK = {"name": "tank", "shape": "cylinder", "radius": 0.5, "height": 1.0, "spacing": 0.1}


def test_build_walls_merges_regions_in_entry_order(tmp_path):
    import meshio
    block = shapes.box([0, 0, 0], [0.1, 0.1, 0.1], 0.05, inward=False)
    meshio.write(tmp_path / "block.stl", meshio.Mesh(block.vertices, [("triangle", block.cells)]))
    case = _case([TANK,
                  {"name": "ball", "shape": "sphere", "center": [0, 0, 0.5], "radius": 0.1,
                   "spacing": 0.05, "domain": "outside"},
                  {"name": "block", "shape": "file", "path": "block.stl"}], base_dir=tmp_path)
    m = build_walls(case)
    assert m.region_names == ["tank", "ball", "block"]
    assert len(m.region_cells("block")) == block.n_cells
    ball = m.region_cells("ball")
    cen = m.vertices[m.cells[ball]].mean(1)
    assert np.all(np.einsum("ij,ij->i", m.cell_normal[ball], cen - [0, 0, 0.5]) > 0)   # outward
    assert case["walls"][0]["base"] is True


def test_fem_interface_region_and_motion():
    case = _case([TANK, {"name": "shell", "shape": "fem_interface"}], structure={"x": 1})
    m = build_walls(case)
    assert m.region_names == ["tank", "shell"] and len(m.region_cells("shell")) == 0
    tri = (np.array([[0, 0, 2.0], [1, 0, 2.0], [0, 1, 2.0]]), np.array([[0, 1, 2]]))
    m = build_walls(case, fem_surface=tri)
    assert len(m.region_cells("shell")) == 1 and np.all(m.cell_region[m.region_cells("shell")] == 1)


def test_2d_case():
    case = _case([{"name": "tank", "shape": "rectangle", "lo": [0, 0], "hi": [1, 0.5], "spacing": 0.05,
                   "open_top": True},
                  {"name": "drop", "shape": "circle", "center": [0.5, 0.3], "radius": 0.05, "spacing": 0.01,
                   "domain": "outside"}],
                 dimension=2)
    m = build_walls(case)
    assert m.dim == 2 and m.region_names == ["tank", "drop"]




def test_errors_name_the_key(tmp_path):
    cases = [
        ([{k: v for k, v in TANK.items() if k != "spacing"}], {}, "walls[0].spacing", "required"),
        ([dict(TANK, spacing=2.0)], {}, "walls[0].spacing", "smallest size"),
        ([TANK, dict(TANK)], {}, "walls[1].name", "unique"),
        ([{"name": "b", "shape": "box", "lo": [0, 0, 0], "hi": [1, 0, 1], "spacing": 0.1}], {},
         "walls[0].hi", "exceed"),
        ([TANK], {"dimension": 2}, "walls[0].shape", "3D shape"),
        ([dict(TANK, motion="translate_sine")], {}, "walls[0].motion", "unknown key"),
        ([{"name": "s", "shape": "fem_interface"}], {}, "walls[0].shape", "[structure]"),
        ([{"name": "s", "shape": "fem_interface", "spacing": 0.1}], {"structure": {}}, "walls[0].spacing",
         "not used"),
        ([dict(TANK, shape="cone")], {}, "walls[0].shape", "expected one of"),
        ([dict(TANK, radius=-1.0)], {}, "walls[0].radius", "> 0"),
        ([dict(TANK, colour="red")], {}, "walls[0].colour", "unknown key"),
        ([{"name": "f", "shape": "file", "path": "missing.stl"}], {}, "walls[0].path", "not found"),
        ([{"name": "f", "shape": "file", "path": "quad.vtu"}], {}, "walls[0].path", "only triangle"),
    ]
    import meshio
    meshio.write(tmp_path / "quad.vtu", meshio.Mesh(np.eye(4, 3), [("quad", np.array([[0, 1, 2, 3]]))]))
    for walls, kw, key, text in cases:
        err = _error(walls, base_dir=tmp_path, **kw)
        assert err.key == key and text in err.message, (key, err)
        assert str(err).startswith("case.toml: " + key)
