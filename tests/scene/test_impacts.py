"""Impact detection on a wall-pressure map (scene/impacts.py) against hand-computed values."""
import numpy as np
import pytest

from scene.impacts import find_impacts


def _map():
    t = np.linspace(0.0, 2.0, 2001)              # 1 ms samples
    area = np.array([0.01, 0.02, 0.03])          # m^2
    position = np.array([[0.0, 0, 1], [0.2, 0, 1], [0.4, 0, 1]])
    p = np.zeros((len(t), 3))
    # impact 1: a triangle pulse of 4 kPa peak on vertex 2, 0.5-0.6 s; vertex 1 sees half of it
    tri = np.clip(1 - np.abs(t - 0.55) / 0.05, 0, None)
    p[:, 2] += 4000 * tri
    p[:, 1] += 2000 * tri
    # impact 2: a 1.5 kPa box on vertex 0 from 1.2 to 1.3 s, ringing: two bursts 20 ms apart
    box = ((t >= 1.2) & (t < 1.25)) | ((t >= 1.27) & (t < 1.3))
    p[box, 0] = 1500
    p[(t > 0.1) & (t < 0.11), 0] = 100           # a wet touch below the threshold
    return t, p, area, position


def test_impacts_found_with_their_peaks_impulses_and_areas():
    t, p, area, position = _map()
    out = find_impacts(t, p, area, position, threshold=500.0, min_gap=0.05)
    assert out["first_contact_s"] == pytest.approx(0.101, abs=1e-9)
    assert out["impact_count"] == 2  # the ring 20 ms apart is one impact
    first, second = out["impacts"]
    assert first["peak_pressure_Pa"] == pytest.approx(4000.0)
    assert first["peak_time_s"] == pytest.approx(0.55)
    assert first["peak_at_m"] == [0.4, 0.0, 1.0]
    assert first["impulse_Pa_s"] == pytest.approx(0.5 * 4000 * 0.1, rel=1e-3)   # the triangle's area
    assert first["area_m2"] == pytest.approx(0.05)                             # vertices 1 and 2
    assert first["force_impulse_N_s"] == pytest.approx(0.5 * 0.1 * (4000 * 0.03 + 2000 * 0.02), rel=1e-3)
    assert second["start_s"] == pytest.approx(1.2) and second["end_s"] == pytest.approx(1.299)
    assert second["impulse_Pa_s"] == pytest.approx(1500 * 0.08, rel=0.03)
    assert second["area_m2"] == pytest.approx(0.01)
    assert out["peak_pressure_Pa"] == pytest.approx(4000.0)


def test_no_contact_no_impacts():
    t = np.linspace(0, 1, 11)
    out = find_impacts(t, np.zeros((11, 2)), np.ones(2), np.zeros((2, 3)), 500.0, 0.05)
    assert out["first_contact_s"] is None and out["impact_count"] == 0 and out["impacts"] == []
