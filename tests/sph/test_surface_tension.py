"""Surface tension (``particle_code.sph.surface_tension``): the continuum surface force (``model = "csf"``,
the cases' and the validation's model) and Kondo's inter-particle potential (``"kondo_potential"``).

Each model's own properties first (Kondo: calibration, force = -grad of the energy, momentum, the
bulk's tension, the refusals; CSF: curvature, net force, refusals), then the VALIDATION.md rows
(surface tension), measured with both models:

- circular drop, no gravity: Laplace, dp = sigma/R (2D), 2 sigma/R (3D), within 10 %;
- oscillating drop, n = 2: Rayleigh, omega^2 = n(n^2 - 1) sigma/(rho R^3) (2D),
  n(n - 1)(n + 2) sigma/(rho R^3) (3D), period within 10 %;
- sessile drop on a flat wall: the contact angle set in the case (30, 90, 150 deg) within 10 deg.

With the CSF (WCSPH) the Laplace jump and the Rayleigh period are met (measured numbers in the tests); the
projection scheme with the CSF goes unstable (xfail strict).  With Kondo's potential none of the validation
rows is met (measured below, xfail strict): the potential makes the liquid
an elastic solid (a shear wave in a periodic box oscillates, G = 74 Pa = 0.49 sigma/dp, against
sigma/R = 10 Pa at R = 15 dp), and its pairs carry a bulk tension T = 2.06 sigma/dp = 31 sigma/R
that the fluid pressure must balance (surface_tension.py's docstring).  Small sizes by default
(R = 15 dp, 716 particles).  Behind -m slow: the 3D drops, a finer 2D drop, the CSF's sessile drops, and
Kondo's validation runs (strict xfails of the model that is not the default: they kept the default run over
its 90 s budget).

The numbers quoted are those of a run whose fused pair passes numba loads from its cache.  The first
run after a source edit (the passes compiled afresh) differs in round-off, which these plastic runs
amplify: 5.20 instead of 5.28 Pa, an oscillation "period" 0.194 instead of 0.157 s, a shear-wave period
0.083 instead of 0.0735 s, 0.21 instead of 0.45 m/s for the projection's drop (the verdicts are the same).
"""
import math

import numpy as np
import pytest

from particle_code.sph.surface_tension import (coefficient, flat_surface_profile, lattice_sum, potential,
                                               potential_pressure, potential_slope, wall_coefficient)
from scene.schema import CaseError
from tests.sph import harness

DROP_2D = harness.CASES / "sph_drop_2d.toml"
DROP_3D = harness.CASES / "sph_drop_3d.toml"
SESSILE = harness.CASES / "sph_sessile_drop.toml"
RE = 3.1
KONDO = ['effects.surface_tension.model="kondo_potential"']


def _effect(sim):
    return next(e for e in sim.step.effects if e.name == "surface_tension")


def _constants(sim):
    c = sim.case
    reg = c["fluid"]["regions"][0]
    return (c["effects"]["surface_tension"]["coefficient"], c["fluid"]["rest_density"], reg.get("radius"),
            c["fluid"]["spacing"], c["case"]["dimension"])


def _rates(sim):
    """The step's rate phases at the current positions (pair lists, pressure, accelerations)."""
    sim.state.zero_accumulators()
    sim.step.run_phases(sim.state, sim.state.t, sim.time_step())


# -- the model -------------------------------------------------------------------------------------

@pytest.mark.parametrize("dim", [2, 3])
def test_coefficient_gives_twice_sigma_per_area_of_a_cut_lattice(dim):
    # brute force on a lattice block periodic across the cut plane: the pairs broken by separating the two
    # halves carry C sum P = 2 sigma A (lattice_sum counts them by columns; this counts all pairs of a block)
    sigma, dp, n = 0.07, 1e-3, 9
    c = coefficient(sigma, dim, dp, RE)
    side = np.arange(n) * dp
    grids = np.meshgrid(*([side] * (dim - 1)), (np.arange(-n, n) + 0.5) * dp, indexing="ij")
    x = np.stack([g.ravel() for g in grids], axis=1)
    d = x[:, None, :] - x[None, :, :]
    d[..., :-1] -= n * dp * np.rint(d[..., :-1] / (n * dp))       # periodic along the plane
    r = np.linalg.norm(d, axis=2)
    across = (x[:, None, -1] > 0) & (x[None, :, -1] < 0)
    energy = c * potential(r[across], RE * dp, dp).sum()
    area = (n * dp) ** (dim - 1)
    assert energy == pytest.approx(2 * sigma * area, rel=1e-12)
    assert lattice_sum(2, RE) == pytest.approx(9.697338670516753, rel=1e-12)
    assert wall_coefficient(c, 90.0) == pytest.approx(c / 2) and wall_coefficient(c, 180.0) == pytest.approx(0.0)


def test_force_is_minus_the_gradient_of_the_energy_and_conserves_momentum():
    sim = harness.simulation(DROP_2D, KONDO)
    f = sim.state.fluid
    rng = np.random.default_rng(3)
    f["position"][:] += rng.uniform(-0.2, 0.2, f["position"].shape) * sim.case["fluid"]["spacing"]
    _rates(sim)
    eff = _effect(sim)
    f["acceleration"][:] = 0.0
    eff.run(sim.state, 0.0, 0.0)
    a, m, x = f["acceleration"].copy(), f["mass"], f["position"]
    assert np.abs((m[:, None] * a).sum(axis=0)).max() < 1e-12 * np.abs(m[:, None] * a).sum()

    def energy(xs):
        r = np.linalg.norm(xs[:, None, :] - xs[None, :, :], axis=2)
        return -0.5 * eff.c * potential(r[r > 0], eff.re, eff.l0).sum()

    for i in (0, len(x) // 3, len(x) // 2):
        for k in range(2):
            e = 1e-9
            xp, xm = x.copy(), x.copy()
            xp[i, k] += e
            xm[i, k] -= e
            force = -(energy(xp) - energy(xm)) / (2 * e)
            assert m[i] * a[i, k] == pytest.approx(force, rel=1e-5, abs=1e-9 * np.abs(m[i] * a).max())


def test_lattice_interior_is_force_free_and_carries_the_bulk_tension():
    # on the square lattice the interior's pairs cancel; their virial pressure is the bulk tension
    # -T = -2.0558 sigma/dp (2D, r_e = 3.1 dp) that the fluid pressure must balance
    sim = harness.simulation(DROP_2D, KONDO)
    sigma, rho0, R, dp, dim = _constants(sim)
    _rates(sim)
    f, eff = sim.state.fluid, _effect(sim)
    f["acceleration"][:] = 0.0
    eff.run(sim.state, 0.0, 0.0)
    r = np.linalg.norm(f["position"], axis=1)
    deep = r < R - RE * dp - dp
    scale = sigma / (rho0 * dp * dp)                         # a surface particle's order of acceleration
    assert np.abs(f["acceleration"][deep]).max() < 1e-9 * scale
    assert np.abs(f["acceleration"][~deep]).max() > 0.1 * scale
    x = np.arange(-12, 13)
    g = np.stack(np.meshgrid(x, x, indexing="ij"), -1).reshape(-1, 2)
    rr = np.linalg.norm(g, axis=1)
    rr = rr[rr > 0]
    tension = -eff.c * dp ** 3 * (potential_slope(rr, RE) * rr).sum() / (2 * dim) / dp ** 2
    assert tension / (sigma / dp) == pytest.approx(2.0558, abs=1e-4)
    assert potential_pressure(sim.state, eff)[deep] == pytest.approx(-tension, rel=1e-9)


def test_time_step_limit_is_the_capillary_one():
    sim = harness.simulation(DROP_2D, KONDO)
    sigma, rho0, R, dp, dim = _constants(sim)
    assert _effect(sim).max_time_step(sim.state) == pytest.approx(math.sqrt(rho0 * dp ** 3 / (2 * math.pi * sigma)))


def test_an_interaction_radius_past_the_kernel_support_is_refused():
    with pytest.raises(CaseError) as err:
        harness.simulation(DROP_2D, KONDO + ["fluid.smoothing_ratio=1.5"])       # support 3 dp < 3.1 dp
    assert err.value.key == "effects.surface_tension.interaction_radius"
    with pytest.raises(CaseError) as err:
        harness.simulation(DROP_2D, KONDO + ["effects.surface_tension.coefficient=-1.0"])
    assert err.value.key == "effects.surface_tension.coefficient"


@pytest.mark.parametrize("model", ["csf", "kondo_potential"])
@pytest.mark.parametrize("path", [DROP_2D, DROP_3D, SESSILE])
def test_case_runs_a_few_steps(path, model):
    sim = harness.simulation(path, [f'effects.surface_tension.model="{model}"'])
    for _ in range(3):
        sim.advance(sim.time_step())
    assert np.all(np.isfinite(sim.state.fluid["position"]))
    assert np.all(np.isfinite(sim.state.fluid["acceleration"]))


# -- what the model does to the liquid --------------------------------------------------------------

def test_the_square_lattice_resists_shear():
    # why the liquid comes out elastic: the potential's energy on the lattice changes at second order under
    # an area-preserving shear, d^2 E/d gamma^2 / dp^2 = 0.226 sigma/dp (simple shear along the axes) and
    # -0.054 sigma/dp (pure shear along them), against the capillary stress sigma/R = 0.067 sigma/dp at R = 15 dp
    from scipy.linalg import expm

    n = np.arange(-9, 10)
    g = np.stack(np.meshgrid(n, n, indexing="ij"), -1).reshape(-1, 2).astype(float)
    g = g[np.any(g != 0, axis=1)]
    c = coefficient(1.0, 2, 1.0, RE)                          # sigma = dp = 1

    def modulus(shape, e=1e-3):
        energy = [-0.5 * c * potential(np.linalg.norm(g @ expm(s * shape).T, axis=1), RE).sum() for s in (-e, 0, e)]
        return (energy[0] - 2 * energy[1] + energy[2]) / e ** 2

    assert modulus(np.array([[0.0, 1.0], [0.0, 0.0]])) == pytest.approx(0.2262, abs=1e-3)
    assert modulus(np.diag([1.0, -1.0])) / 4 == pytest.approx(-0.0540, abs=1e-3)


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="measured (1600 particles, 0.3 s, 7228 steps): the shear wave oscillates, "
                                       "its amplitude reversing to -1.06 U; zero-crossing period 0.0735 s, so "
                                       "G = rho (omega/k)^2 = 74 Pa = 0.49 sigma/dp; without the potential "
                                       "(coefficient 1e-9) it decays to 0.75 U by 0.3 s, as exp(-nu k^2 t).  Kondo's "
                                       "pairs on the particle lattice make an elastic solid")
def test_the_liquid_has_no_shear_modulus():
    # a periodic box 40 x 40 dp, u = U sin(k y): a liquid's wave decays without reversing
    L, U, t_end = 0.02, 1e-3, 0.3
    sim = harness.simulation(DROP_2D, KONDO + ["fluid.periodic_length=[0.02, 0.02]", "fluid.viscosity=1e-5",
                                       'fluid.regions=[{shape="rectangle", min=[0.0, 0.0], max=[0.02, 0.02]}]'])
    sigma, rho0, _, dp, _ = _constants(sim)
    f, k = sim.state.fluid, 2 * np.pi / L
    f["velocity"][:, 0] = U * np.sin(k * f["position"][:, 1])
    ts, amps = [], []

    def sample(s):
        ts.append(s.state.t)
        amps.append(2 * np.mean(s.state.fluid["velocity"][:, 0] * np.sin(k * s.state.fluid["position"][:, 1])))

    harness.run_until(sim, t_end, every=0.002, callback=sample)
    period, crossings = harness.zero_crossing_period(np.array(ts), np.array(amps))
    G = rho0 * (2 * np.pi / (period * k)) ** 2
    print(f"shear wave amplitude / U: min {min(amps) / U:+.3f}, end {amps[-1] / U:+.3f}; period {period:.4f} s "
          f"({crossings} crossings): G = {G:.1f} Pa = {G * dp / sigma:.2f} sigma/dp; {sim.state.steps} steps")
    assert min(amps) > 0.0


# -- VALIDATION.md: Kondo's potential -------------------------------------------------------------

def laplace_jump(sim):
    """(p + p_pot, p) mean over the particles within R/2 of the centre (Pa), and the max speed (m/s)."""
    f = sim.state.fluid
    R = sim.case["fluid"]["regions"][0]["radius"]
    x = f["position"]
    inner = np.linalg.norm(x - x.mean(axis=0), axis=1) < R / 2
    total = f["pressure"] + potential_pressure(sim.state, _effect(sim))
    return float(total[inner].mean()), float(f["pressure"][inner].mean()), float(
        np.linalg.norm(f["velocity"], axis=1).max())


def _isph_case(tmp_path):
    text = DROP_2D.read_text()
    for drop in ("sound_speed = 6.0\n", "[effects.continuity_density]\n", "[effects.delta_sph]\ndelta = 0.1\n",
                 "[effects.tait_eos]\n", "[effects.pressure_gradient]\n"):
        text = text.replace(drop, "")
    path = tmp_path / "isph_drop_2d.toml"
    path.write_text(text.replace("[effects.leapfrog]\n", "[effects.projection]\n"))
    return path


@pytest.mark.slow
@pytest.mark.parametrize("scheme", [
    pytest.param("wcsph", marks=pytest.mark.xfail(
        strict=True, reason="measured at 0.3 s (716 particles, 7214 steps): p + p_pot = 5.28 Pa against "
                            "sigma/R = 10 Pa (-47 %); the fluid pressure alone 335.4 Pa (T = 308 Pa of the "
                            "potential's bulk tension on top); at rest, max speed 2e-3 m/s.  The symmetric "
                            "pressure force pushes the surface particles out with their own pressure (~T), "
                            "which cancels part of the tension")),
    pytest.param("isph", marks=pytest.mark.xfail(
        strict=True, reason="measured: the drop never comes to rest: max speed 0.16 m/s after 78 steps "
                            "(1.6 x the capillary speed), 0.45 m/s at 0.15 s (1165 steps; p + p_pot = 89 Pa), "
                            "surface particles thrown to 1.6 R by 0.12 s; likewise (max speed >= 0.04 m/s) with "
                            "free_surface = dirichlet, nu = 1e-3 or time.cfl = 0.1")),
])
def test_kondo_laplace_pressure_jump_2d(scheme, tmp_path):
    # WCSPH: 0.3 s, 1.5 n = 2 periods (the start-up transient has died out by 0.25 s); the projection's drop is
    # thrown apart within 0.15 s
    path, t_end = (DROP_2D, 0.3) if scheme == "wcsph" else (_isph_case(tmp_path), 0.15)
    sim = harness.simulation(path, KONDO + [f"time.end={t_end}"])
    sigma, rho0, R, dp, dim = _constants(sim)
    harness.run_until(sim, t_end)
    total, fluid, vmax = laplace_jump(sim)
    print(f"{scheme}: p + p_pot = {total:.3f} Pa, p = {fluid:.2f} Pa, sigma/R = {sigma / R:.2f} Pa, "
          f"max speed {vmax:.2e} m/s, {sim.state.steps} steps, {sim.state.fluid.count} particles")
    assert vmax < 0.1 * math.sqrt(sigma / (rho0 * R))            # at rest: a tenth of the capillary speed
    assert abs(total - sigma / R) < 0.1 * sigma / R


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="measured at 0.6 s (R = 30 dp, 2828 particles, 14424 steps, 32 s): "
                                       "p + p_pot = 2.05 Pa against sigma/R = 5 Pa (1.1 to 4.3 Pa over 0.4-0.6 s); "
                                       "p = 332.8 Pa; the bulk tension T does not shrink with R, sigma/R does")
def test_kondo_laplace_pressure_jump_2d_finer():
    sim = harness.simulation(DROP_2D, KONDO + ['fluid.regions=[{shape="circle", center=[0.0, 0.0], radius=0.015}]',
                                       "time.end=0.6"])
    sigma, rho0, R, dp, dim = _constants(sim)
    harness.run_until(sim, 0.6)
    total, fluid, vmax = laplace_jump(sim)
    print(f"R = 30 dp: p + p_pot = {total:.3f} Pa, p = {fluid:.2f} Pa, sigma/R = {sigma / R:.2f} Pa, "
          f"max speed {vmax:.2e} m/s, {sim.state.steps} steps, {sim.state.fluid.count} particles")
    assert vmax < 0.1 * math.sqrt(sigma / (rho0 * R))
    assert abs(total - sigma / R) < 0.1 * sigma / R


def quadrupole_period(sim, eps, t_end):
    """Kick the drop with the n = 2 mode's velocity u = a (x, -y) (and 0 along z in 3D: the sectoral
    mode of phi = a (x^2 - y^2)/2), a = eps omega_Rayleigh,
    and measure the period of <x^2 - y^2> (s); also (Rayleigh's period, crossings, mean / amplitude)."""
    sigma, rho0, R, dp, dim = _constants(sim)
    n = 2
    w2 = (n * (n * n - 1) if dim == 2 else n * (n - 1) * (n + 2)) * sigma / (rho0 * R ** 3)
    period = 2 * np.pi / np.sqrt(w2)
    f = sim.state.fluid
    x = f["position"] - f["position"].mean(axis=0)
    a = eps * np.sqrt(w2)
    f["velocity"][:, 0] = a * x[:, 0]
    f["velocity"][:, 1] = -a * x[:, 1]
    ts, qs = [], []

    def sample(s):
        d = s.state.fluid["position"] - s.state.fluid["position"].mean(axis=0)
        ts.append(s.state.t)
        qs.append(np.mean(d[:, 0] ** 2 - d[:, 1] ** 2))

    harness.run_until(sim, t_end, every=period / 100, callback=sample)
    q = np.array(qs)
    measured, crossings = harness.zero_crossing_period(np.array(ts), q)
    return measured, period, crossings, float(q.mean() / (np.abs(q).max() + 1e-300))


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="measured (716 particles, eps = 0.05, nu = 1e-5, 0.6 s, 14437 steps): the "
                                       "kicked drop does not swing back through the circle: <x^2 - y^2> rises to its "
                                       "peak in a quarter of Rayleigh's period and stays there (mean/amplitude 0.87); "
                                       "the zero crossings of what is left (8) are noise: period 0.157 s against "
                                       "Rayleigh's 0.1924 s (0.194 s in a freshly compiled run; 0.094 s at eps = 0.02, "
                                       "0.146 s at eps = 0.1).  The potential's lattice holds the deformation "
                                       "(test_the_liquid_has_no_shear_modulus)")
def test_kondo_oscillating_drop_period_2d():
    sim = harness.simulation(DROP_2D, KONDO + ["fluid.viscosity=1e-5", "time.end=0.6"])
    measured, period, crossings, mean = quadrupole_period(sim, 0.05, 0.6)
    print(f"2D n = 2: period {measured:.4f} s, Rayleigh {period:.4f} s ({measured / period:.3f}), "
          f"{crossings} crossings, mean/amplitude {mean:.2f}")
    assert crossings >= 4 and abs(mean) < 0.5
    assert abs(measured / period - 1) < 0.1


def contact_angle(sim):
    """theta (deg) of a circular cap from the drop's height h above the wall (y = 0) and base width w:
    tan(theta/2) = 2 h / w, h = top particle + dp/2, w = extent of the bottom row + dp; and the height of
    the lowest particle above the wall (m)."""
    dp = sim.case["fluid"]["spacing"]
    x = sim.state.fluid["position"]
    low = x[:, 1].min()
    bottom = x[x[:, 1] < low + 0.5 * dp]
    w = bottom[:, 0].max() - bottom[:, 0].min() + dp
    h = x[:, 1].max() + 0.5 * dp
    return math.degrees(2 * math.atan(2 * h / w)), low


SESSILE_MEASURED = {
    30: "on the wall but hardly spread from its 30 x 15 dp block: 86.8 deg (the potential's shear modulus)",
    90: "pushed off the wall, lowest particle 20 dp above it (149 deg read): the walls' extrapolated pressure "
        "(~ the bulk tension T = 308 Pa) outweighs what the attraction C_w = C/2 pulls back",
    150: "pushed off the wall, lowest particle 71 dp above it (163 deg read), as at 90 deg"}


@pytest.mark.slow
@pytest.mark.parametrize("theta", [
    pytest.param(t, marks=pytest.mark.xfail(strict=True, reason=f"measured at 0.5 s (450 particles): "
                                                                f"{SESSILE_MEASURED[t]}"))
    for t in (30, 90, 150)])
def test_kondo_sessile_drop_contact_angle(theta):
    sim = harness.simulation(SESSILE, KONDO + [f"effects.surface_tension.contact_angle={theta}", "time.end=0.5"])
    dp = sim.case["fluid"]["spacing"]
    harness.run_until(sim, 0.5)
    measured, low = contact_angle(sim)
    print(f"set {theta} deg: measured {measured:.1f} deg, lowest particle {low / dp:.2f} dp above the wall, "
          f"{sim.state.steps} steps")
    assert low < dp                                             # on the wall (its first row at dp/2)
    assert abs(measured - theta) < 10.0


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="measured at 0.2 s (2176 particles, 4806 steps, 36 s): p + p_pot = -3.2 Pa "
                                       "against 2 sigma/R = 37.5 Pa; p = 374.8 Pa (T = 352 Pa); max speed 3e-3 m/s")
def test_kondo_laplace_pressure_jump_3d():
    sim = harness.simulation(DROP_3D, KONDO)
    sigma, rho0, R, dp, dim = _constants(sim)
    harness.run_until(sim, sim.case["time"]["end"])
    total, fluid, vmax = laplace_jump(sim)
    print(f"3D: p + p_pot = {total:.3f} Pa, p = {fluid:.2f} Pa, 2 sigma/R = {2 * sigma / R:.2f} Pa, "
          f"max speed {vmax:.2e} m/s, {sim.state.steps} steps")
    assert vmax < 0.1 * math.sqrt(sigma / (rho0 * R))
    assert abs(total - 2 * sigma / R) < 0.1 * 2 * sigma / R


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="measured (2176 particles, eps = 0.05, nu = 1e-5, 0.2 s = 3 Rayleigh "
                                       "periods of 0.0649 s, 4822 steps, 41 s): one zero crossing, no period; "
                                       "<x^2 - y^2> stays deformed (mean/amplitude 0.89), as in 2D")
def test_kondo_oscillating_drop_period_3d():
    sim = harness.simulation(DROP_3D, KONDO + ["fluid.viscosity=1e-5", "time.end=0.2"])
    measured, period, crossings, mean = quadrupole_period(sim, 0.05, 0.2)
    print(f"3D n = 2: period {measured:.4f} s, Rayleigh {period:.4f} s ({measured / period:.3f}), "
          f"{crossings} crossings, mean/amplitude {mean:.2f}, {sim.state.steps} steps")
    assert crossings >= 4 and abs(mean) < 0.5
    assert abs(measured / period - 1) < 0.1


# -- the continuum surface force (model = "csf") ---------------------------------------------------

def _csf_rates(sim, jitter=0.0, seed=3):
    f = sim.state.fluid
    if jitter:
        f["position"][:] += np.random.default_rng(seed).uniform(-jitter, jitter, f["position"].shape) * \
            sim.case["fluid"]["spacing"]
    _rates(sim)
    return _effect(sim).last


def test_csf_flat_surface_profile():
    # the colour of the rows below a flat surface, and the discrete delta's integral across it: about 1/2 (the
    # void's half of a two-sided colour is missing), which the force divides by
    S, colour, depth = flat_surface_profile("wendland_c2", 2, 2.0, 0.2)
    assert S == pytest.approx(0.4803, abs=1e-4)
    assert colour[0] == pytest.approx(0.6858, abs=1e-4) and colour[3] == pytest.approx(1.0, abs=1e-12)
    assert list(depth[:3]) == [0.5, 1.5, 2.5]


def test_csf_curvature_and_force_of_the_initial_drop():
    # the lattice-cut circle (R = 15 dp): the surface rows' mean curvature, the force's pull per perimeter (the
    # Laplace jump it must hold up) and the net force (CSF is not momentum-conserving; the cut circle's symmetry
    # makes it vanish here, a jittered drop's is reported)
    sim = harness.simulation(DROP_2D)
    sigma, rho0, R, dp, dim = _constants(sim)
    assert _effect(sim).params["model"] == "csf"
    s = _csf_rates(sim)
    f, has = sim.state.fluid, s["has"] > 0
    x = f["position"]
    pull = -np.sum(s["force"] * x / np.linalg.norm(x, axis=1)[:, None]) / (2 * np.pi * R)
    print(f"{has.sum()} of {f.count} particles with a normal; kappa R {np.mean(s['kappa'][has] * R):.3f} "
          f"(std {np.std(s['kappa'][has] * R):.3f}); pull {pull:.3f} Pa (sigma/R = {sigma / R:.2f}); "
          f"net force / sum |F| {np.linalg.norm(s['force'].sum(axis=0)) / np.linalg.norm(s['force'], axis=1).sum():.1e}")
    assert np.all(np.linalg.norm(x[has], axis=1) > R - 3.5 * dp)            # only the surface band has normals
    assert np.mean(s["kappa"][has] * R) == pytest.approx(1.0, abs=0.15)     # the cut circle's staircase: std 0.5
    assert np.linalg.norm(s["force"].sum(axis=0)) < 1e-12 * np.linalg.norm(s["force"], axis=1).sum()
    sim = harness.simulation(DROP_2D)
    s = _csf_rates(sim, jitter=0.2)
    net = np.linalg.norm(s["force"].sum(axis=0)) / np.linalg.norm(s["force"], axis=1).sum()
    print(f"jittered by 0.2 dp: net force / sum |F| = {net:.2e}")
    assert 0.0 < net < 0.25          # measured 0.106: a guard against a regression, not a property of CSF


def test_csf_refusals():
    with pytest.raises(CaseError) as err:
        harness.simulation(DROP_2D, ['effects.surface_tension.model="csv"'])
    assert err.value.key == "effects.surface_tension.model" and "csf" in str(err.value)


def _sampled_jump(sim, t_end, t_from):
    """Mean pressure of the particles within R/2 of the centre (Pa), sampled every 5 ms over [t_from, t_end],
    and the max speed at the end (m/s)."""
    R = sim.case["fluid"]["regions"][0]["radius"]
    ps = []

    def sample(s):
        if s.state.t >= t_from:
            x = s.state.fluid["position"]
            ps.append(s.state.fluid["pressure"][np.linalg.norm(x - x.mean(axis=0), axis=1) < R / 2].mean())

    harness.run_until(sim, t_end, every=0.005, callback=sample)
    return float(np.mean(ps)), float(np.linalg.norm(sim.state.fluid["velocity"], axis=1).max())


CSF_ISPH = ("measured with the CSF (716 particles, projection, time.cfl = 0.25: the capillary step 1.3e-4 s): "
            "p = 16.7 Pa = 1.67 sigma/R and max speed 0.40 m/s at 0.1 s (779 steps): the drop holds 0.96-1.06 "
            "sigma/R for 0.04 s, then goes unstable.  With normal_threshold = 0.2 it stays at rest to 0.1 s "
            "(5.6e-3 m/s) but reads 1.16 sigma/R; earlier variants (before the curvature's moment cut-off): "
            "time.cfl = 0.1 held 0.99 sigma/R to 0.12 s, unstable from 0.14 s; particle_shifting 1.04-1.14 "
            "sigma/R to 0.2 s, unstable from 0.24 s.  Not diagnosed further")


@pytest.mark.parametrize("scheme", ["wcsph", pytest.param("isph", marks=[pytest.mark.slow, pytest.mark.xfail(
    strict=True, reason=CSF_ISPH)])])
def test_csf_laplace_pressure_jump_2d(scheme, tmp_path):
    # WCSPH: the pressure within R/2 averaged over 0.25-0.5 s (the start transient, the fill of the drop's
    # pressure by sound, is over by 0.15 s; acoustic ringing of +-10 % remains); the projection: 0.1 s
    path, t_end, t_from = (DROP_2D, 0.5, 0.25) if scheme == "wcsph" else (_isph_case(tmp_path), 0.1, 0.05)
    sim = harness.simulation(path, [f"time.end={t_end}"])
    sigma, rho0, R, dp, dim = _constants(sim)
    jump, vmax = _sampled_jump(sim, t_end, t_from)
    print(f"csf {scheme}: p = {jump:.3f} Pa, sigma/R = {sigma / R:.2f} Pa ({jump * R / sigma:.3f}), max speed "
          f"{vmax:.2e} m/s, {sim.state.steps} steps, {sim.state.fluid.count} particles")
    assert vmax < 0.1 * math.sqrt(sigma / (rho0 * R))
    assert abs(jump - sigma / R) < 0.1 * sigma / R


def test_csf_oscillating_drop_period_2d():
    sim = harness.simulation(DROP_2D, ["fluid.viscosity=1e-5", "time.end=0.6"])
    measured, period, crossings, mean = quadrupole_period(sim, 0.05, 0.6)
    print(f"csf 2D n = 2: period {measured:.4f} s, Rayleigh {period:.4f} s ({measured / period:.3f}), "
          f"{crossings} crossings, mean/amplitude {mean:.2f}, {sim.state.steps} steps")
    assert crossings >= 4 and abs(mean) < 0.5
    assert abs(measured / period - 1) < 0.1


CSF_SESSILE = {   # measured (450 particles, 1.0 s, 24050 steps), the angle read every 0.05 s over 0.5-1.0 s
    30: "measured: 49.5 deg mean (43.0-57.9 deg); the block flattens but the contact line does not spread to "
        "30 deg",
    90: "measured: 64.1 deg mean (57.0-72.6 deg): the drop spreads past 90 deg; with the adhesion normal on the "
        "whole support (4 rows) and no curvature cut-off it read 84-90 deg at 0.5 s, but that made 30 deg unstable",
    150: "measured: 68.6 deg mean (62.6-78.9 deg): the drop spreads whatever theta (30, 90, 150 read 50, 64, "
         "69 deg); before the curvature cut-off 150 deg read 141 deg at 0.5 s and 104 deg at 1.0 s",
}


# The attempt of 2026-12-22 (not landed) in full: the wall particles near the contact line given the adhesion
# normal and counted in the divergence, the colour summed again with the liquid continued through the wall at theta, the force's delta
# kept that of the walls as liquid, the tension balanced in the walls' pressure extrapolation as gravity is: 30 /
# 90 / 150 deg read 43.5 / 89.4 / 133.9 deg over 0.5-1.0 s (36.9 / 88.6 / 131.7 over 1.0-1.5 s), but at dp =
# 0.25 mm (1 800 particles) the 150 deg drop dewets to a point within 0.15 s and leaves the wall (likewise
# without the tension in the extrapolation), and with the continued colour's delta it did so at 450 particles.
CSF_SESSILE_TRIED = ("; the contact-line particles' curvature is dropped by the moment cut-off (their normal "
                     "neighbours fill 0.2-0.37 of it); wall-particle adhesion normals in the divergence read 43.5 / "
                     "89.4 / 133.9 deg but threw the 150 deg drop off the wall at 1 800 particles (not landed)")


def _csf_sessile_marks(theta):
    return [pytest.mark.xfail(strict=True, reason=CSF_SESSILE[theta] + CSF_SESSILE_TRIED)]


@pytest.mark.slow
@pytest.mark.parametrize("theta", [pytest.param(t, marks=_csf_sessile_marks(t)) for t in (30, 90, 150)])
def test_csf_sessile_drop_contact_angle(theta):
    # the angle of the circular cap through the drop's height and base width, averaged over 0.5-1.0 s (sampled
    # every 0.05 s; the block's relaxation takes the first 0.3 s)
    sim = harness.simulation(SESSILE, [f"effects.surface_tension.contact_angle={theta}", "time.end=1.0"])
    dp = sim.case["fluid"]["spacing"]
    angles, lows = [], []

    def sample(s):
        if s.state.t >= 0.5 - 1e-9:
            a, low = contact_angle(s)
            angles.append(a)
            lows.append(low)

    harness.run_until(sim, 1.0, every=0.05, callback=sample)
    measured = float(np.mean(angles))
    print(f"csf set {theta} deg: {measured:.1f} deg ({min(angles):.1f}-{max(angles):.1f}), lowest particle "
          f"{min(lows) / dp:.2f}-{max(lows) / dp:.2f} dp above the wall, {sim.state.steps} steps")
    assert max(lows) < dp
    assert abs(measured - theta) < 10.0


@pytest.mark.slow
def test_csf_laplace_pressure_jump_3d():
    sim = harness.simulation(DROP_3D)
    sigma, rho0, R, dp, dim = _constants(sim)
    jump, vmax = _sampled_jump(sim, 0.2, 0.1)
    print(f"csf 3D: p = {jump:.3f} Pa, 2 sigma/R = {2 * sigma / R:.2f} Pa ({jump * R / (2 * sigma):.3f}), max speed "
          f"{vmax:.2e} m/s, {sim.state.steps} steps, {sim.state.fluid.count} particles")
    assert vmax < 0.1 * math.sqrt(sigma / (rho0 * R))
    assert abs(jump - 2 * sigma / R) < 0.1 * 2 * sigma / R
