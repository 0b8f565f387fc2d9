"""Invariants: closed box without walls' forces conserves mass exactly and momentum to round-off;
a symmetric set-up stays symmetric."""
import textwrap

import numpy as np

from tests.sph import harness

CASE = """
[case]
dimension = 2
[time]
end = 0.05
[fluid]
spacing = 0.01
kernel = "{kernel}"
sound_speed = 10.0
initial_pressure = "zero"
periodic_length = [{per}, 0.0]
[[fluid.regions]]
shape = "rectangle"
min = [0.0, 0.0]
max = [0.3, 0.2]
velocity = [0.0, 0.0]
[[fluid.regions]]
shape = "circle"
center = [0.15, 0.32]
radius = 0.07
velocity = [0.0, -1.0]
[effects.fluid_neighbours]
[effects.continuity_density]
[effects.delta_sph]
variant = "molteni"
[effects.tait_eos]
[effects.pressure_gradient]
[effects.artificial_viscosity]
alpha = 0.05
[effects.laminar_viscosity]
[effects.leapfrog]
[fluid.x]
"""


def _sim(tmp_path, kernel="wendland_c2", per=0.3):
    text = textwrap.dedent(CASE).format(kernel=kernel, per=per).replace("[fluid.x]\n", "")
    text = text.replace('initial_pressure = "zero"', 'initial_pressure = "zero"\nviscosity = 1e-4')
    path = tmp_path / "inv.toml"
    path.write_text(text)
    return harness.simulation(path)


def test_mass_and_momentum(tmp_path):
    # A drop falling into a layer, periodic in x, no walls, no gravity: only pair forces act.
    sim = _sim(tmp_path)
    f = sim.state.fluid
    m0 = f["mass"].sum()
    p0 = (f["mass"][:, None] * f["velocity"]).sum(0)
    scale = (f["mass"] * np.linalg.norm(f["velocity"], axis=1)).sum()
    harness.run_until(sim, 0.05)
    f = sim.state.fluid
    p1 = (f["mass"][:, None] * f["velocity"]).sum(0)
    drift = np.abs(p1 - p0).max() / scale
    print(f"momentum drift {drift:.2e} of sum m|v| after {sim.state.steps} steps")
    assert f["mass"].sum() == m0
    assert drift < 1e-12


def test_symmetric_stays_symmetric(tmp_path):
    # Mirror symmetry about x = 0.15 (the drop centre); periodic box of width 0.3.
    sim = _sim(tmp_path, kernel="morris_quintic")
    harness.run_until(sim, 0.03)
    f = sim.state.fluid
    x, v = f["position"], f["velocity"]
    mirror = np.c_[0.3 - x[:, 0], x[:, 1]]
    # For every particle, its mirror image is (nearly) a particle with mirrored velocity.
    from scipy.spatial import cKDTree
    d, j = cKDTree(x).query(mirror)
    vel_err = np.abs(v[j, 0] + v[:, 0]).max() + np.abs(v[j, 1] - v[:, 1]).max()
    print(f"symmetry: position mismatch {d.max():.2e} m, velocity mismatch {vel_err:.2e} m/s")
    assert d.max() < 1e-6 and vel_err < 1e-6
