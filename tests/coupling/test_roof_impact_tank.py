"""The roof-impact tank (cases/roof_impact_tank.toml, its coarse default cases/default.toml).

Default run (small): the coarse tank, coupled, through the damped start and the first 0.15 s of
the 100 gal excitation, and the same with the structure held rigid:
- coupling sanity: the fluid's horizontal force on the structure equals the structure's base
  shear plus its own inertia (sum M a_abs) within 2 % of its range;
- the early hydrodynamic force of the rigid tank against potential theory (impulsive mass plus
  three convective modes, scene/sloshing.rigid_tank_force) within 5 %: before the waves
  respond it is the impulsive mass, 0.705 of the liquid's here, that pushes;
- the first sloshing period is computed from the fill (summary "excitation");
- a run stopped at its checkpoint and continued equals the uninterrupted one.

Slow (-m slow), at the case's own resolution: the linear response at 10 gal against the modal
solution, the periods of the 100 gal run, and the roof-impact hard case at two resolutions.
"""
from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from scene import sloshing
from tests.conftest import CASES, assert_same_histories, run_case

pytestmark = pytest.mark.mpi
DEFAULT = CASES / "default.toml"
CASE = CASES / "roof_impact_tank.toml"
SHORT = ["--set", "time.end=0.35", "--set", "output.snapshot_interval=0.05", "--set", "output.plots=false",
         "--set", "coupling.checkpoint_interval=175"]  # a checkpoint at 0.28 s


@pytest.fixture(scope="module")
def short_runs(tmp_path_factory):
    out = {}
    for tank in ("elastic", "rigid"):
        folder = tmp_path_factory.mktemp(f"roof_{tank}")
        proc = run_case(DEFAULT, folder, *SHORT, "--set", f"structure.response={tank}", timeout=900)
        assert proc.returncode == 0, proc.stderr[-3000:]
        out[tank] = folder
    return out


def _summary(folder):
    return json.loads((folder / "summary.json").read_text())


def test_period_is_computed_from_the_fill(short_runs):
    s = _summary(short_runs["elastic"])
    assert s["excitation"]["period_from"] == "sloshing_1"
    # the coarse default case is filled to 0.75 m (12 of its spacings)
    assert s["excitation"]["period_s"] == pytest.approx(sloshing.first_period(0.5, 0.75), rel=1e-12)
    assert s["excitation"]["period_s"] == pytest.approx(1.0496, abs=1e-4)


def test_interface_force_is_base_shear_plus_structure_inertia(short_runs):
    with h5py.File(short_runs["elastic"] / "timeseries.h5") as f:
        t = f["structure/time"][()]
        applied = f["structure/applied_force"][()][:, 0]
        shear = f["structure/base_shear"][()][:, 0]
        inertia = f["structure/structure_inertia"][()][:, 0]
    on = t > 0.2
    scale = np.abs(applied[on]).max()
    mismatch = np.abs(applied - shear - inertia)[on].max()
    print(f"max |F_fluid - (base shear + inertia)| = {mismatch:.3g} N of {scale:.3g} N")
    assert scale > 100.0  # the excitation is on: a real horizontal load
    assert mismatch < 0.02 * scale


@pytest.mark.slow   # 80 s: coupled restarts stay in the default suite (test_coupled_prescribed_load.py)
def test_restart_continues_the_run(short_runs, tmp_path):
    """Stopped at 0.28 s and continued from its checkpoint, the coupled tank ends exactly where
    the uninterrupted run does: the checkpoint holds the particle program's whole state (the
    fluid in its cell order, neighbour lists, wall-weight context, the energy budget's sums)."""
    half, rest = tmp_path / "half", tmp_path / "rest"
    proc = run_case(DEFAULT, half, *SHORT, "--set", "time.end=0.28", timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    proc = run_case(DEFAULT, rest, *SHORT, "--restart", str(half), timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    full = short_runs["elastic"]
    u_full, u_rest = (np.load(f / "structure_displacement.npy") for f in (full, rest))
    print(f"structure displacement: max |restarted - full| = {np.abs(u_rest - u_full).max():.3g} "
          f"of {np.abs(u_full).max():.3g} m")
    assert np.array_equal(u_rest, u_full)
    assert_same_histories(full, rest, ("energy/residual", "energy/work_base_excitation", "energy/total",
                                       "eta_east", "structure/base_shear", "structure/energy/interface_work"),
                          rel=0.0)


def test_rigid_tank_early_force_follows_potential_theory(short_runs):
    s = _summary(short_runs["rigid"])
    assert s["ranks"]["fem"] == 0 and "fem" not in s  # the particle program alone
    from scene.case import load_case

    case = load_case(DEFAULT, ["structure.response=rigid"])
    fl = case["fluid"]
    mass = s["particles"]["fluid"] * fl["rest_density"] * fl["spacing"] ** 3
    exc = case["effects"]["base_excitation"]
    with h5py.File(short_runs["rigid"] / "timeseries.h5") as f:
        t = f["time"][()]
        force = f["tank_force"][()][:, 0]
        outside = f["watch/outside_walls/fluid"][()]
    window = (t > 0.25) & (t <= 0.35)
    a_g = np.where(t > exc["start"], exc["amplitude"][0] * np.sin(2 * np.pi * (t - exc["start"]) / exc["period"]), 0)
    region = case["fluid"]["regions"][0]
    expected = sloshing.rigid_tank_force(t, a_g, mass, region["radius"], region["height"])
    ratio = force[window].mean() / expected[window].mean()
    print(f"rigid tank: mean F_x over 0.25-0.35 s = {ratio:.4f} of potential theory's "
          f"(-m a_g would be {force[window].mean() / (-mass * a_g[window]).mean():.4f})")
    assert ratio == pytest.approx(1.0, abs=0.05)
    assert outside.max() == 0


# ----------------------------------------------------------------------------- slow: full size
FILL, RADIUS, GAUGE_R = 0.8, 0.5, 0.45
LINEAR = ["--set", "effects.base_excitation.amplitude=[0.0981, 0.0, 0.0]", "--set", "output.plots=false"]


def _linear_end(case) -> float:
    return case["effects"]["base_excitation"]["start"] + 4 * sloshing.first_period(RADIUS, FILL)


@pytest.fixture(scope="module")
def linear_runs(tmp_path_factory):
    from scene.case import load_case

    end = _linear_end(load_case(CASE))
    out = {}
    for tank in ("elastic", "rigid"):
        folder = tmp_path_factory.mktemp(f"linear_{tank}")
        proc = run_case(CASE, folder, *LINEAR, "--set", f"time.end={end:.4f}",
                        "--set", f"structure.response={tank}", timeout=5400)
        assert proc.returncode == 0, proc.stderr[-3000:]
        out[tank] = folder
    return out


def linear_response_errors(folder, case) -> dict:
    """Envelope ratio per excitation period (2 to 4) and phase lag (in periods) of the gauge
    difference eta_east - eta_west against the modal solution (``sloshing.gauge_response``)."""
    exc = case["effects"]["base_excitation"]
    with h5py.File(folder / "timeseries.h5") as f:
        t = f["time"][()]
        diff = f["eta_east"][()] - f["eta_west"][()]
    on = t >= exc["start"]
    return sloshing.gauge_response(t[on] - exc["start"], diff[on], exc["amplitude"][0], exc["period"], RADIUS,
                                   FILL, GAUGE_R, periods=4)


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "measured (rigid, dp = 0.05 m): the phase follows (lag +0.003 T) but the envelope falls behind "
    "the undamped modal solution, 0.82 / 0.71 / 0.67 of it in periods 2 / 3 / 4: the first mode is "
    "numerically damped (zeta ~ 0.036 at R/dp = 10: artificial and wall viscosity alpha = 0.02, "
    "delta-SPH), and a damped resonance grows as (1 - exp(-zeta w t)) / (zeta w t) of the undamped "
    "one, 0.72 at 3 periods; the elastic tank the same: 0.82 / 0.70 / 0.67, lag +0.005 T"))
@pytest.mark.parametrize("tank", ["elastic", "rigid"])
def test_linear_response_follows_the_modal_solution(linear_runs, tank):
    from scene.case import load_case

    case = load_case(CASE, ["effects.base_excitation.amplitude=[0.0981, 0.0, 0.0]"])
    err = linear_response_errors(linear_runs[tank], case)
    print(f"{tank}: envelope / theory in periods 2-4 = {np.round(err['envelope'], 3)}, "
          f"phase lag {err['phase_periods']:+.3f} T")
    assert all(abs(e - 1) < 0.10 for e in err["envelope"])
    assert abs(err["phase_periods"]) < 0.10


RESOLUTIONS = (0.0625, 0.05)


@pytest.fixture(scope="module")
def impact_runs(tmp_path_factory):
    out = {}
    for dp in RESOLUTIONS:
        folder = tmp_path_factory.mktemp(f"impact_{dp}")
        proc = run_case(CASE, folder, "--set", f"fluid.spacing={dp}", timeout=5400)
        assert proc.returncode == 0, proc.stderr[-3000:]
        out[dp] = folder
    return out


def spectral_period(t: np.ndarray, x: np.ndarray, near: float) -> float:
    """The period (s) of the strongest spectral line of x(t) within +-30 % of ``near``: the
    zero-padded periodogram's peak (resolution far below the record's 1/duration)."""
    from scipy.signal import periodogram

    t_uniform = np.linspace(t[0], t[-1], len(t))
    xu = np.interp(t_uniform, t, x)
    freq, power = periodogram(xu - xu.mean(), fs=1.0 / (t_uniform[1] - t_uniform[0]), nfft=2 ** 20,
                              window="hann")
    band = (freq > 1 / (1.3 * near)) & (freq < 1 / (0.7 * near))
    return float(1.0 / freq[band][np.argmax(power[band])])


@pytest.mark.slow
@pytest.mark.parametrize("dp", RESOLUTIONS)
def test_roof_impacts_stay_stable(impact_runs, dp):
    s = _summary(impact_runs[dp])
    impacts, budget = s["impacts"], s["energy_budget"]
    print(f"dp = {dp}: {impacts['impact_count']} impacts, first contact {impacts['first_contact_s']} s, "
          f"peak {impacts['peak_pressure_Pa']:.0f} Pa, max impulse {impacts['max_impulse_Pa_s']:.1f} Pa s; "
          f"fluid integration residual {budget['fluid_integration_residual_J']:+.2f} J of "
          f"{budget['input_work_J']:.1f} J input")
    assert s["status"] == "ok"  # no NaN: the run's own finite checks
    assert impacts["impact_count"] >= 5
    with h5py.File(impact_runs[dp] / "timeseries.h5") as f:
        assert f["watch/outside_walls/fluid"][()].max() == 0
        assert f["watch/density_ratio_min"][()].min() > 0.9 and f["watch/density_ratio_max"][()].max() < 1.1
        assert np.all(np.isfinite(f["p_roof_wall"][()]))
    # what the fluid's effects booked accounts for its energy change (the integration residual)
    assert abs(budget["fluid_integration_residual_J"]) < 0.05 * budget["input_work_J"]


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "the wall-weight boundary is not energy-conjugate: from 0.2 to 6.0 s (dp = 0.05 m) its terms put "
    "+77.3 J into the fluid while the structure takes 0.07 J through the interface, so the budget "
    "misses by 0.32 of the 220 J of input work (by 3 s: wall pressure +293 J, repulsion -74 J, wall "
    "continuity -186 J of internal energy); the fluid's own bookkeeping closes to 5.9 J (2.7 %)"))
@pytest.mark.parametrize("dp", RESOLUTIONS)
def test_energy_budget_closes_across_the_interface(impact_runs, dp):
    budget = _summary(impact_runs[dp])["energy_budget"]
    print(f"dp = {dp}: residual {budget['residual_fraction_of_input']:+.3f} of the input work")
    assert abs(budget["residual_fraction_of_input"]) < 0.05


def _spectral_periods(folder) -> dict:
    from scene.case import load_case

    exc = load_case(CASE)["effects"]["base_excitation"]
    with h5py.File(folder / "timeseries.h5") as f:
        t, p = f["time"][()], f["p_wall_mid_depth"][()]
        ts, u = f["structure/time"][()], f["structure/wall_east_mid_depth_displacement"][()][:, 0]
    on, on_s = t > exc["start"] + exc["period"], ts > exc["start"] + exc["period"]
    return {"input": exc["period"], "pressure": spectral_period(t[on], p[on], exc["period"]),
            "displacement": spectral_period(ts[on_s], u[on_s], exc["period"])}


@pytest.mark.slow
def test_wall_pressure_repeats_at_the_input_period(impact_runs):
    periods = _spectral_periods(impact_runs[0.05])
    print(f"wall pressure: spectral period {periods['pressure']:.4f} s, input {periods['input']:.4f} s")
    assert periods["pressure"] == pytest.approx(periods["input"], rel=0.02)


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "measured at dp = 0.05 m over 1.25-6 s (4.5 input periods): the radial wall displacement at "
    "mid-depth repeats at 1.085 s against the input 1.048 s (+3.5 %; +4.6 % over 2.25-6 s; "
    "still-water level +3.0 %), while the wall pressure half way down repeats at 1.054 s (+0.5 %); "
    "the cause is not found (the record holds 4.5 cycles, the periodogram's lobe is wide)"))
def test_wall_motion_repeats_at_the_input_period(impact_runs):
    periods = _spectral_periods(impact_runs[0.05])
    print(f"wall displacement: spectral period {periods['displacement']:.4f} s, input {periods['input']:.4f} s")
    assert periods["displacement"] == pytest.approx(periods["input"], rel=0.02)
