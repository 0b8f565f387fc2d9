"""Strong-motion record readers and processing (scene/ground_records.py, scene/excitation.py).

- Each shipped synthetic file (K-NET EW/NS/UD, PEER .AT2, two-column table) reads to the
  samples it was written from (scripts/make_synthetic_record.py): K-NET to a count
  (its mean removed, as NIED instructs), AT2 to its 8 printed digits, the table to 1e-6.
- Components land on the model's axes with the rotation angle, in 3D and 2D.
- Baseline correction removes a mean or a line exactly; the band-pass keeps a tone in the
  band within 1 % and takes tones outside it below 2 %.
- A truncated or malformed record is refused naming the file and the line; through
  scripts/run that is exit 2 with nothing written.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from scene import ground_records as gr
from scene.excitation import GroundMotion
from scene.schema import CaseError
from scripts import make_synthetic_record as synth
from tests.conftest import CASES, run_case

RECORDS = CASES / "records"
COUNT_GAL = synth.KNET_SCALE[0] / synth.KNET_SCALE[1]


def _params(**kw):
    p = {"kind": "record", "amplitude": None, "period": None, "start": 0.0, "cycles": None, "ramp_cycles": 0.0,
         "record": None, "direction": None, "scale": 1.0, "format": "auto", "record_ew": None, "record_ns": None,
         "record_ud": None, "rotation": 0.0, "baseline": "none", "band_pass": None}
    p.update(kw)
    return p


@pytest.mark.parametrize("component", ["EW", "NS", "UD"])
def test_knet_files_read_to_their_samples(component):
    t, a = synth.synthetic_record(**synth.COMPONENTS[component])
    r = gr.read_record(RECORDS / f"synthetic_knet.{component}")
    assert (r.source, r.component, len(r.times)) == ("knet", component, len(t))
    assert r.dt == pytest.approx(0.01, rel=1e-12)
    err = np.abs(r.acceleration - (a - a.mean())).max()
    # each count rounds by half a count, and so does the mean that is removed
    print(f"K-NET {component}: max |read - written| = {err:.3g} m/s^2 (a count: {COUNT_GAL * gr.GAL:.3g})")
    assert err <= COUNT_GAL * gr.GAL


def test_at2_and_table_read_to_their_samples():
    t, a = synth.synthetic_record()
    at2 = gr.read_record(RECORDS / "synthetic_long_period.AT2")
    assert (at2.source, len(at2.times)) == ("at2", len(t))
    np.testing.assert_allclose(at2.acceleration, a, rtol=0, atol=1e-7 * np.abs(a).max())
    table = gr.read_record(RECORDS / "synthetic_long_period.txt")
    np.testing.assert_allclose(table.times, t, atol=1e-9)
    np.testing.assert_allclose(table.acceleration[:, 0], a, rtol=1e-6, atol=1e-12)


@pytest.mark.parametrize("dim", [3, 2])
def test_components_land_on_the_axes_with_the_rotation(dim):
    rotation = 30.0
    g = GroundMotion(_params(record_ew=str(RECORDS / "synthetic_knet.EW"), record_ns=str(RECORDS / "synthetic_knet.NS"),
                             record_ud=str(RECORDS / "synthetic_knet.UD"), rotation=rotation), dim)
    ew, ns, ud = (gr.read_record(RECORDS / f"synthetic_knet.{c}").acceleration for c in ("EW", "NS", "UD"))
    c, s = math.cos(math.radians(rotation)), math.sin(math.radians(rotation))
    expected_x = ew * c - ns * s
    np.testing.assert_allclose(g.values[:, 0], expected_x, rtol=1e-12, atol=1e-12)
    if dim == 3:
        np.testing.assert_allclose(g.values[:, 1], ew * s + ns * c, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(g.values[:, -1], ud, rtol=1e-12, atol=1e-12)
    assert g(0.5) == pytest.approx(np.interp(0.5, g.times, g.values[:, 0]) * np.eye(dim)[0]
                                   + np.interp(0.5, g.times, g.values[:, -1]) * np.eye(dim)[-1]
                                   + (np.interp(0.5, g.times, g.values[:, 1]) * np.eye(dim)[1] if dim == 3 else 0))


def test_a_knet_file_alone_acts_along_its_own_direction():
    g = GroundMotion(_params(record=str(RECORDS / "synthetic_knet.NS"), rotation=90.0), 3)
    ns = gr.read_record(RECORDS / "synthetic_knet.NS").acceleration
    np.testing.assert_allclose(g.values[:, 0], -ns, atol=1e-12)     # NS at 90 + 90 deg from x: along -x
    np.testing.assert_allclose(g.values[:, 1:], 0.0, atol=1e-12)


def test_baseline_correction_removes_a_mean_or_a_line():
    t = np.arange(0.0, 10.0, 0.01)
    r = gr.Record(t, 0.3 + 0.05 * t, None, "table")
    np.testing.assert_allclose(gr.process(r, "linear"), 0.0, atol=1e-12)
    np.testing.assert_allclose(gr.process(r, "mean"), 0.05 * (t - t.mean()), atol=1e-12)


def test_band_pass_keeps_the_band_and_removes_the_rest():
    t = np.arange(0.0, 40.0, 0.01)
    tone = {f: np.sin(2 * math.pi * f * t) for f in (0.05, 1.0, 25.0)}
    out = gr.process(gr.Record(t, sum(tone.values()), None, "table"), band_pass=[0.5, 5.0])
    middle = (t > 10) & (t < 30)                       # away from the ends' transients
    for f, x in tone.items():
        amplitude = np.dot(out[middle], x[middle]) / np.dot(x[middle], x[middle])
        print(f"{f:g} Hz: passed {amplitude:.4f}")
        assert amplitude == pytest.approx(1.0, abs=0.01) if f == 1.0 else abs(amplitude) < 0.02


def _damaged(tmp_path, name, edit):
    lines = (RECORDS / name).read_text().splitlines()
    path = tmp_path / name
    path.write_text("\n".join(edit(lines)) + "\n")
    return path


@pytest.mark.parametrize("name, edit, says", [
    ("synthetic_knet.EW", lambda L: L[:40] + [" ".join(L[40].split()[:5])] + L[41:], "line 41: 5 values"),
    ("synthetic_knet.EW", lambda L: L[:30] + [L[30].replace(L[30].split()[2], "12x4", 1)] + L[31:], "line 31"),
    ("synthetic_knet.EW", lambda L: L[:10] + ["Sampling Freq(Hz) fast"] + L[11:], "line 11"),
    ("synthetic_knet.EW", lambda L: L[:12] + ["Dir.              sideways"] + L[13:], "line 13"),
    ("synthetic_long_period.AT2", lambda L: L[:-3], "NPTS = 1200 but the file holds 1185 values (truncated)"),
    ("synthetic_long_period.AT2", lambda L: L[:3] + ["NPTS 1200 DT 0.01"] + L[4:], "line 4"),
    ("synthetic_long_period.AT2", lambda L: L[:2] + ["ACCELERATION IN CM/S2"] + L[3:], "line 3"),
    ("synthetic_long_period.txt", lambda L: L[:50] + [L[48]] + L[51:], "line 51"),
])
def test_malformed_records_name_the_file_and_line(tmp_path, name, edit, says):
    path = _damaged(tmp_path, name, edit)
    with pytest.raises(CaseError) as err:
        GroundMotion(_params(record=str(path), direction=[1.0, 0.0, 0.0]), 3)
    print(err.value)
    assert err.value.key == "effects.base_excitation.record"
    assert str(path) in err.value.message and says in err.value.message


def test_a_component_file_under_the_wrong_key_is_refused():
    with pytest.raises(CaseError) as err:
        GroundMotion(_params(record_ew=str(RECORDS / "synthetic_knet.NS")), 3)
    assert err.value.key == "effects.base_excitation.record_ew" and "is the NS component" in err.value.message


def test_a_truncated_record_exits_2_naming_the_line_and_writes_nothing(tmp_path):
    path = _damaged(tmp_path, "synthetic_knet.EW", lambda L: L[:60] + [" ".join(L[60].split()[:3])] + L[61:])
    out = tmp_path / "out"
    case = CASES / "roof_impact_tank_record.toml"
    proc = run_case(case, out, "--set", f'effects.base_excitation.record="{path}"', timeout=120)
    print(proc.stderr)
    assert proc.returncode == 2
    assert "effects.base_excitation.record" in proc.stderr and "line 61: 3 values" in proc.stderr
    assert not out.exists()
