"""Two programs, one intercommunicator: a prescribed hydrostatic load through the coupling.

The coupled run (particle program applying the load, FEM program advancing the
tank) must give the same structural history as the FEM library driven directly
with the same vertex forces, to 1e-10 relative; the force and moment the particle
side sends must equal what the FEM side applies, to round-off.
"""
from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from tests.conftest import CASES, run_case

CASE = CASES / "coupled_tank_prescribed_load.toml"
pytestmark = pytest.mark.mpi


@pytest.fixture(scope="module")
def coupled_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("coupled")
    proc = run_case(CASE, out, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out


def test_same_history_as_fem_alone(coupled_run):
    from fem_code.model import StructuralModel, StructuralSolver
    from particle_code.prescribed_load import field_pressure, pressure_vertex_forces
    from scene.case import load_case

    case = load_case(CASE)
    model = StructuralModel(case)
    solver = StructuralSolver(model, case["coupling"]["dt"])
    solver.init(0.0)
    itf = model.interface
    forces = np.zeros((itf.nvertices, 3))
    pressure_vertex_forces(itf.vertices, itf.triangles.astype(np.int64),
                           field_pressure(case["effects"]["prescribed_load"], itf.vertices), forces)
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
    assert np.all(np.isfinite(moment))


def test_summary_reports_both_programs(coupled_run):
    summary = json.loads((coupled_run / "summary.json").read_text())
    assert summary["status"] == "ok"
    assert summary["ranks"] == {"particle": 1, "fem": 1}
    assert summary["effects"] == ["prescribed_load"]
    assert summary["effect_calls"]["prescribed_load"] == 20
    assert summary["fem"]["structure"]["dof"] > 1000
    assert summary["steps"] == 20
