"""Newmark time integration of M u'' + C u' + K u = f(t) on the free DOFs.

Newmark (1959), J. Eng. Mech. Div. ASCE 85(EM3):67, in the incremental form of
Chopra, Dynamics of Structures, 4th ed., Table 5.4.2 / sec. 16.3:

  u_{n+1} = u_n + dt v_n + dt^2 [(1/2 - beta) a_n + beta a_{n+1}]
  v_{n+1} = v_n + dt [(1 - gamma) a_n + gamma a_{n+1}]

Solved for u_{n+1} with the effective stiffness
  K_eff = K + gamma/(beta dt) C + 1/(beta dt^2) M,
which is SPD and factorised once (sparse Cholesky, ``factorise.Cholesky``) and
reused; each step is then matrix-vector products and one forward/back
substitution.  A new dt refactorises.  beta = 1/4, gamma = 1/2 (average
acceleration, the trapezoidal rule) is unconditionally stable and, without
damping and load, conserves 1/2 v'Mv + 1/2 u'Ku exactly.

The integrator is ``init`` + ``step`` over an explicit ``State`` (STYLE.md item 8);
the driver owns dt.  Units: u m, v m/s, a m/s^2, f N, t s.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .factorise import Cholesky


@dataclass(frozen=True)
class State:
    t: float
    u: np.ndarray   # free-DOF displacement
    v: np.ndarray
    a: np.ndarray
    f: np.ndarray   # free-DOF load at t (kept for the energy balance)


class Newmark:
    """Newmark integrator for reduced (free-DOF) matrices K, M, C (scipy sparse)."""

    def __init__(self, K, M, C=None, beta: float = 0.25, gamma: float = 0.5):
        if not (gamma >= 0.5 and beta >= 0.0):
            raise ValueError(f"Newmark needs gamma >= 1/2 and beta >= 0, got beta={beta}, gamma={gamma}")
        if beta == 0.0:
            raise ValueError("beta = 0 (explicit central difference) is not offered: "
                             "the effective matrix would be the consistent mass")
        self.K, self.M = K.tocsc(), M.tocsc()
        self.C = None if C is None else C.tocsc()
        self.beta, self.gamma = beta, gamma
        self.dt = None
        self._lu = None
        self.factorisations = 0

    def _factorise(self, dt: float) -> None:
        b, g = self.beta, self.gamma
        Keff = self.K + (1.0 / (b * dt * dt)) * self.M
        if self.C is not None:
            Keff = Keff + (g / (b * dt)) * self.C
        self._lu = Cholesky(Keff)
        self.dt = dt
        self.factorisations += 1

    def init(self, u0: np.ndarray, v0: np.ndarray, f0: np.ndarray, t0: float = 0.0) -> State:
        """Initial state; a0 from M a0 = f0 - C v0 - K u0."""
        r = f0 - self.K @ u0 - (self.C @ v0 if self.C is not None else 0.0)
        a0 = Cholesky(self.M, refine=True).solve(r)
        return State(t0, u0.copy(), v0.copy(), a0, f0.copy())

    def step(self, s: State, dt: float, f1: np.ndarray) -> State:
        """Advance ``s`` by ``dt`` under the load ``f1`` at t + dt."""
        if self._lu is None or dt != self.dt:
            self._factorise(dt)
        b, g = self.beta, self.gamma
        # predictors (the part of u_{n+1}, v_{n+1} known from step n)
        up = s.u + dt * s.v + (0.5 - b) * dt * dt * s.a
        vp = s.v + (1.0 - g) * dt * s.a
        rhs = f1 + self.M @ (up / (b * dt * dt))
        if self.C is not None:
            rhs -= self.C @ (vp - (g / (b * dt)) * up)
        u1 = self._lu.solve(rhs)
        a1 = (u1 - up) / (b * dt * dt)
        v1 = vp + g * dt * a1
        return State(s.t + dt, u1, v1, a1, f1.copy())

    def energy(self, s: State) -> tuple[float, float]:
        """(kinetic 1/2 v'Mv, strain 1/2 u'Ku) in J."""
        return 0.5 * s.v @ (self.M @ s.v), 0.5 * s.u @ (self.K @ s.u)
