"""Two programs, one intercommunicator: a prescribed hydrostatic load through the coupling.

The coupled run (particle program applying the load, FEM program advancing the
tank), with 1 and with 2 particle ranks, must give the same structural history as
the FEM library driven directly with the same vertex forces, to 1e-10 relative;
the force and moment the particle side sends must equal what the FEM side
applies, to round-off; a run restarted from a checkpoint must end where the
uninterrupted run ends.
"""
from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from tests.conftest import CASES, run_case

CASE = CASES / "coupled_tank_prescribed_load.toml"
pytestmark = pytest.mark.mpi


@pytest.fixture(scope="module", params=[1, 2], ids=["1+1 ranks", "2+1 ranks"])
def coupled_run(request, tmp_path_factory):
    out = tmp_path_factory.mktemp(f"coupled{request.param}")
    proc = run_case(CASE, out, "--particle-ranks", str(request.param),
                    "--set", "coupling.checkpoint_interval=10", timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out


def test_same_history_as_fem_alone(coupled_run):
    from fem_code.model import StructuralModel, StructuralSolver
    from particle_code.interface import vertex_forces
    from particle_code.prescribed_load import field_pressure, pressure_triangle_loads
    from scene.case import load_case

    case = load_case(CASE)
    model = StructuralModel(case)
    solver = StructuralSolver(model, case["coupling"]["dt"])
    solver.init(0.0)
    itf = model.interface
    triangles = itf.triangles.astype(np.int64)
    loads = np.zeros((len(triangles), 3, 3))
    pressure_triangle_loads(itf.vertices, triangles,
                            field_pressure(case["effects"]["prescribed_load"], itf.vertices), loads)
    forces = vertex_forces(triangles, loads, itf.nvertices)
    for n in range(20):
        solver.step(forces, (n + 1) * case["coupling"]["dt"])
    u_alone = solver.u
    u_coupled = np.load(coupled_run / "structure_displacement.npy")
    assert np.abs(u_alone).max() > 1e-7, "the load must move the wall well above round-off"
    assert np.abs(u_coupled - u_alone).max() <= 1e-10 * np.abs(u_alone).max()


def test_force_and_moment_sent_equal_applied(coupled_run):
    with h5py.File(coupled_run / "timeseries.h5") as f:
        sent = f["interface_force"][()]
        moment = f["interface_moment"][()]
        applied = f["structure/applied_force"][()]
        assert f["interface_force"].attrs["unit"] == "N"
    assert sent.shape == applied.shape == (20, 3)
    scale = np.abs(sent).max()
    assert np.abs(sent - applied).max() <= 1e-12 * scale
    # a quarter tank under hydrostatic pressure: the load pushes down on the base
    # plate (rho g d pi R^2 / 4) and outwards on the walls, symmetric in x and y
    weight = 9810.0 * 1.0 * np.pi * 1.0 ** 2 / 4
    assert sent[-1, 2] == pytest.approx(-weight, rel=0.02)
    assert sent[-1, 0] == pytest.approx(sent[-1, 1], rel=1e-6)
    # the moment of the vertex forces received (at the undeformed vertices, as the linear structure
    # sees them) = that of the nodal loads it applies: the consistent transfer is moment-exact;
    # and = the moment sent, which the particle side takes at the displaced vertices (u ~ 1e-6 R)
    received, applied_moment = _moments(coupled_run)
    scale_m = np.abs(sent).max() * 1.0  # |x| |F|, |x| ~ the tank radius 1 m
    assert np.abs(moment).max() > 0.1 * scale_m  # a real moment, not zero by symmetry
    assert np.abs(received - applied_moment).max() <= 1e-10 * scale_m
    assert np.abs(moment - received).max() <= 1e-5 * scale_m


def _moments(run):
    with h5py.File(run / "timeseries.h5") as f:
        return f["structure/received_moment"][()], f["structure/applied_moment"][()]


def test_summary_reports_both_programs(coupled_run):
    summary = json.loads((coupled_run / "summary.json").read_text())
    assert summary["status"] == "ok"
    assert summary["ranks"]["fem"] == 1 and summary["ranks"]["particle"] in (1, 2)
    assert summary["effects"] == ["prescribed_load"]
    assert summary["effect_calls"]["prescribed_load"] == 20
    assert summary["fem"]["structure"]["dof"] > 1000
    assert summary["steps"] == 20


def test_restart_continues_the_run(coupled_run, tmp_path):
    """Restart at coupling step 10 of 20 from the checkpoint; the end state equals the full run's."""
    with h5py.File(coupled_run / "checkpoint" / "particle.h5") as f:
        assert f.attrs["step"] == 20  # the last checkpoint of the full run (interval 10)
    # make a checkpoint at step 10 by running the first half, then continue from it
    half = tmp_path / "half"
    proc = run_case(CASE, half, "--set", "coupling.checkpoint_interval=10", "--set", "time.end=0.01",
                    timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    rest = tmp_path / "rest"
    proc = run_case(CASE, rest, "--restart", str(half), "--set", "coupling.checkpoint_interval=10",
                    timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    u_full = np.load(coupled_run / "structure_displacement.npy")
    u_rest = np.load(rest / "structure_displacement.npy")
    assert np.abs(u_rest - u_full).max() <= 1e-12 * np.abs(u_full).max()
    with h5py.File(coupled_run / "timeseries.h5") as a, h5py.File(rest / "timeseries.h5") as b:
        assert len(b["time"]) == len(a["time"]) == 20
        np.testing.assert_allclose(b["structure/reaction"][()], a["structure/reaction"][()], rtol=1e-12, atol=1e-9)


def test_max_steps_counts_coupling_steps(tmp_path):
    """``time.max_steps`` in a coupled run stops both programs after that many coupling steps (it used to be
    ignored: the run went on to time.end)."""
    from scene.case import load_case

    proc = run_case(CASE, tmp_path, "--set", "time.max_steps=2", timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads((tmp_path / "summary.json").read_text())
    dt = load_case(CASE)["coupling"]["dt"]
    assert summary["status"] == "ok" and summary["fem"]["steps"] == 2
    assert summary["t_end"] == pytest.approx(2 * dt, rel=1e-12)
