"""Geometry and time-step input that makes a run meaningless is refused before anything runs.

Each row edits a shipped case (a 3D box of triangle walls with water, the granular
collapse, the coupled hydrostatic tank) into one bad input: a wall file with a hole,
a degenerate triangle or normals pointing away from the fluid; fluid, a grain or a
probe outside a wall file or inside an obstacle; a ``time.dt`` above the stability
limit of the set-up state (sound speed, contact stiffness; in a coupled run too).
Every row must end with exit code 2, the key named on stderr and no results folder.
"""
from __future__ import annotations

import warnings

import meshio
import numpy as np
import pytest

from particle_code.walls import shapes
from scene import launcher
from tests.conftest import CASES

WALL_BLOCK = '''[[walls]]
name = "tank"
shape = "box"
lo = [0.0, 0.0, 0.0]
hi = [0.1, 0.1, 0.15]
spacing = 0.01
open_top = true
'''
FILE_WALL = '[[walls]]\nname = "tank"\nshape = "file"\npath = "{path}"\n'
OBSTACLE = ('[[walls]]\nname = "pillar"\nshape = "box"\nlo = [{lo}]\nhi = [{hi}]\nspacing = 0.01\n'
            'domain = "outside"\n')


def _stl(path, mesh, drop=None, flip=False, degenerate=False):
    """The wall mesh as an STL file (normals into the domain unless ``flip``)."""
    v, c = mesh.vertices, mesh.cells
    if drop is not None:
        c = np.delete(c, drop, axis=0)
    if flip:
        c = c[:, [0, 2, 1]]
    if degenerate:  # three points on a line, away from the rest
        v = np.concatenate([v, [[0.3, 0.3, 0.3], [0.31, 0.3, 0.3], [0.32, 0.3, 0.3]]])
        c = np.concatenate([c, [[len(v) - 3, len(v) - 2, len(v) - 1]]])
    with warnings.catch_warnings():  # meshio's normal of the zero-area triangle divides by zero
        warnings.simplefilter("ignore", RuntimeWarning)
        meshio.write(path, meshio.Mesh(v, [("triangle", c)]), binary=False)


def _box(open_top=True):
    return shapes.box([0.0, 0.0, 0.0], [0.1, 0.1, 0.15], 0.01, open_top=open_top)


def _side_cell(mesh):
    """A triangle of the side wall x = 0, halfway up."""
    centres = mesh.vertices[mesh.cells].mean(axis=1)
    return int(np.flatnonzero((centres[:, 0] < 1e-9) & (np.abs(centres[:, 2] - 0.075) < 0.006))[0])


def _water_in_a_file(tmp_path, **stl):
    path = tmp_path / "tank.stl"
    mesh = _box()
    if stl.pop("hole", False):
        stl["drop"] = _side_cell(mesh)
    _stl(path, mesh, **stl)
    return [(WALL_BLOCK, FILE_WALL.format(path=path))]


ROWS = [
    # (id, base case, edits (old, new) or a function of tmp_path giving them, text appended, key)
    ("wall_file_with_a_hole", "sph_ww_hydrostatic_box_3d", lambda d: _water_in_a_file(d, hole=True), "",
     "walls[0].path"),
    ("wall_file_degenerate_triangle", "sph_ww_hydrostatic_box_3d", lambda d: _water_in_a_file(d, degenerate=True),
     "", "walls[0].path"),
    ("wall_file_normals_inverted", "sph_ww_hydrostatic_box_3d", lambda d: _water_in_a_file(d, flip=True), "",
     "walls[0].flip_normals"),
    ("fluid_past_a_wall_file", "sph_ww_hydrostatic_box_3d",
     lambda d: _water_in_a_file(d) + [("max = [0.1, 0.1, 0.1]", "max = [0.2, 0.1, 0.1]")], "", "fluid.regions[0]"),
    ("probe_outside_a_wall_file", "sph_ww_hydrostatic_box_3d", lambda d: _water_in_a_file(d),
     '\n[[probes]]\nname = "p"\nkind = "pressure"\npoint = [0.05, 0.05, -0.02]\n', "probes[1].point"),
    ("fluid_in_an_obstacle", "sph_ww_hydrostatic_box_3d", lambda d: [],
     "\n" + OBSTACLE.format(lo="0.03, 0.03, 0.0", hi="0.06, 0.06, 0.05"), "fluid.regions[0]"),
    ("probe_in_an_obstacle", "sph_ww_hydrostatic_box_3d",
     lambda d: [("max = [0.1, 0.1, 0.1]", "max = [0.1, 0.03, 0.1]")],
     "\n" + OBSTACLE.format(lo="0.03, 0.05, 0.0", hi="0.06, 0.08, 0.05")
     + '\n[[probes]]\nname = "p"\nkind = "pressure"\npoint = [0.045, 0.065, 0.02]\n', "probes[1].point"),
    ("gauge_in_an_obstacle", "sph_ww_hydrostatic_box_3d",
     lambda d: [("max = [0.1, 0.1, 0.1]", "max = [0.1, 0.03, 0.1]")],
     "\n" + OBSTACLE.format(lo="0.03, 0.05, 0.0", hi="0.06, 0.08, 0.05")
     + '\n[[probes]]\nname = "h"\nkind = "water_height"\npoint = [0.045, 0.065, 0.01]\n', "probes[1].point"),
    ("grain_in_an_obstacle", "dem_granular_collapse", lambda d: [],
     "\n" + OBSTACLE.format(lo="0.1, 0.0, 0.0", hi="0.14, 0.03, 0.05")
     + '\n[[granular.spheres]]\nposition = [0.12, 0.015, 0.02]\nradius = 0.004\nmaterial = "{material}"\n',
     "granular.spheres[0].position"),
    ("block_outside_the_walls", "dem_granular_collapse", lambda d: [],
     '\n[effects.block_contact]\n[[granular.blocks]]\nposition = [0.5, 0.015, 0.05]\nsize = [0.02, 0.02, 0.02]\nmaterial = "{material}"\n',
     "granular.blocks[0]"),
    ("clump_member_through_the_floor", "dem_granular_collapse", lambda d: [],
     '\n[[granular.clumps]]\nposition = [0.05, 0.015, 0.02]\nmaterial = "{material}"\n'
     '[[granular.clumps.members]]\noffset = [0.0, 0.0, 0.0]\nradius = 0.004\n'
     '[[granular.clumps.members]]\noffset = [0.0, 0.0, -0.018]\nradius = 0.004\n', "granular.clumps[0]"),
    ("dt_above_the_sound_speed_limit", "sph_ww_hydrostatic_box_3d", lambda d: [("end = 0.5", "end = 0.5\ndt = 5e-3")],
     "", "time.dt"),
    ("dt_above_the_contact_limit", "dem_granular_collapse", lambda d: [("end = 0.4", "end = 0.4\ndt = 1e-2")], "",
     "time.dt"),
    ("coupled_dt_above_the_limit", "fsi_hydrostatic_tank", lambda d: [("[time]\n", "[time]\ndt = 1e-2\n")], "",
     "time.dt"),
]


@pytest.mark.parametrize("row", ROWS, ids=[r[0] for r in ROWS])
def test_bad_geometry_exit_2_names_key_writes_nothing(tmp_path, capsys, row):
    case_id, base, edits, append, key = row
    text = (CASES / f"{base}.toml").read_text()
    for old, new in edits(tmp_path):
        assert old in text, f"row {case_id}: {old!r} not in {base}.toml"
        text = text.replace(old, new, 1)
    if "{material}" in append:
        import tomllib

        append = append.replace("{material}", tomllib.loads(text)["granular"]["materials"][0]["name"])
    path = tmp_path / f"{case_id}.toml"
    path.write_text(text + append)
    out = tmp_path / "results"
    try:
        code = launcher.main([str(path), "--out", str(out)])
    except SystemExit as stop:  # refused while the case was read
        code = stop.code
    err = capsys.readouterr().err
    assert code == 2, err[-3000:]
    assert key in err, err[-3000:]
    assert not out.exists()


def test_coupled_refusal_into_an_existing_folder_leaves_it_as_it_was(tmp_path, capsys):
    """Both programs start (and beat their heartbeats) before the particle side refuses the step:
    into a folder that exists, exit 2 leaves what the user had there and nothing of the run."""
    text = (CASES / "fsi_hydrostatic_tank.toml").read_text().replace("[time]\n", "[time]\ndt = 1e-2\n", 1)
    path = tmp_path / "coupled_dt.toml"
    path.write_text(text)
    out = tmp_path / "results"
    out.mkdir()
    (out / "notes.txt").write_text("the user's own file")
    code = launcher.main([str(path), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2, err[-3000:]
    assert "time.dt" in err
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]
