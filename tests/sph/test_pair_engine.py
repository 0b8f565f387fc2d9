"""The pair engine: each SPH pair law, alone and fused with the others of its phase, equals the
sum over all pairs written out with numpy (the equations in the effects' docstrings), to round-off."""
from __future__ import annotations

import numpy as np
import pytest

from particle_code.program import Simulation
from particle_code.sph.kernels import KERNELS
from particle_code.sph.pair_engine import pass_source, run_pair_effects

CASE = """
[case]
dimension = 3
[time]
end = 1.0
[fluid]
spacing = 0.1
smoothing_ratio = 1.5
kernel = "{kernel}"
sound_speed = 10.0
viscosity = 1e-3
[[fluid.regions]]
shape = "box"
min = [0.0, 0.0, 0.0]
max = [0.6, 0.5, 0.4]
[effects.gravity]
[effects.fluid_neighbours]
[effects.continuity_density]
[effects.delta_sph]
delta = 0.1
[effects.tait_eos]
[effects.pressure_gradient]
[effects.artificial_viscosity]
alpha = 0.3
beta = 0.4
[effects.laminar_viscosity]
[effects.leapfrog]
[effects.particle_walls]
[[effects.particle_walls.regions]]
shape = "container"
min = [0.0, 0.0, 0.0]
max = [0.6, 0.5, 0.6]
"""


def _scene(tmp_path, kernel):
    path = tmp_path / "pairs.toml"
    path.write_text(CASE.format(kernel=kernel))
    sim = Simulation.from_file(path, [])
    rng = np.random.default_rng(3)
    f = sim.state.fluid
    f["position"][:] += rng.uniform(-0.02, 0.02, f["position"].shape)   # off the lattice: all distances differ
    f["velocity"][:] = rng.normal(0.0, 0.3, f["velocity"].shape)      # half the pairs approach (viscosity on)
    f["density"][:] = 1000.0 * (1.0 + rng.uniform(-0.01, 0.01, f.count))
    f["pressure"][:] = sim.case["fluid"]["rest_density"] * 100.0 / 7.0 * ((f["density"] / 1000.0) ** 7 - 1.0)
    state = sim.state
    state.zero_accumulators()
    sim.step.run_phases(state, 0.0, 1e-4, ("neighbours",))
    return sim, state


def _all_pairs(xa, xb, support, same):
    d = xa[:, None, :] - xb[None, :, :]
    r = np.linalg.norm(d, axis=2)
    near = r < support
    if same:
        np.fill_diagonal(near, False)
    return d, r, near


def _expected(sim, state):
    """density rate and acceleration of each effect, from the equations written out over all pairs."""
    ctx = state.sph
    fl, f, b = ctx.fl, state.fluid, ctx.boundary.ensure(state)
    F = np.vectorize(lambda r: fl.kernel.fac[3](r, fl.h))
    h, c0, nu = fl.h, fl.c0, fl.nu
    x, v, rho, m, p = f["position"], f["velocity"], f["density"], f["mass"], f["pressure"]
    out = {}
    for source, (xs, vs, rhos, ms, ps, vns) in {
            "fluid": (x, v, rho, m, p, v),
            "walls": (b["position"], b["velocity"], b["density"], b["mass"], b["pressure"],
                      b["no_slip_velocity"])}.items():
        d, r, near = _all_pairs(x, xs, fl.support, source == "fluid")
        Fab = np.where(near, F(np.where(near, r, 1.0)), 0.0)
        vab = v[:, None, :] - vs[None, :, :]
        vr = np.sum(vab * d, axis=2)
        term = {}
        term["continuity_density"] = np.sum(ms[None, :] * vr * Fab, axis=1)
        if source == "fluid":
            psi = rho[None, :] - rho[:, None] + (d @ fl.gravity) * fl.rho0 / c0 ** 2
            term["delta_sph"] = 0.1 * h * c0 * np.sum(
                2 * psi * (-r ** 2 * Fab) / (r ** 2 + 0.01 * h * h) * (m / rho)[None, :], axis=1)
        pab = p[:, None] / rho[:, None] ** 2 + ps[None, :] / rhos[None, :] ** 2
        term["pressure_gradient"] = -np.sum((ms[None, :] * pab * Fab)[:, :, None] * d, axis=1)
        mu = h * np.minimum(vr, 0.0) / (r ** 2 + 0.01 * h * h)
        pi = (-0.3 * c0 * mu + 0.4 * mu ** 2) / (0.5 * (rho[:, None] + rhos[None, :]))
        term["artificial_viscosity"] = -np.sum((ms[None, :] * pi * Fab)[:, :, None] * d, axis=1)
        vlam = v[:, None, :] - vns[None, :, :]
        lam = ms[None, :] * nu * (rho[:, None] + rhos[None, :]) / (rho[:, None] * rhos[None, :]) * Fab
        term["laminar_viscosity"] = np.sum(lam[:, :, None] * vlam, axis=1)
        for name, value in term.items():
            out[name] = out.get(name, 0.0) + value
    return out


@pytest.mark.parametrize("kernel", list(KERNELS))
def test_each_law_alone_and_fused_equals_the_pair_sum(tmp_path, kernel):
    sim, state = _scene(tmp_path, kernel)
    expected = _expected(sim, state)
    f = state.fluid
    effects = {e.name: e for e in sim.step.effects}
    field = {"density": "density_rate", "forces": "acceleration"}
    for phase, names in {"density": ["continuity_density", "delta_sph"],
                         "forces": ["pressure_gradient", "artificial_viscosity", "laminar_viscosity"]}.items():
        out = field[phase]
        for name in names:                              # each alone
            f[out].fill(0.0)
            run_pair_effects([effects[name]], state, 0.0, 1e-4)
            scale = np.abs(expected[name]).max()
            assert scale > 0
            assert np.abs(f[out] - expected[name]).max() < 1e-11 * scale, name
        f[out].fill(0.0)                                # all of the phase in one pass
        run_pair_effects([effects[n] for n in names], state, 0.0, 1e-4)
        total = sum(expected[n] for n in names)
        assert np.abs(f[out] - total).max() < 1e-11 * np.abs(total).max(), phase


def test_the_step_fuses_the_pair_effects_of_a_phase(tmp_path):
    sim, _ = _scene(tmp_path, "wendland_c2")
    groups = {phase: [[e.name for e in item] for item in items if isinstance(item, list)]
              for phase, items in sim.step.plan.items()}
    assert groups["density"] == [["continuity_density", "delta_sph"]]
    assert groups["forces"] == [["pressure_gradient", "artificial_viscosity", "laminar_viscosity"]]
    sim.advance()
    assert "continuity_density+delta_sph" in sim.step.wall_time and "delta_sph" not in sim.step.wall_time
    assert sim.step.calls["delta_sph"] == 1


def test_generated_pass_sums_each_output_once(tmp_path):
    """Two laws into one field share one register: the pass writes each field once per particle."""
    sim, _ = _scene(tmp_path, "wendland_c2")
    from particle_code.sph.artificial_viscosity import artificial_viscosity_pair
    from particle_code.sph.pair_engine import LAWS
    from particle_code.sph.pressure_gradient import pressure_pair

    src = pass_source(((LAWS[id(pressure_pair)], 0), (LAWS[id(artificial_viscosity_pair)], 0)), 1)
    assert src.count("o0[i, 0] +=") == 1 and "shape_w(" not in src   # W not evaluated: no law reads it
    compile(src, "pass", "exec")


def test_wall_particle_extrapolation_equals_the_shepard_sums(tmp_path):
    """Adami et al. 2012 eq. 22-23, 27 over all fluid particles within the support of each wall particle,
    the pressure taken at the background (0 here) where the sum is below it: a wall does not pull."""
    sim, state = _scene(tmp_path, "wendland_c2")
    ctx = state.sph
    fl, f, b = ctx.fl, state.fluid, ctx.boundary.ensure(state)
    W = np.vectorize(lambda r: fl.kernel.w[3](r, fl.h))
    d, r, near = _all_pairs(b["position"], f["position"], fl.support, False)
    Wab = np.where(near, W(np.where(near, r, 1.0)), 0.0)
    sw = Wab.sum(axis=1)
    wet = sw > 0
    assert wet.sum() > 100 and (~wet).sum() > 0
    p = (Wab @ f["pressure"] + np.sum(Wab * f["density"][None, :] * (d @ fl.gravity), axis=1))[wet] / sw[wet]
    assert (p < 0).sum() > 10            # the scene's random densities put walls in tension
    p = np.maximum(p, 0.0)
    assert np.abs(b["pressure"][wet] - p).max() < 1e-11 * np.abs(p).max()
    assert np.all(b["pressure"][~wet] == 0.0) and np.all(b["density"][~wet] == fl.rho0)
    vt = 2 * b["velocity"][wet] - (Wab @ f["velocity"])[wet] / sw[wet, None]
    assert np.abs(b["no_slip_velocity"][wet] - vt).max() < 1e-11 * np.abs(vt).max()
    rho = fl.rho0 * (1 + p / fl.B) ** (1 / 7)
    assert np.abs(b["density"][wet] - rho).max() < 1e-11 * fl.rho0
