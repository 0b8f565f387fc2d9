"""The fluid's energy budget effect by effect (particle_code/sph/energy.py) on the 2D dam break.

The meter books each force effect's work with the leapfrog's mean velocity, so the kinetic
energy changes by the sum of the works to round-off; the potential and internal energies
follow their effects to first order in dt, which leaves a small integration residual.
"""
import numpy as np
import pytest

from tests.sph import harness
from tests.conftest import CASES

STEPS = 400


@pytest.fixture(scope="module")
def budget():
    from particle_code.program import Simulation

    case = harness.load(CASES / "dam_break_2d.toml")
    case["probes"].append({"name": "energy", "kind": "energy_budget"})  # no parameters to check
    sim = Simulation(case)
    probe = dict(sim.probes)["energy"]
    first = probe.sample(sim.state, 0.0)
    for _ in range(STEPS):
        sim.advance()
    return first, probe.sample(sim.state, sim.state.t)


def test_kinetic_energy_changes_by_the_work_of_the_forces(budget):
    first, last = budget
    works = sum(v for k, v in last.items() if k.startswith("work_"))
    assert last["kinetic"] - first["kinetic"] == pytest.approx(works, rel=1e-9)
    assert last["kinetic"] > 1.0  # the column is falling: something to balance


def test_budget_closes_to_a_small_residual(budget):
    first, last = budget
    released = -(last["potential"] - first["potential"])
    assert released > 0
    print({k: round(v, 4) for k, v in last.items()})
    # potential energy follows the work of gravity, internal energy the density-rate effects
    assert last["work_gravity"] == pytest.approx(released, rel=0.02)
    assert abs(last["residual"]) < 0.02 * released
