"""Implicit coupling where the staggered scheme fails: water on a steel panel at dt_c = 1 ms.

``fsi_water_box_panel`` at dt_c = 1 ms with the steel panel (lambda = rho_f c0^2
dt_c^2 / (d rho_s t) = 0.064, four times the staggered limit; the staggered run
is ended by the energy guard at 0.121 s, README) runs with the implicit scheme
past that point and settles: the panel centre's mean deflection over the last
part of the run within 3 % of the FEM program alone under the hydrostatic
pressure (VALIDATION.md tolerance for this issue), every step converged, the
energy guard never near tripping.  Default run: IQN-ILS to 0.3 s (mean over
0.2-0.3 s; the damped start ends at 0.15 s); ``-m slow``: Aitken and IQN-ILS to
0.5 s (mean over the last half).  Measured: 0.9986 (IQN-ILS, 0.2-0.3 s); 0.9989
(both, 0.25-0.5 s); mean iterations per step 2.05 (IQN-ILS) and 2.65 (Aitken),
at most 7.
"""
from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from tests.conftest import CASES, run_case
from tests.coupling.test_fsi_panel import static_centre_deflection

CASE = CASES / "fsi_water_box_panel.toml"
pytestmark = pytest.mark.mpi


def _run(tmp_path, acceleration: str, end: float):
    out = tmp_path / acceleration
    proc = run_case(CASE, out, "--set", "coupling.dt=1e-3", "--set", "output.probe_interval=1e-3",
                    "--set", f"time.end={end}", "--set", "coupling.scheme=implicit",
                    "--set", f"coupling.acceleration={acceleration}", "--set", "structure.snapshots=false",
                    timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())
    with h5py.File(out / "timeseries.h5") as f:
        t = f["structure/time"][()]
        u = f["structure/panel_centre_displacement"][()][:, 2]
        iterations = f["structure/coupling/iterations"][()]
    return summary, t, u, iterations


def _check(summary, t, u, iterations, window):
    report = summary["fem"]["coupling"]
    print(report, "energy / supply max", summary["fem"]["stability"]["max_energy_over_supply"])
    late = (t > window[0]) & (t <= window[1] + 1e-12)
    ratio = u[late].mean() / static_centre_deflection()[2]
    print(f"mean deflection / FEM alone over {window} s: {ratio:.4f}; "
          f"iterations mean {iterations.mean():.2f}, max {iterations.max()}")
    assert t[-1] == pytest.approx(window[1])
    assert report["unconverged_steps"] == 0
    assert ratio == pytest.approx(1.0, abs=0.03)
    assert u[late].std() < 0.03 * abs(u[late].mean())  # settled, not a limit cycle about the mean
    # far from the guard's ceiling 5 (the staggered run passes it at 0.121 s)
    assert summary["fem"]["stability"]["max_energy_over_supply"] < 1.0


def test_iqn_ils_is_stable_where_staggered_fails(tmp_path):
    _check(*_run(tmp_path, "iqn-ils", 0.3), window=(0.2, 0.3))


@pytest.mark.slow
@pytest.mark.parametrize("acceleration", ["aitken", "iqn-ils"])
def test_implicit_settles_to_the_static_deflection(tmp_path, acceleration):
    _check(*_run(tmp_path, acceleration, 0.5), window=(0.25, 0.5))
