"""A run watches itself (``particle_code/watch.py``): particles outside the walls, density range,
non-finite values, and what a leak does to the run.

- The downward-ray parity test against triangle and segment walls equals the
  analytic inside of a box, an open-top box, a box with an obstacle in it and a
  cylinder, on random points and on points exactly above mesh edges and vertices.
- In a run, particles moved past the wall surface are counted exactly, a density
  set to 1.3 rho0 is the reported maximum, a NaN velocity is one non-finite particle.
- A sphere shot through the floor (it jumps the wall in one step, so no contact
  ever sees it): with ``[watch] leak = "stop"`` the run ends with exit 1 and the
  count, the set and the time in the message; with ``"report"`` it goes on to
  the end and ends as "leaked" (exit 3), never "ok".
"""
from __future__ import annotations

import json

import numpy as np
import pytest

from particle_code.program import Simulation
from particle_code.walls import shapes
from particle_code.watch import LeakError, WallParity
from scene.case import load_case
from tests.conftest import CASES, run_case

RNG = np.random.default_rng(7)


def _outside(points, *parts, obstacles=()):
    return WallParity(shapes.merge(list(parts), [f"wall{i}" for i in range(len(parts))]), obstacles).outside(points)


def _in_box(x, lo, hi):
    return np.all((x > lo) & (x < hi), axis=1)


def test_parity_equals_the_analytic_inside_of_boxes_and_a_cylinder():
    lo, hi = np.zeros(3), np.array([0.4, 0.3, 0.2])
    box = shapes.box(lo, hi, 0.05)
    open_top = shapes.box(lo, hi, 0.05, open_top=True)
    ob_lo, ob_hi = np.array([0.1, 0.1, 0.0]), np.array([0.2, 0.2, 0.1])
    # an obstacle open at its base standing on the floor (SPHERIC's box), region 1 of the mesh
    pillar = shapes.box(ob_lo, ob_hi, 0.05, inward=False, open_faces=("z0",))
    x = RNG.uniform([-0.1, -0.1, -0.1], [0.5, 0.4, 0.4], (20000, 3))
    # a lattice with points exactly above the mesh's edges and vertices (x, y multiples of 0.05)
    g = np.arange(-0.05, 0.46, 0.025)
    lattice = np.stack(np.meshgrid(g, g, [0.05, 0.15, 0.3]), -1).reshape(-1, 3)
    on_a_side = np.isclose(lattice[:, :2, None], [0.0, 0.1, 0.2, 0.3, 0.4], atol=1e-12).any(axis=(1, 2))
    lattice = lattice[~on_a_side]  # (on a vertical wall itself the answer is either)
    for pts in (x, lattice):
        inside = _in_box(pts, lo, hi)
        assert np.array_equal(_outside(pts, box), ~inside)
        above = np.all((pts[:, :2] > lo[:2]) & (pts[:, :2] < hi[:2]), axis=1) & (pts[:, 2] > 0)
        assert np.array_equal(_outside(pts, open_top), ~above)  # above the rim is still inside
        in_pillar = _in_box(pts, ob_lo, ob_hi)
        assert in_pillar.any() and (inside & ~in_pillar).any()
        assert np.array_equal(_outside(pts, box, pillar, obstacles=[1]), ~(inside & ~in_pillar))
    c = shapes.cylinder(0.5, 1.0, 0.05, roof=True)
    pts = RNG.uniform([-0.6, -0.6, -0.1], [0.6, 0.6, 1.1], (20000, 3))
    rho, z = np.hypot(pts[:, 0], pts[:, 1]), pts[:, 2]
    # the faceted cylinder (rings of ceil(2 pi R / spacing) = 63 vertices) lies between the
    # inscribed and the circumscribed cylinder
    r_in = 0.5 * np.cos(np.pi / 63)
    sure_in = (rho < r_in - 1e-9) & (z > 1e-9) & (z < 1 - 1e-9)
    sure_out = (rho > 0.5) | (z < 0) | (z > 1)
    out = _outside(pts, c)
    assert not out[sure_in].any() and out[sure_out].all()


def test_parity_2d_segments():
    tank = shapes.rectangle([0.0, 0.0], [0.4, 0.3], 0.1)  # vertices every 0.1 m
    pts = np.concatenate([RNG.uniform([-0.1, -0.1], [0.5, 0.4], (5000, 2)),  # and points above vertices
                          np.stack(np.meshgrid([0.1, 0.2, 0.3], [-0.05, 0.1, 0.35]), -1).reshape(-1, 2)])
    assert np.array_equal(_outside(pts, tank), ~_in_box(pts, [0, 0], [0.4, 0.3]))


def test_a_run_counts_what_is_outside_and_its_density_range():
    case = load_case(CASES / "sph_ww_hydrostatic_box_3d.toml", ["time.max_steps=2"])
    sim = Simulation(case)
    fluid = sim.state.fluid
    values = sim.watch.sample(sim.state)
    assert values["watch/outside_walls/fluid"] == 0 and values["watch/non_finite"] == 0
    floor = fluid["position"][:, 2].min()
    fluid["position"][:5, 2] = -0.5 * (floor + 0.01)        # five particles past the floor (z < 0)
    fluid["density"][7] = 1.3 * sim.state.fluid_constants.rho0
    fluid["velocity"][9, 0] = np.nan
    with pytest.raises(LeakError, match=r"5 fluid particles are outside the wall surface .* at step 0"):
        sim.watch.measure(sim.state)
    assert sim.watch.sample(sim.state) is values  # within 20 steps: the last measurement held
    sim.watch.leak, sim.watch.first_leak = "report", None
    values = sim.watch.measure(sim.state)
    assert values["watch/outside_walls/fluid"] == 5
    assert values["watch/density_ratio_max"] == pytest.approx(1.3, rel=1e-12)
    assert values["watch/non_finite"] == 1
    report = sim.watch.report()
    assert report["outside_walls"]["first_leak"]["count"] == 5 and report["outside_walls"]["max"]["fluid"] == 5
    assert sim.summary("ok")["status"] == "leaked"


@pytest.mark.parametrize("mode", ["stop", "report"])
def test_a_sphere_through_the_floor_is_a_leak(tmp_path, mode):
    out = tmp_path / mode
    proc = run_case(CASES / "dem_sphere_wall_impact.toml", out, "--set", "granular.spheres[0].velocity=[0, 0, -2000.0]",
                    "--set", "time.end=0.002", "--set", f"watch.leak={mode}", "--set", "output.probe_interval=1e-4")
    summary = json.loads((out / "summary.json").read_text())
    watch = summary["particle"]["watch"]
    leak = watch["outside_walls"]["first_leak"]
    assert leak["set"] == "grains" and leak["count"] == 1 and leak["position_m"][2] < 0
    if mode == "stop":
        assert proc.returncode == 1 and summary["status"] == "failed"
        assert "1 grains particles are outside the wall surface" in summary["error"]
        assert summary["t_end"] < 0.002
    else:
        assert proc.returncode == 3 and summary["status"] == "leaked", proc.stderr[-2000:]
        assert summary["t_end"] == pytest.approx(0.002) and "outside the walls" in proc.stderr
