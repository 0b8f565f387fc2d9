"""SPHERIC Test 2 (cases/spheric_dam_break.toml, scene/spheric.py) and the wall-transducer probe.

- ``wall_pressure`` reads the hydrostatic pressure on a wall: in the 3D box of wall weights
  at rest (dp = 0.01 m, radius 3 dp), at mid-depth of a side wall and on the floor, within
  1 % of rho0 g d (measured 0.04 % and 0.03 %).
- The VALIDATION.md errors (``scene.spheric.errors``) of the measurement with P1 delayed by
  10 ms and the heights raised by 2 cm are 10 ms (to a sample) and 2 cm.
- Default run (dp = 0.05 m, 5,280 particles, to 0.8 s: past the first impact on the box):
  no particle leaves the tank, the density stays within 10 % of rest, the front reaches the
  box.  ``-m slow``: dp = 0.04 m to 6 s against the VALIDATION.md targets (a strict xfail:
  measured, two of four met).
"""
from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from scene import spheric
from scripts import spheric_dam_break as spheric_study
from tests.conftest import CASES, run_case
from tests.sph import harness
from tests.sph import wall_cases as wcs

CASE = CASES / "spheric_dam_break.toml"
COARSE = (["--set", "output.snapshot_interval=0.4", "--set", "output.plots=false"]
          + [a for item in spheric_study.overrides(0.05, 0.8) for a in ("--set", item)])


def test_wall_pressure_probe_reads_the_hydrostatic_pressure(tmp_path):
    path = tmp_path / "box.toml"
    path.write_text((harness.CASES / "sph_ww_hydrostatic_box_3d.toml").read_text() + """
[[probes]]
name = "side"
kind = "wall_pressure"
wall = "tank"
point = [0.0, 0.05, 0.05]
radius = 0.03
[[probes]]
name = "floor"
kind = "wall_pressure"
wall = "tank"
point = [0.05, 0.05, 0.0]
radius = 0.03
""")
    sim = wcs.simulation(path, ["time.end=0.5"])
    harness.run_until(sim, 0.3)
    probes = dict(sim.probes)
    for p in probes.values():
        if hasattr(p, "sample_local"):
            p.sample_local(sim.state, None)     # restart the averaging window
    harness.run_until(sim, 0.5)
    depth = wcs.fill_depth(sim)
    rho0, g = 1000.0, 9.81
    for name, d in (("side", depth - 0.05), ("floor", depth)):
        p = probes[name].sample_local(sim.state, None)
        area = probes[name].attrs["averaging_area_m2"]
        print(f"{name}: {p:.1f} Pa over {area * 1e4:.2f} cm^2, rho0 g d = {rho0 * g * d:.1f} Pa (d = {d:.4f} m)")
        assert p == pytest.approx(rho0 * g * d, rel=0.01)


def test_errors_of_the_measurement_shifted_and_raised():
    m = spheric.experiment()
    t = m["t"]
    shifted = {"time": t, "P1": np.interp(t - 0.01, t, m["P1"]), "H2": m["H2"] + 0.02, "H4": m["H4"] + 0.02}
    errs = spheric.errors(shifted, m)
    assert errs["P1_peak_time_error_s"] == pytest.approx(0.01, abs=1.1e-3)    # to a sample (about 1 ms)
    assert errs["P1_peak_relative_error"] == pytest.approx(0.0, abs=0.02)     # interpolation between samples
    for gauge in ("H2", "H4"):
        assert errs[f"{gauge}_rms_m"] == pytest.approx(0.02, rel=1e-9)
    assert spheric.met(errs) == {k: True for k in spheric.TARGETS}


def _series(out):
    with h5py.File(out / "timeseries.h5", "r") as f:
        return {k: f[k][...] for k in ("time", "P1", "H2", "H4", "watch/outside_walls/fluid",
                                                 "watch/density_ratio_min", "watch/density_ratio_max")}


def test_coarse_dam_break_stays_in_the_tank_and_hits_the_box(tmp_path):
    out = tmp_path / "coarse"
    proc = run_case(CASE, out, *COARSE, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    s = _series(out)
    summary = json.loads((out / "summary.json").read_text())
    errs = spheric.errors(s)
    print(f"{summary['particles']['fluid']} particles, {summary['steps']} steps, {summary['wall_time_s']:.0f} s; "
          f"P1 peak {errs['P1_peak_Pa']:.0f} Pa at {errs['P1_peak_time_s']:.3f} s; density "
          f"{s['watch/density_ratio_min'].min():.3f}..{s['watch/density_ratio_max'].max():.3f}")
    assert s["watch/outside_walls/fluid"].max() == 0
    assert s["watch/density_ratio_min"].min() > 0.9 and s["watch/density_ratio_max"].max() < 1.1
    assert errs["P1_peak_Pa"] > 1000.0            # the front reached the box


MEASURED = {0.04: "P1 peak 39.3 kPa at 0.457 s (+0.042 s, +250 %; the front arrives 0.057 s late); H2 RMS "
                  "0.040 m and H4 RMS 0.014 m (met)"}


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=f"measured at dp = 0.04 m: {MEASURED[0.04]}. At dp = 0.03 m (to 2 s) H2 "
                                       "(0.029 m) and H4 (0.007 m) are met, the front is 0.040 s late and P1 peaks at "
                                       "39.9 kPa: the first impact rings at the weakly compressible water-hammer "
                                       "scale rho0 c0 v (~100 kPa at c0 = 32.85 m/s) for ~0.1 s before it settles on "
                                       "the measured 3-5 kPa, so the peak is the spike's, not the measured 11 kPa")
def test_dam_break_against_the_experiment(tmp_path):
    out = tmp_path / "run"
    sets = [a for item in spheric_study.overrides(0.04, 6.0) for a in ("--set", item)]
    proc = run_case(CASE, out, *sets, "--set", "output.snapshot_interval=0.5", timeout=3 * 3600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    s = _series(out)
    errs = spheric.errors(s)
    print(errs)
    assert s["watch/outside_walls/fluid"].max() == 0
    assert spheric.met(errs) == {k: True for k in spheric.TARGETS}
