"""Wall-weight walls in use: action and reaction, uniform pressure, hydrostatic box.

VALIDATION.md, SPH table, first row (hydrostatic column in a box): after settling,
pressure L2 error over particles deeper than 3 dp < 2 % of rho0 g H (WCSPH); max
speed < 1e-3 sqrt(g H); no particle outside; and (issue 5 / FEM coupling) the total
force on the box floor = the water weight within 1 %.
"""
from __future__ import annotations

import numpy as np
import pytest


from tests.sph import harness
from tests.sph import wall_cases as wcs

CASE = harness.CASES / "sph_ww_hydrostatic_box.toml"
H, W, G = 0.2, 0.4, 9.81


def _box_sim(overrides=()):
    return wcs.simulation(CASE, overrides)


def _rates(sim):
    st = sim.state
    st.zero_accumulators()
    sim.step.run_phases(st, st.t, 1e-5)


def test_reaction_on_vertices_is_minus_wall_force():
    sim = _box_sim()
    f = sim.state.fluid
    rng = np.random.default_rng(1)
    f["velocity"][:] = rng.normal(0.0, 0.05, f["velocity"].shape)   # exercise viscous and dashpot terms
    f["position"][:] += rng.uniform(-0.3, 0.3, f["position"].shape) * 0.01   # some inside the repulsion range
    _rates(sim)
    st = sim.state
    on_fluid = st.wall_sph.force.sum(axis=(0, 1))
    on_wall = st.wall_loads.force.sum(axis=0)
    assert np.abs(on_fluid).max() > 1.0
    np.testing.assert_allclose(on_wall, -on_fluid, rtol=1e-12, atol=1e-12 * np.abs(on_fluid).max())
    # and the wall force on the fluid is what the wall effects added to the accelerations
    acc_walls = np.zeros_like(f["acceleration"])
    for e in sim.step.by_phase["forces"]:
        if e.name.startswith("wall_"):
            before = f["acceleration"].copy()
            sim.step.run_effect(e, st, st.t, 1e-5)
            acc_walls += f["acceleration"] - before
    np.testing.assert_allclose((f["mass"][:, None] * acc_walls).sum(axis=0), on_fluid, rtol=1e-10)


def test_fluid_at_rest_is_balanced_at_the_walls():
    # Hydrostatic initial state: the wall terms cancel the truncation of the fluid's own
    # pressure sum at the walls (lattice tables + hydrostatic mirror pressure).
    sim = _box_sim(["effects.delta_sph.delta=0.0"])
    _rates(sim)
    f = sim.state.fluid
    x, a = f["position"], f["acceleration"]
    near = (x[:, 0] < 0.03) | (x[:, 0] > W - 0.03) | (x[:, 1] < 0.03)
    below = x[:, 1] < H - 0.03          # the free surface has its own (fluid-side) truncation
    worst = np.abs(a[near & below]).max() / G
    bulk = np.abs(a[~near & below]).max() / G
    print(f"residual |a| at the walls {worst:.3f} g, in the bulk {bulk:.3f} g")
    # measured: 0.052 g worst, 0.017 g in the bulk (h = 2 dp); at h = 1.5 dp 0.067 g (the box
    # corners' second particle rows) and 0.018 g, 0.174 g before the corner quadrant was taken off
    # as a lattice sum with its hydrostatic moments (wall_tables.lattice_quadrant_tables); 0.281 g
    # and 0.041 g at h = 1.3 dp, whose discrete gradient moment is 0.974
    assert worst < 0.1


def _run_to_rest(sim, depth):
    """Run a case to its end, plus one step for that step's loads: (pressure L2 / (rho0 g H),
    max speed / sqrt(g H), vertical reaction / weight) there."""
    st = sim.state
    harness.run_until(sim, sim.case["time"]["end"])
    sim.advance()
    err, vmax = wcs.hydrostatic_errors(st, depth, 3 * 0.01)
    return err, vmax, wcs.vertical_reaction(st) / (st.fluid["mass"].sum() * G)


def test_hydrostatic_box():
    # 800 particles, dp = 0.01 m, h = 2 dp; damped start to 0.4 s (settling_damping), undamped
    # to the case's end, 2.0 s (at h = 1.5 dp a lattice mode grew from 5.1e-4 sqrt(gH) at 1 s to
    # 1.6e-3 at 2 s: the case file).
    sim = _box_sim()
    st = sim.state
    err, vmax, total = _run_to_rest(sim, H)
    f = st.fluid
    x = f["position"]
    floor = np.abs(st.walls.vertices[:, 1]) < 1e-12
    f_floor = -st.wall_loads.force[floor, 1].sum() / (f["mass"].sum() * G)
    inside = bool(np.all((x[:, 0] > 0) & (x[:, 0] < W) & (x[:, 1] > 0)))
    print(f"wall-weight hydrostatic box t = {st.t:.3f} s: pressure L2 {err:.4f} rho0 g H; max speed "
          f"{vmax:.2e} sqrt(gH); vertical reaction / weight {total:.4f} (floor alone {f_floor:.4f})")
    assert inside
    assert err < 0.02
    assert vmax < 1e-3
    assert abs(total - 1.0) < 0.01


def test_hydrostatic_box_3d():
    # The cylinder's control case: 3D box of flat triangle patches, the cylinder's numerics
    # (h = 1.5 dp, damped start to 0.15 s), a cubic-lattice fill; 1000 particles to 0.5 s.
    # Measured: pressure L2 0.0057, max speed 4.1e-4 sqrt(gH), reaction / weight 1.00001.
    sim = wcs.simulation(harness.CASES / "sph_ww_hydrostatic_box_3d.toml")
    st = sim.state
    H3, W3 = 0.1, 0.1
    err, vmax, ratio = _run_to_rest(sim, H3)
    x = st.fluid["position"]
    inside = bool(np.all((x[:, :2] > 0) & (x[:, :2] < W3)) and np.all(x[:, 2] > 0))
    print(f"wall-weight 3D box t = {st.t:.3f} s: pressure L2 {err:.4f} rho0 g H; max speed {vmax:.2e} sqrt(gH); "
          f"vertical reaction / weight {ratio:.5f}")
    assert inside
    assert err < 0.02
    assert vmax < 1e-3
    assert abs(ratio - 1.0) < 0.01


CYLINDER = harness.CASES / "sph_ww_hydrostatic_cylinder.toml"


@pytest.fixture(scope="module")
def cylinder_at_rest():
    """The cylinder case run to 0.3 s: its figures, and the wall ring's mean vertical speed.

    VALIDATION.md row 1 in the upright cylinder (3D, R = H = 0.1 m, dp = 0.01 m, 3140
    particles in rings, 2905 wall triangles), wall weights with curvature; the rest state
    issue 6 rests on.  Damped start (settling_damping, zeta ramped 400/s -> 0 over 0.15 s,
    with particle shifting), then 0.15 s undamped; measured at 0.3 s.  H = the depth holding
    the water's volume (N dp^3 / (pi R^2)).  The wall ring is the fluid within 2 dp of the
    side wall; its mean vertical velocity is sampled every 5 ms over 0.2 - 0.3 s.
    """
    sim = wcs.simulation(CYLINDER)
    st = sim.state
    R = sim.case["walls"][0]["radius"]
    ring_vz = []

    def sample(s):
        if s.state.t >= 0.2:
            f = s.state.fluid
            x = f["position"]
            ring = np.hypot(x[:, 0], x[:, 1]) > R - 2 * s.state.sph.fl.dp
            ring_vz.append(f["velocity"][ring, 2].mean())

    harness.run_until(sim, 0.3, every=0.005, callback=sample)
    sim.advance()                      # one more step: this step's wall loads and pressure
    f = st.fluid
    fl = st.sph.fl
    Hd = wcs.fill_depth(sim)
    err, vmax = wcs.hydrostatic_errors(st, Hd, 3 * fl.dp)
    weight = f["mass"].sum() * G
    out = {"err": err, "vmax": vmax, "ratio": wcs.vertical_reaction(st) / weight,
           "inside": wcs.inside_cylinder(st, R),
           "ring_vz": float(np.mean(ring_vz)) / np.sqrt(G * Hd)}
    print(f"wall-weight hydrostatic cylinder t = {st.t:.3f} s, N = {f.count}: pressure L2 {err:.4f} rho0 g H; "
          f"max speed {vmax:.2e} sqrt(gH); vertical reaction / weight {out['ratio']:.4f}; wall ring mean "
          f"v_z {out['ring_vz']:+.1e} sqrt(gH)")
    return out


def test_hydrostatic_cylinder_pressure_reaction_and_wall_ring(cylinder_at_rest):
    # Measured: pressure L2 0.0052, reaction / weight 1.0002, no particle outside; the wall
    # ring's mean v_z -1.7e-4 sqrt(gH) with wall_pressure.curved_tangent (the case); with the
    # flat M_tt -2.1e-3 (the ring sank and drove the overturning cell) and pressure L2 0.0070.
    r = cylinder_at_rest
    assert r["inside"]
    assert r["err"] < 0.02
    assert abs(r["ratio"] - 1.0) < 0.01
    assert abs(r["ring_vz"]) < 5e-4


@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="measured at 0.3 s (3140 particles, ring fill, dp = 0.01 m, h = 1.5 dp): max speed "
                          "4.2e-3 sqrt(gH) (target 1e-3; 5.3e-3 with the flat M_tt, 8.9e-3 before shifting, "
                          "the crease normals and the lattice quadrant).  A slow axisymmetric overturning "
                          "cell, up the axis and down the side wall, 1.5e-3 rms; alpha = 0.3 "
                          "brings it to 1.8e-3 at 0.3 s and 1.4e-3 at 0.5 s.  The ring fill's: particle "
                          "walls give 4.9e-3 (tests/sph/test_hydrostatic.py), the 3D box of triangle "
                          "patches rests at 4.1e-4 with a lattice fill and moves at 4.8e-3 with a "
                          "jittered one (scripts/study_rest_state.py); the consistent pressure gradient "
                          "brings it to rest (tests/sph/test_consistent_pressure.py)")
def test_hydrostatic_cylinder_comes_to_rest(cylinder_at_rest):
    assert cylinder_at_rest["vmax"] < 1e-3


def test_repulsion_alone_is_the_linear_spring(tmp_path):
    # wall_repulsion without wall weights queries the walls itself: a particle at rest at
    # d < r0 = 0.5 dp from the floor gets a = k (r0 - d) / m along the normal, k = m (c0/5)^2 / r0^2.
    text = CASE.read_text()
    for name in ("wall_weight", "wall_pressure", "wall_viscosity"):
        text = text.replace(f"[effects.{name}]\n", "")
    text = text.replace("alpha = 0.1\n[effects.wall_repulsion]", "[effects.wall_repulsion]")
    path = tmp_path / "box_repulsion_only.toml"
    path.write_text(text)
    sim = wcs.simulation(path)
    st = sim.state
    assert "wall_weight" not in st.case["effects"]
    f = st.fluid
    floor = f["position"][:, 1] < 0.01
    f["position"][floor, 1] = np.linspace(0.001, 0.0049, floor.sum())
    st.zero_accumulators()
    sim.step.run_phases(st, st.t, 1e-5, ("neighbours", "density", "pressure"))
    effect = next(e for e in sim.step.effects if e.name == "wall_repulsion")
    sim.step.run_effect(effect, st, st.t, 1e-5)
    floor = f["position"][:, 1] < 0.005           # the neighbour phase has reordered the particles
    fl = st.sph.fl
    r0 = 0.5 * fl.dp
    d = f["position"][floor, 1]
    expected = (fl.c0 / 5.0) ** 2 / r0 ** 2 * (r0 - d)
    inner = (f["position"][floor, 0] > r0) & (f["position"][floor, 0] < W - r0)   # the floor is the nearest wall
    np.testing.assert_allclose(f["acceleration"][floor, 1][inner], expected[inner], rtol=1e-12)
    np.testing.assert_allclose(st.wall_loads.force[:, 1].sum(), -(f["mass"][floor] * f["acceleration"][floor, 1]).sum(),
                               rtol=1e-12)
