"""The vertical slice: SPH water at rest in an elastic tank, two programs, one rank each.

References (VALIDATION.md, coupled table):
- wall displacement within 5 % of the FEM program alone under the analytic
  hydrostatic pressure rho0 g (d - z), at the same mesh (time mean over the last
  part of the run, where the start-up transient has died out);
- total vertical reaction of the tank = water weight within 1 %, horizontal ~ 0;
- fluid at rest (residual speed bound stated below), no particle outside the tank;
- the same histories, to round-off, with the fluid on one and on two particle ranks (the
  two-rank run to 0.2 s, against the same samples of the one-rank run).
"""
from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from tests.conftest import CASES, assert_same_histories, run_case

CASE = CASES / "fsi_hydrostatic_tank.toml"
pytestmark = pytest.mark.mpi
G = 9.81
SETTLED = 0.5  # the last half of the run is averaged


RANKS = (1, 2)  # particle ranks (the fluid split in slabs, particle_code/decomposition.py) + 1 FEM rank
SPLIT_END = 0.2  # s: the two-rank run through the damped start and 0.05 s of free physics, half the case


@pytest.fixture(scope="module")
def fsi_runs(tmp_path_factory):
    """The case on one particle rank to its end, and on two to ``SPLIT_END`` (three processes on this
    machine's two cores: its equality with the first run's start is what it shows)."""
    runs = {}
    for p in RANKS:
        out = tmp_path_factory.mktemp(f"fsi_{p}")
        extra = () if p == 1 else ("--set", f"time.end={SPLIT_END}")
        proc = run_case(CASE, out, "--particle-ranks", str(p), *extra, timeout=900)
        assert proc.returncode == 0, proc.stderr[-3000:]
        runs[p] = out
    return runs


@pytest.fixture
def fsi_run(fsi_runs):
    return fsi_runs[1]


def _late(series, time):
    return series[time >= time[-1] * (1 - SETTLED)]


def test_reaction_equals_water_weight(fsi_run):
    summary = json.loads((fsi_run / "summary.json").read_text())
    from scene.case import load_case

    case = load_case(CASE)
    dp, rho0 = case["fluid"]["spacing"], case["fluid"]["rest_density"]
    weight = summary["particles"]["fluid"] * rho0 * dp ** 3 * G
    with h5py.File(fsi_run / "timeseries.h5") as f:
        t = f["structure/time"][()]
        reaction = _late(f["structure/reaction"][()], t).mean(axis=0)
    assert reaction[2] == pytest.approx(weight, rel=0.01)
    assert np.hypot(reaction[0], reaction[1]) < 0.01 * weight


def test_wall_displacement_matches_fem_alone(fsi_run):
    from fem_code.model import StructuralModel
    from scene.case import load_case

    case = load_case(CASE, ["structure.analysis=static"])
    d = case["fluid"]["regions"][0]["height"]
    case["structure"]["loads"] = [{"kind": "hydrostatic", "region": "wetted", "ramp": 0.0,
                                   "specific_weight": case["fluid"]["rest_density"] * G, "surface_level": d}]
    model = StructuralModel(case)
    u_static = model.static().reshape(-1, 3)[model.monitors["wall_mid"]]
    with h5py.File(fsi_run / "timeseries.h5") as f:
        t = f["structure/time"][()]
        u = _late(f["structure/wall_mid_displacement"][()], t).mean(axis=0)
    assert u_static[0] > 1e-8  # outwards, well above round-off
    assert u[0] == pytest.approx(u_static[0], rel=0.05)


def test_fluid_at_rest_and_contained(fsi_run):
    with h5py.File(fsi_run / "timeseries.h5") as f:
        t = f["time"][()]
        vmax = _late(f["max_speed"][()], t)
    # residual speed bound: 5 % of the free-fall speed over the depth sqrt(2 g d)
    assert vmax.max() < 0.05 * np.sqrt(2 * G * 0.25)
    with h5py.File(fsi_run / "particles.h5") as f:
        last = sorted(k for k in f["fluid"] if k != "connectivity")[-1]
        x = f[f"fluid/{last}/position"][()]
    assert np.all(np.hypot(x[:, 0], x[:, 1]) < 0.25) and np.all(x[:, 2] > 0.0)


@pytest.mark.parametrize("ranks", RANKS, ids=[f"{p}+1 ranks" for p in RANKS])
def test_cost_split_reported(fsi_runs, ranks):
    """The summary splits the time into fluid effects, structure solve and exchange, and they add up."""
    summary = json.loads((fsi_runs[ranks] / "summary.json").read_text())
    particle, fem = summary["particle"], summary["fem"]["structure"]
    fluid = sum(summary["effect_wall_time_s"].values())
    exchange = particle["coupling"]["exchange_wall_time_s"]
    assert fem["factorisations"] == 1  # the effective matrix is factorised once for the whole run
    # staggered: the particle side waits during the structure solve, inside its exchange time
    assert fem["solve_wall_time_s"] <= exchange * 1.05
    assert fluid + exchange <= particle["wall_time_s"] * 1.05


def test_same_result_on_one_and_two_particle_ranks(fsi_runs):
    """The split changes only the order of the sums: histories equal to round-off (1e-9 of their range)
    over the two-rank run's 0.2 s."""
    assert_same_histories(fsi_runs[1], fsi_runs[2],
                          ("interface_force", "max_speed", "structure/reaction", "structure/wall_mid_displacement"),
                          prefix=True)
