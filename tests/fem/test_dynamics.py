"""Newmark time integration: energy conservation and base excitation vs the SDOF modal solution.

Average acceleration (beta = 1/4, gamma = 1/2) conserves 1/2 v'Mv + 1/2 u'Ku of an
undamped, unloaded linear system exactly (the trapezoidal rule; Hughes, The
Finite Element Method, sec. 9.3), so the drift is round-off.

Base excitation (Chopra, Dynamics of Structures, sec. 13.1): with mass-normalised
mode phi_1, Gamma_1 = phi_1' M 1_y and q'' + 2 zeta omega q' + omega^2 q = -Gamma_1 a_g(t),
the tip response is u_tip = phi_1,tip q(t).
"""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tests.fem.conftest import cantilever_case, make_case
from fem_code.loads import influence_vectors
from fem_code.model import StructuralModel, StructuralSolver


def test_undamped_free_vibration_conserves_energy():
    case = make_case(cantilever_case(div=(8, 1, 1)))
    m = StructuralModel(case)
    f = np.zeros(m.ndof)
    tip = np.nonzero(np.isclose(m.mesh.p[0], 1.0))[0]
    f[3 * tip + 2] = -1000.0 / len(tip)
    u0 = m.static(f)                                   # released from the static tip deflection
    f1, _ = m.modes(k=1)
    solver = StructuralSolver(m, dt=1.0 / (20 * f1[0]))
    solver.init(u0=u0)
    e0 = sum(solver.integrator.energy(solver.state))
    drift = 0.0
    for _ in range(1000):
        solver.step()
        e = solver.energy()
        drift = max(drift, abs(e["kinetic"] + e["strain"] - e0) / e0)
    print(f"Newmark average acceleration: max relative energy drift over 1000 steps {drift:.2e}")
    assert solver.integrator.factorisations == 1
    assert drift < 1e-8


def sdof_and_fe(ratio: float, periods: int = 12, steps_per_period: int = 100):
    zeta, amp = 0.02, 0.5                               # damping ratio, ground acceleration m/s^2
    s = cantilever_case(L=1.0, b=0.1, h=0.12, div=(12, 2, 2))
    m0 = StructuralModel(make_case(s))
    freqs, phi = m0.modes(k=4)
    f1 = freqs[0]
    fe = ratio * f1
    s["damping"] = {"ratios": [zeta, zeta], "frequencies": [f1, 4 * f1]}
    s["monitors"] = [{"name": "tip", "point": [1.0, 0.05, 0.06]}]
    eff = {"base_excitation": {"kind": "sine", "amplitude": [0.0, amp, 0.0], "period": 1.0 / fe}}
    m = StructuralModel(make_case(s, eff))
    dt = 1.0 / (fe * steps_per_period)
    solver = StructuralSolver(m, dt)
    solver.init()
    k = m.monitors["tip"]
    n = periods * steps_per_period
    t = np.arange(1, n + 1) * dt
    u_tip = np.empty(n)
    q_fe = np.empty(n)
    p1 = phi[:, 0]
    for i in range(n):
        solver.step()
        u = solver.u
        u_tip[i] = u[3 * k + 1]
        q_fe[i] = p1 @ (m.M @ u)
    # SDOF reference with the FE mode (mass-normalised) and the same ratio
    w = 2 * math.pi * f1
    gamma1 = p1 @ (m.M @ influence_vectors(m.ndof)[1])
    rhs = lambda tt, y: [y[1], -2 * zeta * w * y[1] - w * w * y[0]
                         - gamma1 * amp * math.sin(2 * math.pi * fe * tt)]
    sol = solve_ivp(rhs, (0, t[-1]), [0.0, 0.0], t_eval=t, rtol=1e-10, atol=1e-16, method="DOP853")
    q = sol.y[0]
    return t, u_tip, q_fe, q, p1[3 * k + 1], solver


@pytest.mark.parametrize("ratio", [1.0, 0.6])
def test_base_excitation_matches_sdof_modal_solution(ratio):
    t, u_tip, q_fe, q, phi_tip, solver = sdof_and_fe(ratio)
    last = t > t[-1] - 2.0 * (t[-1] / 12)               # the last two excitation periods
    ref_tip = phi_tip * q
    peak_err = abs(np.abs(u_tip[last]).max() - np.abs(ref_tip[last]).max()) / np.abs(ref_tip[last]).max()
    hist_err = np.abs(u_tip - ref_tip).max() / np.abs(ref_tip).max()
    modal_err = np.abs(q_fe - q).max() / np.abs(q).max()
    print(f"base excitation at {ratio:.1f} f1: tip peak error {peak_err:.3%}, tip history error "
          f"{hist_err:.3%}, modal coordinate error {modal_err:.3%}")
    assert solver.integrator.factorisations == 1
    assert peak_err < 0.03
    assert hist_err < 0.03
    assert modal_err < 0.03
    e = solver.energy()
    assert abs(e["balance"]) < 1e-8 * max(e["external_work"], e["damping_loss"])
