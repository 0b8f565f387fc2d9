"""Every cases/dem_*.toml runs a few steps; case checks; packing files; probes in statics."""
import math
from pathlib import Path

import numpy as np
import pytest

from tests.dem.harness import make_case, material, simulation
from particle_code.dem.packing import load_packing, save_packing
from particle_code.program import Simulation
from particle_code.walls.shapes import plane_patch
from scene.case import load_case
from scene.schema import CaseError

CASES = sorted((Path(__file__).resolve().parents[2] / "cases").glob("dem_*.toml"))


@pytest.mark.parametrize("path", CASES, ids=[p.stem for p in CASES])
def test_case_runs_a_few_steps(path):
    sim = Simulation.from_file(path, ["time.max_steps=3"])
    summary = sim.run()
    assert summary["status"] == "ok" and summary["steps"] == 3
    for name, series in sim.timeseries.values.items():
        assert np.all(np.isfinite(np.asarray(series)))


def _write(tmp_path, text):
    p = tmp_path / "c.toml"
    p.write_text(text)
    return p


BASE = """
[case]
dimension = {dim}
[time]
end = 0.01
[[granular.materials]]
name = "sand"
density = 2600.0
normal_stiffness = 1e4
[[granular.spheres]]
position = [0.0, 0.0, 0.0]
radius = 0.01
material = "{mat}"
[effects.grain_neighbours]
{effects}
[effects.dem_integrator]
"""

# a 2 cm cube with its corner (+, +, +) pushed in to the centre: not convex
DENTED_BOX = """[[granular.blocks]]
shape = "mesh"
material = "sand"
position = [0.1, 0.0, 0.0]
vertices = [-0.01, -0.01, -0.01, 0.01, -0.01, -0.01, 0.01, 0.01, -0.01, -0.01, 0.01, -0.01, -0.01, -0.01, 0.01,
            0.01, -0.01, 0.01, 0.0, 0.0, 0.0, -0.01, 0.01, 0.01]
faces = [0, 2, 1, 0, 3, 2, 4, 5, 6, 4, 6, 7, 0, 1, 5, 0, 5, 4, 1, 2, 6, 1, 6, 5, 2, 3, 7, 2, 7, 6, 3, 0, 4, 3, 4, 7]
"""


@pytest.mark.parametrize("dim, mat, effects, key", [
    (3, "clay", "[effects.linear_spring_dashpot]", "granular.spheres[0].material"),
    (2, "sand", "[effects.linear_spring_dashpot]", "case.dimension"),
    (3, "sand", "[effects.hertz_mindlin]", "granular.materials[0].young_modulus"),
    (3, "sand", "[effects.rolling_resistance]\n[effects.linear_spring_dashpot]", "effects.rolling_resistance"),
    (3, "sand", "[effects.linear_spring_dashpot]\n[effects.hertz_mindlin]", "effects.linear_spring_dashpot"),
    (3, "sand", "[effects.linear_spring_dashpot]\n[effects.block_contact]\n" + DENTED_BOX, "granular.blocks[0].vertices"),
])
def test_bad_cases_name_the_key(tmp_path, dim, mat, effects, key):
    text = BASE.format(dim=dim, mat=mat, effects=effects)
    with pytest.raises(CaseError) as err:
        load_case(_write(tmp_path, text))
    assert err.value.key.startswith(key), str(err.value)


@pytest.mark.parametrize("suffix", [".npz", ".h5"])
def test_packing_round_trip_and_case(tmp_path, suffix):
    rng = np.random.default_rng(3)
    pos = rng.uniform(0, 0.1, (50, 3))
    radii = rng.uniform(0.001, 0.002, 50)
    f = tmp_path / f"bed{suffix}"
    save_packing(f, pos, radii, box_min=[0, 0, 0])
    p2, r2 = load_packing(f)
    assert np.array_equal(p2, pos) and np.array_equal(r2, radii)
    text = BASE.format(dim=3, mat="sand", effects="[effects.linear_spring_dashpot]").replace(
        "[[granular.spheres]]\nposition = [0.0, 0.0, 0.0]\nradius = 0.01\nmaterial = \"sand\"",
        f"[[granular.packing]]\nfile = \"{f.name}\"\nmaterial = \"sand\"\noffset = [1.0, 0.0, 0.0]\nbelow = 0.05")
    case = load_case(_write(tmp_path, text))
    sim = Simulation(case)
    g = sim.state.grains
    keep = pos[:, 2] + radii <= 0.05
    assert g.count == keep.sum()
    assert np.allclose(g["position"], pos[keep] + [1, 0, 0])
    assert np.allclose(g["mass"], 2600 * 4 / 3 * np.pi * radii[keep] ** 3)


def test_resting_clump_probes_weigh_it():
    """A clump resting on a floor: the wall-force probe and the body contact force equal its weight."""
    members = [{"offset": [0.0, 0.0, 0.0], "radius": 0.01}, {"offset": [0.02, 0.0, 0.0], "radius": 0.01},
               {"offset": [0.01, 0.015, 0.0], "radius": 0.01}]
    case = make_case({"materials": [material(normal_stiffness=1e5, restitution=0.2)],
                      "clumps": [{"name": "tri", "position": [0.0, 0.0, 0.01], "material": "m",
                                  "members": members}]},
                     {"grain_neighbours": {}, "linear_spring_dashpot": {}, "sphere_wall_contact": {},
                      "gravity": {}, "dem_integrator": {}}, end=0.3, walls=True,
                     probes=[{"name": "floor", "kind": "wall_force"},
                             {"name": "tri", "kind": "body_force", "body": "tri"}])
    sim = simulation(case, plane_patch([-0.1, -0.1, 0.0], [0.2, 0, 0], [0, 0.2, 0], 0.05))
    sim.run()
    b = sim.state.grains.bodies
    weight = b.mass[0] * 9.81
    floor = sim.timeseries.values["floor"][-1]
    body = sim.timeseries.values["tri"][-1]
    print(f"weight {weight:.6f} N, floor probe {floor}, body contact force {body}")
    assert abs(floor[2] / -weight - 1) < 1e-3
    assert abs(body[2] / weight - 1) < 1e-3
    # mass properties: three equal, non-overlapping spheres
    assert b.mass[0] == pytest.approx(3 * 2500 * 4 / 3 * math.pi * 0.01 ** 3, rel=2e-2)


def test_effects_share_only_the_declared_context_slots():
    """grains.dem is a DEMContext: its owners fill the declared slots; an undeclared one is refused."""
    from particle_code.dem.context import ContactLaw, DEMContext
    from particle_code.dem.neighbours import PairList

    case = make_case({"materials": [material()],
                      "spheres": [{"position": [0.0, 0.0, 0.0101], "radius": 0.01, "material": "m"}]},
                     {"grain_neighbours": {}, "linear_spring_dashpot": {}, "sphere_wall_contact": {},
                      "gravity": {}, "dem_integrator": {}}, end=1e-3, walls=True)
    sim = simulation(case, plane_patch([-0.1, -0.1, 0.0], [0.2, 0, 0], [0, 0.2, 0], 0.05))
    sim.run()
    d = sim.state.grains.dem
    assert isinstance(d, DEMContext) and isinstance(d.pairs, PairList) and isinstance(d.law, ContactLaw)
    assert d.walls.name == "sphere_wall_contact" and d.blocks is None
    assert [e.name for e in d.energy_terms] == ["linear_spring_dashpot", "sphere_wall_contact"]
    with pytest.raises(AttributeError):
        d.pair_list = d.pairs
