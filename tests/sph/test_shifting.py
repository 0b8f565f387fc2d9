"""Particle shifting (particle_code/sph/shifting.py) in the 2D wall-weight box of 800 particles.

- The carry of density and velocity to the shifted position is exact for linear
  fields (renormalised gradients), next to the walls included.
- Shifting evens out a disordered lattice: the spread of the particle
  concentration C over the particles with a full support falls, and no
  particle crosses a wall.
"""
from __future__ import annotations

import numpy as np

from tests.sph import harness
from tests.sph import wall_cases as wcs

CASE = harness.CASES / "sph_ww_hydrostatic_box.toml"
DP, W, H = 0.01, 0.4, 0.2


def _shifting_box(tmp_path, jitter, seed=3):
    path = tmp_path / "box_shifting.toml"
    path.write_text(CASE.read_text() + "\n[effects.particle_shifting]\n")
    sim = wcs.simulation(path)
    f = sim.state.fluid
    rng = np.random.default_rng(seed)
    f["position"][:] += rng.uniform(-jitter, jitter, f["position"].shape) * DP
    return sim


def _shift_once(sim):
    """One evaluation of the shifting effect on the current positions (lists and wall sheets fresh)."""
    st = sim.state
    st.zero_accumulators()
    sim.step.run_phases(st, st.t, 1e-5, ("neighbours", "density"))
    effect = next(e for e in sim.step.effects if e.name == "particle_shifting")
    sim.step.run_effect(effect, st, st.t + 1e-5, 1e-5)
    st.steps += 1
    return effect


def test_shift_carries_linear_fields_exactly(tmp_path):
    sim = _shifting_box(tmp_path, 0.2)
    f = sim.state.fluid

    def rho_of(x):
        return 1000.0 + 30.0 * x[:, 0] - 50.0 * x[:, 1]

    def v_of(x):
        return np.column_stack([0.3 * x[:, 1] - 0.1 * x[:, 0], 0.2 * x[:, 0] + 0.05 * x[:, 1]])

    f["density"][:] = rho_of(f["position"])
    f["velocity"][:] = v_of(f["position"])
    _shift_once(sim)
    moved = np.linalg.norm(f["shift"], axis=1) > 0
    x = f["position"]
    near_wall = moved & ((x[:, 0] < 3 * DP) | (x[:, 0] > W - 3 * DP) | (x[:, 1] < 3 * DP))
    drho = np.abs(f["density"][moved] - rho_of(x[moved])).max()
    dv = np.abs(f["velocity"][moved] - v_of(x[moved])).max()
    print(f"shifted {moved.sum()} of {f.count} ({near_wall.sum()} within 3 dp of a wall); "
          f"largest shift {np.linalg.norm(f['shift'], axis=1).max() / DP:.4f} dp; carry error rho {drho:.2e} "
          f"kg/m^3, v {dv:.2e} m/s")
    assert moved.sum() > f.count // 2 and near_wall.sum() > 50
    assert drho < 1e-9 and dv < 1e-12


def test_shifting_evens_out_a_disordered_lattice(tmp_path):
    from particle_code.sph.shifting import concentration

    sim = _shifting_box(tmp_path, 0.25)
    st = sim.state
    effect = _shift_once(sim)
    full = effect.full

    def spread():
        st.zero_accumulators()
        sim.step.run_phases(st, st.t, 1e-5, ("neighbours", "density"))
        conc = concentration(st)[0]
        deep = st.fluid["position"][:, 1] < H - 4 * DP      # full support, walls included
        return float(np.std(conc[deep] / full)), float(np.mean(conc[deep] / full))

    before, mean0 = spread()
    for _ in range(300):
        _shift_once(sim)
    after, mean1 = spread()
    x = st.fluid["position"]
    print(f"concentration spread (std of C / C_lattice, deeper than 4 dp): {before:.4f} -> {after:.4f} after "
          f"300 shifts (mean {mean0:.4f} -> {mean1:.4f})")
    assert np.all((x[:, 0] > 0) & (x[:, 0] < W) & (x[:, 1] > 0))
    assert after < 0.2 * before
