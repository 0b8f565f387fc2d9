"""Hard case of solids in water (issue 21): a heavy DEM block dropped into a small tank of water.

``cases/hard/block_drop_tank.toml``: a 0.12 x 0.12 x 0.06 m block of 2000 kg/m^3, tilted 10 deg,
enters 0.2 m of water in a closed 0.4 x 0.4 x 0.6 m tank at V = 3.0 m/s (as if dropped from 0.46 m),
slams, sinks and comes to rest near the floor; the block's faces are walls of the fluid
(``wet_blocks``), its corners touch the tank through rounded corner spheres (r_c = 2 % of 0.06 m =
1.2 mm).  Through scripts/run's entry point (``stability.run``); asserted, from the run's output:

- no NaN/Inf; no fluid particle outside the tank or inside the block, no corner sphere of the block
  outside the tank (the run's watch counts all three);
- the block's sharp vertices (from its probed centre and attitude) never past a wall of the tank by
  more than sqrt(3) r_c = 2.1 mm (the rounding);
- rho/rho0 within the weakly compressible +-10 %;
- the floor pressure under the block (``p_floor``, a wall transducer of radius 0.12 m) below
  rho0 g d + rho0 c0 V = 92 kPa (hydrostatic plus the acoustic pressure of the slam);
- the block never faster than in free fall from its start to the floor, sqrt(v0^2 + 2 g z0) =
  3.60 m/s (v0 = 2.9 m/s, z0 = 0.23 m its lowest vertex): the water only takes energy from it;
- the energy of fluid (``energy_budget``: kinetic + potential + internal) and block
  (``granular_energy``: kinetic + potential + contact elastic) together never above its start by
  more than 1e-3 of its scale (the start's ~43 J): the fluid alone gains the block's energy, so
  only the sum can be bounded (``stability.energies_not_growing``);
- slow: the same result twice.

Measured (one core, December 2026):
- default, dp = 0.025 m (2 048 particles, 8 corner spheres), 0.25 s (at rest from 0.22 s), 967
  steps: 0 outside, rho/rho0 [0.9785, 1.0437], p_floor 8.1 kPa, block speed 2.94 m/s, fluid speed
  2.81 m/s, vertices never closer than 51 mm to a wall, energy growth of the sum 1.4e-4 (the fluid
  alone: +0.15 of its scale, what the block gave it);
- slow, dp = 0.0125 m (16 384 particles), 0.5 s, 3 997 steps, twice (140 s a run on the loaded
  machine): 0 outside, rho/rho0 [0.9528, 1.0702], p_floor 8.3 kPa, block speed 2.97 m/s, fluid
  speed 6.1 m/s (the splash), vertices never closer than 8.0 mm to a wall, energy growth of the
  sum 7.6e-5 (the fluid alone +0.20), identical twice.
- at dp = 0.02 m, 0.5 s (4 000 particles, 2 436 steps, measured outside the tests): rho/rho0
  [0.9728, 1.0907], p_floor 8.3 kPa, block speed 2.96 m/s (its start), energy growth of the sum
  1.2e-4 (fluid alone +16 % of its scale: the block's energy), vertices 22 mm from the floor.

EXPECTED FAILURE (xfail strict): the block does not land.  Twice as dense as water it should sink
onto the floor (even at the artificial viscosity's nu = alpha c0 h / 10 = 4e-3 m^2/s the squeeze
film under it drains at ~0.2 m/s); it comes to rest on a layer of fluid particles, its lowest vertex
53 mm (2.1 dp) above the floor at dp = 0.025 m, 22 mm (1.1 dp) at 0.02 m, 11.8 mm (0.94 dp) at
0.0125 m, no corner contact ever (contact elastic energy 0).  The particles trapped between the
block's bottom face and the floor, each within the wall terms of both, carry the block's submerged
weight (8.5 N; the floor pressure under it 2.3 kPa against the hydrostatic 2.0 kPa): the mirror of
``cases/dam_break_blocks.toml``'s blocks that never lift off a floor no fluid gets under.
"""
from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from scene.case import load_case
from tests.conftest import CASES
from tests.hard_cases import stability

CASE = CASES / "hard" / "block_drop_tank.toml"
G = 9.81
ENERGY_REL = 1e-3
DEFAULT = ("fluid.spacing=0.025", "time.end=0.25")
SLOW = ("fluid.spacing=0.0125",)
LANDED = 0.005   # m: the block's lowest vertex this near the floor counts as landed (0.2 dp at 0.025 m)


def rotations(q: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices of unit quaternions (..., 4) (w, x, y, z), body -> world."""
    w, x, y, z = np.moveaxis(np.asarray(q, float), -1, 0)
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                     np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                     np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


def block_vertices(run: stability.HardRun, block: dict) -> np.ndarray:
    """(T, 8, 3) m: the block's sharp vertices at every sample, from its case entry (the start) and its
    probed centre and attitude (the probe's quaternion q: R(q(t)) R(q(0))^T the rotation since t = 0)."""
    half = 0.5 * np.asarray(block["size"], float)
    start = np.array(list(itertools.product((-1.0, 1.0), repeat=3))) * half @ rotations(block["orientation"]).T
    q = run.series["block_orientation"]
    turned = rotations(q) @ rotations(q[0]).T
    return run.series["block_position"][:, None, :] + np.einsum("tij,kj->tki", turned, start)


def past_walls(vertices: np.ndarray, lo, hi) -> float:
    """Largest distance (m) of a vertex beyond a face of the box [lo, hi] (< 0: all inside, by that much)."""
    return float(np.maximum(np.asarray(lo) - vertices, vertices - np.asarray(hi)).max())


def check(one: stability.HardRun, sets) -> np.ndarray:
    case = load_case(CASE, list(sets))
    block, tank, fl = case["granular"]["blocks"][0], case["walls"][0], case["fluid"]
    depth = fl["regions"][0]["max"][2]
    r_c = block["vertex_radius"] or 0.02 * min(block["size"])
    vertices = block_vertices(one, block)
    beyond = past_walls(vertices, tank["lo"], tank["hi"])
    v0 = -block["velocity"][2]
    v_entry = math.sqrt(v0 ** 2 + 2 * G * (vertices[0, :, 2].min() - depth))
    p_bound = fl["rest_density"] * (G * depth + fl["sound_speed"] * v_entry)
    v_bound = math.sqrt(v0 ** 2 + 2 * G * vertices[0, :, 2].min())
    growth = stability.energies_growth(one, ("energy", "block_energy"))
    print(stability.bounds(one, p_floor_peak_Pa=stability.peak(one, "p_floor"), p_bound_Pa=p_bound,
                           block_speed_peak_m_s=stability.peak(one, "block_velocity"), speed_bound_m_s=v_bound,
                           fluid_speed_peak_m_s=stability.peak(one, "max_speed"),
                           vertex_past_walls_m=beyond, lowest_vertex_end_m=float(vertices[-1, :, 2].min()),
                           energy_growth_fluid_plus_block=growth,
                           energy_growth_fluid_alone=stability.energy_growth(one, "energy")))
    stability.finite(one)
    stability.inside(one)
    assert one.watch["outside_walls"]["max"].get("grains") == 0   # the corner spheres were checked, none out
    assert beyond <= math.sqrt(3.0) * r_c, f"a sharp vertex {beyond * 1e3:.2f} mm past a wall of the tank"
    stability.density_bounded(one, 0.9, 1.1)
    stability.bounded(one, "p_floor", p_bound)
    stability.bounded(one, "block_velocity", v_bound)
    stability.energies_not_growing(one, ENERGY_REL, ("energy", "block_energy"))
    assert vertices[:, :, 2].min() < depth - 0.05, "the block did not go under water"
    return vertices


@pytest.fixture(scope="module")
def drop(tmp_path_factory):
    return stability.run(CASE, tmp_path_factory.mktemp("block_drop") / "a", *DEFAULT)


def test_block_drop_stays_stable(drop):
    check(drop, DEFAULT)


@pytest.mark.xfail(strict=True, raises=AssertionError, reason=(
    "measured: the block (2000 kg/m^3) comes to rest on a layer of fluid particles trapped between its "
    "bottom face and the floor, its lowest vertex 53 mm (2.1 dp) above the floor at dp = 0.025 m, "
    "22 mm (1.1 dp) at 0.02 m, 11.8 mm (0.94 dp) at 0.0125 m; no corner contact: the particles within "
    "the wall terms of both the block's face and the floor carry its submerged weight"))
def test_block_drop_lands_on_the_floor(drop):
    case = load_case(CASE, list(DEFAULT))
    lowest = float(block_vertices(drop, case["granular"]["blocks"][0])[-1, :, 2].min())
    print(f"lowest vertex at the end {lowest * 1e3:.1f} mm above the floor")
    assert lowest < LANDED, f"the block's lowest vertex rests {lowest * 1e3:.1f} mm above the floor"


@pytest.mark.slow
def test_block_drop_fine(tmp_path):
    one, two = (stability.run(CASE, tmp_path / k, *SLOW, timeout=3600) for k in ("a", "b"))
    vertices = check(one, SLOW)
    print(f"lowest vertex at the end {vertices[-1, :, 2].min() * 1e3:.1f} mm above the floor")
    stability.repeatable(one, two)
