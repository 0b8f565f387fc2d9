"""Bad input is refused before any work: exit code 2, the key named, nothing written.

Each row starts from a valid small case and breaks one thing, as users do.
"""
from __future__ import annotations

import pytest

from scene import launcher
from tests.conftest import run_case

VALID = """\
[case]
name = "bad_input_probe"
dimension = 2

[time]
end = 0.01

[fluid]
spacing = 0.02
sound_speed = 20.0

[[fluid.regions]]
shape = "rectangle"
min = [0.0, 0.0]
max = [0.2, 0.1]

[effects.gravity]
[effects.fluid_neighbours]
[effects.continuity_density]
[effects.tait_eos]
[effects.pressure_gradient]
[effects.artificial_viscosity]
alpha = 0.02
[effects.leapfrog]
[effects.particle_walls]
[[effects.particle_walls.regions]]
shape = "container"
min = [0.0, 0.0]
max = [0.2, 0.2]

[[probes]]
name = "p_bottom"
kind = "pressure"
point = [0.1, 0.02]
"""

# (id, text replacements applied to VALID (old -> new) or extra text appended, key expected in the message)
CASES = [
    ("toml_syntax", [("[time]", "[time")], "not valid TOML"),
    ("unknown_section", [("[time]", "[timing]")], "timing"),
    ("misspelt_key", [("spacing = 0.02", "spaceing = 0.02")], "fluid.spaceing"),
    ("misspelt_effect", [("[effects.tait_eos]", "[effects.tait_eqs]")], "effects.tait_eqs"),
    ("negative_density", [("spacing = 0.02", "spacing = 0.02\nrest_density = -1000.0")], "fluid.rest_density"),
    ("zero_spacing", [("spacing = 0.02", "spacing = 0.0")], "fluid.spacing"),
    ("units_as_text", [("spacing = 0.02", 'spacing = "2 cm"')], "fluid.spacing"),
    ("negative_end_time", [("end = 0.01", "end = -1.0")], "time.end"),
    ("missing_end_time", [("end = 0.01", "")], "time.end"),
    ("bad_dimension", [("dimension = 2", "dimension = 4")], "case.dimension"),
    ("vector_wrong_length", [("point = [0.1, 0.02]", "point = [0.1, 0.02, 0.0]")], "probes[0].point"),
    ("unknown_probe_kind", [('kind = "pressure"', 'kind = "presure"')], "probes[0].kind"),
    ("bad_kernel_name", [("sound_speed = 20.0", 'sound_speed = 20.0\nkernel = "cubic_spline_typo"')],
     "fluid.kernel"),
    ("cfl_out_of_range", [("end = 0.01", "end = 0.01\ncfl = 2.5")], "time.cfl"),
    ("effect_param_wrong_type", [("alpha = 0.02", 'alpha = "high"')], "effects.artificial_viscosity.alpha"),
    ("unknown_effect_param", [("alpha = 0.02", "alfa = 0.02")], "effects.artificial_viscosity.alfa"),
    ("missing_geometry_file", [], "walls[0]"),  # appended below
    ("unknown_section_near_known", [("[fluid]", "[fluid_off]")], "fluid_off"),
    ("effect_dependency_missing", [("[effects.fluid_neighbours]\n", "")], "needs effect 'fluid_neighbours'"),
    ("effect_needs_missing_section",
     [('[fluid]\nspacing = 0.02\nsound_speed = 20.0\n\n[[fluid.regions]]\nshape = "rectangle"\n'
       'min = [0.0, 0.0]\nmax = [0.2, 0.1]\n', "")], "effects.fluid_neighbours"),
    ("duplicate_probe_name", [], "probes[1].name"),  # appended below
    ("structure_without_coupling_partner", [], "coupling"),  # appended below
    ("no_fluid_regions", [('[[fluid.regions]]\nshape = "rectangle"\nmin = [0.0, 0.0]\nmax = [0.2, 0.1]\n', "")],
     "fluid.regions"),
    ("inverted_region", [("max = [0.2, 0.1]", "max = [-0.2, 0.1]")], "fluid.regions[0].max"),
    # geometry (particle_code/containment.py): the fluid and the probes inside the walls
    ("fluid_past_the_container", [("max = [0.2, 0.1]", "max = [0.6, 0.1]")], "fluid.regions[0]"),
    ("fluid_below_the_floor", [("min = [0.0, 0.0]", "min = [0.0, -0.05]")], "fluid.regions[0]"),
    ("second_region_through_a_wall", [], "fluid.regions[1]"),  # appended below
    ("probe_far_outside", [("point = [0.1, 0.02]", "point = [5.0, 7.0]")], "probes[0].point"),
    ("probe_under_the_floor", [("point = [0.1, 0.02]", "point = [0.1, -0.05]")], "probes[0].point"),
    ("gauge_outside", [], "probes[1].point"),  # appended below
    ("density_floor_without_cut_off", [("[effects.tait_eos]", "[effects.tait_eos]\ndensity_floor = true")],
     "effects.tait_eos.density_floor"),
    ("density_floor_below_tait", [("[effects.tait_eos]", "[effects.tait_eos]\ndensity_floor = true\n"
                                   "minimum_pressure = -1e6")], "effects.tait_eos.minimum_pressure"),
]
APPEND = {
    "missing_geometry_file": '\n[[walls]]\nname = "obstacle"\nshape = "file"\npath = "no_such_mesh.stl"\n',
    "duplicate_probe_name": '\n[[probes]]\nname = "p_bottom"\nkind = "max_speed"\n',
    "structure_without_coupling_partner": '\n[coupling]\ndt = 1e-3\n',
    "second_region_through_a_wall": '\n[[fluid.regions]]\nshape = "circle"\ncenter = [0.19, 0.05]\nradius = 0.04\n',
    "gauge_outside": '\n[[probes]]\nname = "gauge"\nkind = "water_height"\npoint = [0.3, 0.0]\n',
}


def _write_case(tmp_path, case_id):
    text = VALID
    row = next(r for r in CASES if r[0] == case_id)
    for old, new in row[1]:
        assert old in text, f"test row {case_id}: {old!r} not in the base case"
        text = text.replace(old, new, 1)
    text += APPEND.get(case_id, "")
    path = tmp_path / f"{case_id}.toml"
    path.write_text(text)
    return path


def test_base_case_is_valid(tmp_path):
    from scene.case import load_case

    path = tmp_path / "valid.toml"
    path.write_text(VALID)
    case = load_case(path)
    assert case["fluid"]["spacing"] == 0.02
    assert "tait_eos" in case["effects"]


@pytest.mark.parametrize("case_id", [r[0] for r in CASES])
def test_bad_input_exit_2_names_key_writes_nothing(tmp_path, capsys, case_id):
    path = _write_case(tmp_path, case_id)
    key = next(r[2] for r in CASES if r[0] == case_id)
    out = tmp_path / "results"
    with pytest.raises(SystemExit) as exit_info:
        launcher.main([str(path), "--out", str(out)])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert key in err, err
    assert str(path) in err or "not valid TOML" in err, err
    assert not out.exists()


def test_did_you_mean(tmp_path, capsys):
    path = _write_case(tmp_path, "misspelt_key")
    with pytest.raises(SystemExit):
        launcher.main([str(path), "--out", str(tmp_path / "r")])
    assert 'did you mean "spacing"' in capsys.readouterr().err


def test_override_of_bad_value_is_refused_like_the_file(tmp_path):
    path = tmp_path / "valid.toml"
    path.write_text(VALID)
    out = tmp_path / "results"
    proc = run_case(path, out, "--set", "fluid.spacing=-0.01", timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "fluid.spacing" in proc.stderr
    assert not out.exists()


def test_override_of_unknown_key_suggests(tmp_path):
    from scene.case import load_case
    from scene.schema import CaseError

    path = tmp_path / "valid.toml"
    path.write_text(VALID)
    with pytest.raises(CaseError, match="did you mean"):
        load_case(path, ["time.ned=1.0"])
    case = load_case(path, ["time.end=0.5", "fluid.kernel=morris_quintic"])
    assert case["time"]["end"] == 0.5 and case["fluid"]["kernel"] == "morris_quintic"


GRAINS = [
    ("lattice_past_the_box", ("box_max = [0.05, 0.03, 0.12]", "box_max = [0.2, 0.03, 0.12]"), "granular.lattice[0]"),
    ("sphere_cutting_the_floor", ("[[walls]]", '[[granular.spheres]]\nposition = [0.07, 0.015, 0.003]\n'
                                               'radius = 0.005\nmaterial = "sand"\n\n[[walls]]'),
     "granular.spheres[0].position"),
    ("sphere_outside_the_box", ("[[walls]]", '[[granular.spheres]]\nposition = [1.0, 1.0, 1.0]\n'
                                             'radius = 0.005\nmaterial = "sand"\n\n[[walls]]'),
     "granular.spheres[0].position"),
]


@pytest.mark.parametrize("case_id,edit,key", GRAINS, ids=[r[0] for r in GRAINS])
def test_grains_outside_the_walls_exit_2(tmp_path, capsys, case_id, edit, key):
    """Grains that lie outside the box of the granular-collapse case, or cut its floor, are refused."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / "cases" / "dem_granular_collapse.toml").read_text()
    assert edit[0] in text
    path = tmp_path / f"{case_id}.toml"
    path.write_text(text.replace(edit[0], edit[1], 1))
    out = tmp_path / "results"
    with pytest.raises(SystemExit) as exit_info:
        launcher.main([str(path), "--out", str(out)])
    assert exit_info.value.code == 2
    assert key in capsys.readouterr().err
    assert not out.exists()


def test_spacing_that_does_not_divide_a_region_is_warned_about():
    """A region's extent that is not a whole number of spacings is filled short by up to a spacing
    (floor(extent / dp) layers): the warning names the region, the axis and the filled extent."""
    import warnings

    from scene.case import load_case
    from tests.conftest import CASES as CASE_FILES

    with pytest.warns(UserWarning, match=r"fluid.regions\[0\]: axis 2 0.16 m is 5.993 spacings of 0.0267 m; "
                                         r"the lattice fills 0.1335 m"):
        load_case(CASE_FILES / "fsi_water_box_panel.toml", ["fluid.spacing=0.0267"])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_case(CASE_FILES / "fsi_water_box_panel.toml", ["fluid.spacing=0.016"])   # 25 x 25 x 10 layers
