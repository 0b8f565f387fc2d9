"""Energy budget of a small granular collapse (VALIDATION.md / issue 7: closes to 1e-3 of the input).

A column of spheres with a size distribution collapses under gravity in an open box of
triangle walls, with friction and damping.  Budget: kinetic + potential + elastic +
dissipated (dashpots, friction slip) = constant; the error is measured against the
energy put in, the potential energy released, over the whole run.
"""
import numpy as np
import pytest

from tests.dem.harness import make_case, material, simulation
from particle_code.walls.shapes import box

R = 0.005


def _collapse(model, end, cfl=0.25, rolling=False):
    mat = material(normal_stiffness=2e4, young_modulus=5e7, restitution=0.5, friction=0.4,
                   rolling_friction=0.05)
    effects = {"grain_neighbours": {}, model: {}, "sphere_wall_contact": {}, "gravity": {}, "dem_integrator": {}}
    if rolling:
        effects["rolling_resistance"] = {}
    case = make_case({"materials": [mat],
                      "lattice": [{"box_min": [0.0, 0.0, 0.0], "box_max": [0.05, 0.03, 0.12], "radius": R,
                                   "radius_spread": 0.2, "jitter": 0.3, "material": "m",
                                   "spacing": 2.1 * 1.2 * R}]},
                     effects, end=end, cfl=cfl, probes=[{"name": "energy", "kind": "granular_energy"}],
                     walls=True)
    walls = box([0.0, 0.0, 0.0], [0.15, 0.03, 0.2], 0.01, open_top=True)
    sim = simulation(case, walls)
    sim.run()
    e = np.array(sim.timeseries.values["energy"])
    return sim, e


@pytest.mark.parametrize("model, rolling", [("linear_spring_dashpot", False), ("hertz_mindlin", True)])
def test_energy_budget_closes_in_collapse(model, rolling):
    sim, e = _collapse(model, 0.4, rolling=rolling)
    kin, pot, el, dis, tot = e.T
    released = pot[0] - pot.min()
    err = np.abs(tot - tot[0]).max() / released
    n = sim.state.grains.count
    print(f"{model}{' + rolling_resistance' if rolling else ''}: {n} spheres, {sim.state.steps} steps, released {released:.4e} J, dissipated {dis[-1]:.4e} J, "
          f"final kinetic {kin[-1]:.2e} J, max budget error {err:.2e} of the input")
    assert dis[-1] > 0.5 * released       # it did collapse and dissipate
    assert err < 1e-3
