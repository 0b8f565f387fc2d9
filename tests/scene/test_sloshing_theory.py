"""The linear sloshing theory the roof-impact tank is checked against (scene/sloshing.py)."""
import numpy as np
import pytest

from scene import sloshing


def test_first_period_matches_the_cylinder_case():
    # cases/sph_sloshing_cylinder.toml: R = h = 0.1 m, T1 = 0.4794 s (Abramson 1966)
    assert sloshing.first_period(0.1, 0.1) == pytest.approx(0.4794, abs=5e-5)
    assert sloshing.mode_numbers(3) == pytest.approx([1.8412, 5.3314, 8.5363], abs=1e-4)


def test_modal_participation_sums_to_the_radius():
    # r = sum_n C_n J1(xi_n r/R)/J1(xi_n) at r = R: sum C_n = 2 R sum 1/(xi_n^2 - 1) = R
    xi = sloshing.mode_numbers(4000)
    assert np.sum(2.0 / (xi ** 2 - 1)) == pytest.approx(1.0, abs=1e-3)


def test_mode_sum_from_rest_follows_the_resonant_closed_form():
    """Resonant sine from rest: the integrated mode sum (30 modes) against the closed form with
    the first mode resonant and the higher ones quasi-static, over 4 periods."""
    R, h, A = 0.5, 0.8, 0.0981
    w = sloshing.frequencies(R, h)[0]
    t = np.linspace(0, 4 * 2 * np.pi / w, 8001)
    a = A * np.sin(w * t)
    summed = sloshing.wall_elevation(t, a, R, h, n_modes=30)
    closed = sloshing.first_mode_resonant(t, A, R, h)
    assert np.max(np.abs(summed - closed)) < 0.02 * np.max(np.abs(closed))
    # the envelope grows at A R w / (g (xi1^2 - 1)): after 4 periods
    xi1 = sloshing.mode_numbers(1)[0]
    growth = A * R * w / (9.81 * (xi1 ** 2 - 1))
    assert np.max(np.abs(summed[-400:])) == pytest.approx(growth * t[-1], rel=0.05)


def test_elevation_inside_the_tank_scales_with_the_mode_shape():
    R, h, A = 0.5, 0.8, 0.1
    t = np.linspace(0, 3.0, 3001)
    a = A * np.sin(sloshing.frequencies(R, h)[0] * t)
    one_wall = sloshing.wall_elevation(t, a, R, h, n_modes=1)
    one_in = sloshing.wall_elevation(t, a, R, h, r=0.45, n_modes=1)
    from scipy.special import j1
    xi = sloshing.mode_numbers(1)[0]
    assert one_in == pytest.approx(one_wall * j1(xi * 0.9) / j1(xi), abs=1e-12)


def test_housner_design_height():
    assert sloshing.housner_wave_height(10.0, 0.2 * 9.81) == pytest.approx(1.674)


def test_gauge_response_reads_envelope_and_lag():
    """The modal solution itself reads envelope 1 and no lag; scaled by 0.8, envelope 0.8; delayed by
    a tenth of a period, a lag of +0.1 T (to the sampling step)."""
    R, h, r, A = 0.5, 0.8, 0.45, 0.0981
    T = sloshing.first_period(R, h)
    t = np.arange(0.0, 4 * T, 1e-3)
    exact = 2 * sloshing.wall_elevation(t, A * np.sin(2 * np.pi * t / T), R, h, r=r)
    same = sloshing.gauge_response(t, exact, A, T, R, h, r, periods=4)
    assert same["envelope"] == pytest.approx([1.0, 1.0, 1.0], abs=1e-12)
    assert same["phase_periods"] == pytest.approx(0.0, abs=1e-3 / T)
    assert sloshing.gauge_response(t, 0.8 * exact, A, T, R, h, r, periods=4)["envelope"] == pytest.approx([0.8] * 3)
    late = np.interp(t - 0.1 * T, t, exact, left=0.0)
    assert sloshing.gauge_response(t, late, A, T, R, h, r, periods=4)["phase_periods"] == pytest.approx(
        0.1, abs=2e-3 / T)
