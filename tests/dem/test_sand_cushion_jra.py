"""The sand cushion against the JRA formula (VALIDATION.md, issue 21): P ~ (m g)^(2/3) H^(3/5) to 15 %.

``scripts/study_sand_cushion.py`` calibrates the sand stiffness at (2 kg, 0.25 m), drops the
weight from H = 0.1, 0.25, 0.32 and 1 m at 2 and 6 kg and fits P ~ m^a H^b in log-log.
Target: every point within 15 % of the formula calibrated at (2 kg, 0.25 m), and the fitted
power law within 15 % of the formula's over the ranges (3^|a - 2/3| <= 1.15 over the masses,
10^|b - 3/5| <= 1.15 over the heights).  About 5 min (11-13 drops of ~20 s).
"""
import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts"))

TOL = 0.15


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "measured (flat weight, linear contacts, k = 3.71e5 N/m, 5 cm bed): P ~ m^0.61 H^0.84, points -32 % .. "
    "+37 %, m = 6 kg not monotonic in H: the weight goes through 57-87 % of the 5 cm (10-grain) bed and "
    "bottoms out (for 6 kg the peak comes at 17-40 ms with floor force = weight force); on a 14 cm bed "
    "the same k gives H^0.65 at 2 kg (0.1 to 1 m); and a weight of fixed size cannot give the formula's "
    "m^(2/3), which is Hertz with the radius growing as m^(1/3)"))
def test_sand_cushion_follows_jra(tmp_path):
    import study_sand_cushion as s

    res = s.study("flat", [2.0, 6.0], [0.1, 0.32, 1.0], 2.0, 0.25, tmp_path, log=lambda *a: None)
    q = res["P_weight"]
    worst = max(abs(e) for e in q["errors"])
    assert worst <= TOL, f"worst point {worst:.1%}"
    assert 3.0 ** abs(q["a_m"] - 2.0 / 3.0) <= 1 + TOL, f"m exponent {q['a_m']:.3f}"
    assert 10.0 ** abs(q["b_H"] - 0.6) <= 1 + TOL, f"H exponent {q['b_H']:.3f}"
    assert math.isfinite(res["s"])
