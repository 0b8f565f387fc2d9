"""Overflow sloshing (cases/overflow_sloshing.toml; particle_code/sph/overflow.py).

- Under the shipped long-period K-NET record (dp = 0.02 m, 1,100 particles, to 6 s) water
  spills over both walls, and at every sample the fluid left in the run plus what the
  ledger booked equals the initial count exactly, the per-wall counts add up, the booked
  volume is count x m / rho0, nothing leaks through a wall.
- Below the rim (a 0.2 m/s^2 sine at 1.5 T1, to 4 s) the wave height at each end wall
  follows the linear modal theory (scene/sloshing_rectangular.py, 5 modes): its largest
  value within 5 % (measured: -4.3 % left, +3.9 % right at dp = 0.02 m; -1.6 % and 0.0 % at
  0.01 m).  Each half-cycle's extreme within 5 % is missed (strict xfail).
- A probe "overflow" without the effect, or the energy budget with it, is refused by name.
"""
from __future__ import annotations

import tomllib

import h5py
import numpy as np
import pytest

from scene import sloshing_rectangular as sr
from scene.case import load_case
from scene.schema import CaseError
from tests.conftest import CASES, run_case

CASE = CASES / "overflow_sloshing.toml"
LENGTH, DEPTH, DP = 1.0, 0.45, 0.02
COARSE = ["--set", f"fluid.spacing={DP}", "--set", f"walls[0].spacing={DP}", "--set", "output.plots=false",
          "--set", "output.snapshot_interval=10.0"]
SINE_A, SINE_PERIOD = 0.2, 1.5 * sr.first_period(LENGTH, DEPTH)


def test_overflow_books_every_particle_that_leaves(tmp_path):
    out = tmp_path / "record"
    proc = run_case(CASE, out, *COARSE, "--set", "time.end=6.0", timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    with h5py.File(out / "timeseries.h5", "r") as f:
        o = {k: f["overflow"][k][...] for k in f["overflow"]}
        unit = f["overflow/volume_m3"].attrs["unit"]
    initial = o["inside"][0]
    print(f"initial {initial:.0f}; at 6 s inside {o['inside'][-1]:.0f}, over the left wall {o['x0'][-1]:.0f}, "
          f"over the right {o['x1'][-1]:.0f}, leaked {o['leaked'][-1]:.0f}; volume {o['volume_m3'][-1]:.4f} {unit}")
    assert o["count"][-1] > 0 and o["x0"][-1] > 0 and o["x1"][-1] > 0
    np.testing.assert_array_equal(o["inside"] + o["count"] + o["leaked"], initial)
    np.testing.assert_array_equal(o["x0"] + o["x1"], o["count"])
    assert not o["leaked"].any()
    np.testing.assert_allclose(o["volume_m3"], o["count"] * DP * DP, rtol=1e-12)   # m = rho0 dp^2 in 2D


@pytest.fixture(scope="module")
def sine_run(tmp_path_factory):
    """The below-the-rim run, once for the two tests that read it."""
    out = tmp_path_factory.mktemp("overflow") / "sine"
    proc = run_case(CASE, out, *COARSE, "--set", "time.end=4.0", "--set", 'effects.base_excitation.kind="sine"',
                    "--set", f"effects.base_excitation.amplitude=[{SINE_A}, 0.0]",
                    "--set", f"effects.base_excitation.period={SINE_PERIOD}", timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    with h5py.File(out / "timeseries.h5", "r") as f:
        t, left, right = f["time"][...], f["eta_left"][...], f["eta_right"][...]
        assert f["overflow/count"][-1] == 0                        # below the rim throughout
    # heights from the gauges' own rest reading: next to a wall the half-kernel-sum level sits
    # 1.6 dp low (the wall cuts the gauge's support), the same at rest and in motion
    theory = sr.wall_elevation(t, SINE_A * np.sin(2 * np.pi * t / SINE_PERIOD), LENGTH, DEPTH)
    return t, left - left[0], -(right - right[0]), theory


def test_wave_height_below_the_rim_follows_linear_theory(sine_run):
    t, left, right, theory = sine_run
    peak = np.abs(theory).max()
    for name, eta in (("left", left), ("right (sign turned)", right)):
        print(f"{name}: largest |eta| {np.abs(eta).max() * 1e3:.2f} mm, linear theory {peak * 1e3:.2f} mm")
        assert np.abs(eta).max() == pytest.approx(peak, rel=0.05)


@pytest.mark.xfail(strict=True, reason="measured at dp = 0.02 m: half-cycle extremes off by up to -15 % (the fourth, "
                                       "0.0138 m against 0.0156 m at the left wall): the free first mode the start "
                                       "excites decays in SPH (numerical damping, as in the cylinder's 10 gal run) "
                                       "and its beat with the forced response comes out shallower")
def test_every_half_cycle_extreme_follows_linear_theory(sine_run):
    t, left, right, theory = sine_run
    edges = np.arange(0.0, t[-1] + 1e-9, SINE_PERIOD / 2)
    for a, b in zip(edges[:-1], edges[1:]):
        m = (t >= a) & (t < b)
        ref = theory[m][np.argmax(np.abs(theory[m]))]
        for eta in (left, right):
            got = eta[m][np.argmax(np.abs(eta[m]))]
            print(f"{a:.2f}-{b:.2f} s: {got * 1e3:+.2f} mm, theory {ref * 1e3:+.2f} mm")
            assert got == pytest.approx(ref, rel=0.05)


def test_static_tilt_of_the_theory():
    """Under a steady a the modal sum tilts the surface to eta(0) = a L / (2 g): with N modes,
    (4 a L / (g pi^2)) sum over odd n < 2N of 1/n^2, whose limit pi^2/8 gives the tilt."""
    t = np.linspace(0.0, 200.0, 20001)
    a = 0.5 * (1 - np.cos(np.pi * np.minimum(t / 100.0, 1.0)))     # ramped slowly to 1 m/s^2
    n = 40
    eta = sr.wall_elevation(t, a, LENGTH, DEPTH, n_modes=n)
    partial = np.sum(1.0 / (2 * np.arange(n) + 1.0) ** 2)
    assert eta[-1] == pytest.approx(4 * LENGTH / (sr.G * np.pi ** 2) * partial, rel=1e-4)
    assert 4 * LENGTH / (sr.G * np.pi ** 2) * np.pi ** 2 / 8 == pytest.approx(LENGTH / (2 * sr.G), rel=1e-15)


def _case_text():
    return CASE.read_text().replace('"records/', f'"{CASES}/records/')


def test_an_energy_budget_with_overflow_is_refused_by_name(tmp_path):
    path = tmp_path / "bad.toml"
    text = _case_text()
    path.write_text(text + '\n[[probes]]\nname = "energy"\nkind = "energy_budget"\n')
    with pytest.raises(CaseError) as err:
        load_case(path)
    appended = len(tomllib.loads(text)["probes"])  # the index of the probe added last
    assert err.value.key == f"probes[{appended}].kind" and "keeps its mass" in err.value.message


def test_an_overflow_probe_without_the_effect_is_refused_by_name(tmp_path):
    path = tmp_path / "bad.toml"
    text = _case_text()
    start = text.index("[effects.overflow]")
    path.write_text(text[:start] + text[text.index("[[probes]]"):])
    with pytest.raises(CaseError) as err:
        load_case(path)
    assert err.value.key == "probes[2].kind" and "[effects.overflow]" in err.value.message
