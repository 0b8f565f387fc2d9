"""Base excitation from an acceleration record (scene/excitation.py) and its design spectrum."""
import math

import numpy as np
import pytest

from scene.case import load_case
from scene.excitation import GroundMotion, spectral_acceleration
from scene.schema import CaseError
from tests.conftest import CASES

RECORD = CASES / "roof_impact_tank_record.toml"


def _params(record, **kw):
    p = {"kind": "record", "amplitude": None, "period": None, "start": 0.5, "cycles": None, "ramp_cycles": 0.0,
         "record": str(record), "direction": None, "scale": 1.0, "format": "auto", "record_ew": None,
         "record_ns": None, "record_ud": None, "rotation": 0.0, "baseline": "none", "band_pass": None}
    p.update(kw)
    return p


def test_one_column_record_acts_along_its_direction_scaled(tmp_path):
    path = tmp_path / "gal.txt"
    np.savetxt(path, [[0.0, 0.0], [1.0, 100.0], [2.0, -50.0]], header="time (s)  a (gal)")
    g = GroundMotion(_params(path, direction=[0.0, 2.0, 0.0], scale=0.01), 3)
    assert g(0.4) == pytest.approx([0, 0, 0])              # before start
    assert g(1.0) == pytest.approx([0, 0.5, 0])            # half way up the first ramp, in m/s^2
    assert g(2.5) == pytest.approx([0, -0.5, 0])
    assert g(3.0) == pytest.approx([0, 0, 0])              # after the record


@pytest.mark.parametrize("rows, key, says", [
    ([[0.0, 1.0], [0.0, 2.0]], "effects.base_excitation.record", "line 2"),          # time does not advance
    ([[0.0, 1.0], [1.0, float("nan")]], "effects.base_excitation.record", "line 2"),
    ([[0.0, 1.0, 2.0], [1.0, 2.0, 3.0]], "effects.base_excitation.record", "got 2"),
    ([[0.0, 1.0], [1.0, 2.0]], "effects.base_excitation.direction", "missing"),
])
def test_bad_records_name_the_key(tmp_path, rows, key, says):
    path = tmp_path / "r.txt"
    np.savetxt(path, rows)
    with pytest.raises(CaseError) as err:
        GroundMotion(_params(path), 3)
    assert err.value.key == key and says in err.value.message


def test_spectral_acceleration_of_a_resonant_sine():
    """Under a_g = A sin(w t) at the oscillator's own period the 0.5 %-damped response grows as
    A w t / 2 until damping holds it at A / (2 zeta): after 10 cycles, 1 - exp(-zeta w t) of that."""
    T, A, zeta = 1.0, 1.0, 0.005
    t = np.linspace(0, 10 * T, 20001)
    sa = spectral_acceleration(t, A * np.sin(2 * math.pi * t / T), T, zeta)
    w = 2 * math.pi / T
    assert sa == pytest.approx(A / (2 * zeta) * (1 - math.exp(-zeta * w * 10 * T)), rel=0.02)


def test_record_case_resolves_the_design_period():
    case = load_case(RECORD)
    assert case["effects"]["base_excitation"]["kind"] == "record"
    assert case["_excitation"]["period_s"] == pytest.approx(1.0483, abs=1e-4)
    g = GroundMotion(case["effects"]["base_excitation"], 3, case["_file"])
    assert np.abs(g.values[:, 0]).max() == pytest.approx(2.0, rel=1e-6) and not g.values[:, 1:].any()
