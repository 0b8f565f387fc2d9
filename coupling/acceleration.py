"""Fixed-point acceleration of the implicit coupling step: constant, Aitken, IQN-ILS.

Within coupling step n the structure maps the interface motion x_k that the
particles used (vertex displacements and velocities) to the motion it computes
under their forces, x~_k = S(F(x_k)); the step has converged when
x~_k = x_k.  Plain iteration x_{k+1} = x~_k diverges exactly when the staggered
scheme is unstable (a heavy fluid on a light structure), so the next iterate is
an accelerated combination of the past ones:

- ``constant``: x_{k+1} = x_k + omega r_k, r_k = x~_k - x_k, fixed omega;
- ``aitken`` (Irons & Tuck 1969; Kuettler & Wall 2008, Comput. Mech. 43:61,
  eq. 44): omega_k = -omega_{k-1} r_{k-1}.(r_k - r_{k-1}) / |r_k - r_{k-1}|^2;
  the first iteration of a step uses sign(omega) min(omega_0, |omega|) of the
  last one (as preCICE does);
- ``iqn-ils`` (Degroote, Bathe & Vierendeels 2009, Comput. Struct. 87:793,
  eqs. 13-17): the columns V = [Delta r_i], W = [Delta x~_i] of this step's
  iterations and of the last ``reuse`` steps' give a least-squares model of the
  inverse residual Jacobian; c = argmin |V c + r_k|, x_{k+1} = x~_k + W c.
  Near-dependent columns are dropped by the QR2 filter (Haelterman et al. 2016,
  Comput. Struct. 171:9): in order newest first, a column whose part orthogonal
  to those kept is below ``filter`` times its norm goes; with no column left it
  falls back to x_k + omega_0 r_k.

The residual and the coefficients come from the displacement block only (one
unit, no scaling between blocks); the velocity block is combined with the same
coefficients (preCICE's "secondary data").  Every combination is affine, so a
velocity iterate stays the one Newmark's linear relation gives for its
displacement, up to the start-of-step iterate.
"""
from __future__ import annotations

from collections import deque

import numpy as np


class ConstantRelaxation:
    """x_{k+1} = x_k + omega (x~_k - x_k)."""

    name = "constant"

    def __init__(self, relaxation: float, **_):
        self.omega0 = float(relaxation)
        self.omega = self.omega0

    def begin_step(self) -> None:
        pass

    def next_iterate(self, x: np.ndarray, x_tilde: np.ndarray, primary: slice) -> np.ndarray:
        return x + self.omega * (x_tilde - x)

    def end_step(self) -> None:
        pass

    def state(self) -> dict:
        return {"omega": np.array(self.omega)}

    def load_state(self, saved: dict) -> None:
        self.omega = float(saved["omega"])


class Aitken(ConstantRelaxation):
    """Dynamic relaxation with Aitken's Delta^2 factor (module doc)."""

    name = "aitken"

    def __init__(self, relaxation: float, **_):
        super().__init__(relaxation)
        self.residual = None  # r_{k-1} of this step (displacement block)

    def begin_step(self) -> None:
        self.residual = None
        self.omega = float(np.sign(self.omega) or 1.0) * min(self.omega0, abs(self.omega))

    def next_iterate(self, x, x_tilde, primary):
        r = (x_tilde - x)[primary]
        if self.residual is not None:
            dr = r - self.residual
            denominator = float(dr @ dr)
            if denominator > 0.0:
                self.omega = -self.omega * float(self.residual @ dr) / denominator
        self.residual = r.copy()
        return x + self.omega * (x_tilde - x)


class IQNILS:
    """Interface quasi-Newton with an inverse Jacobian from a least-squares model (module doc)."""

    name = "iqn-ils"

    def __init__(self, relaxation: float, reuse: int = 8, filter: float = 1e-2, **_):
        self.omega0 = float(relaxation)
        self.filter = float(filter)
        self.reuse = int(reuse)
        self.previous = deque(maxlen=self.reuse)  # (V, W) column blocks of past steps, newest last
        self.V, self.W = [], []                   # this step's columns, newest last
        self.last = None                          # (r, x~) of the last iteration of this step
        self.columns_used = 0

    def begin_step(self) -> None:
        self.V, self.W, self.last = [], [], None

    def _columns(self):
        """(V, W) as matrices, newest column first: this step's, then the reused steps'."""
        vs = self.V[::-1] + [c for V, _ in reversed(self.previous) for c in V[::-1]]
        ws = self.W[::-1] + [c for _, W in reversed(self.previous) for c in W[::-1]]
        return vs, ws

    def next_iterate(self, x, x_tilde, primary):
        r = (x_tilde - x)[primary]
        if self.last is not None:
            self.V.append(r - self.last[0])
            self.W.append(x_tilde - self.last[1])
        self.last = (r.copy(), x_tilde.copy())
        vs, ws = self._columns()
        keep, q = [], []
        for i, v in enumerate(vs):  # QR2 filter by modified Gram-Schmidt, newest first
            norm = float(np.linalg.norm(v))
            w = v.copy()
            for e in q:
                w -= (e @ w) * e
            rest = float(np.linalg.norm(w))
            if norm > 0.0 and rest > self.filter * norm:
                keep.append(i)
                q.append(w / rest)
        self.columns_used = len(keep)
        if not keep:
            return x + self.omega0 * (x_tilde - x)
        V = np.column_stack([vs[i] for i in keep])
        W = np.column_stack([ws[i] for i in keep])
        c, *_ = np.linalg.lstsq(V, -r, rcond=None)
        return x_tilde + W @ c

    def end_step(self) -> None:
        if self.reuse > 0 and self.V:
            self.previous.append((self.V, self.W))
        self.V, self.W, self.last = [], [], None

    def state(self) -> dict:
        """The reused columns as arrays (for the structure's checkpoint file)."""
        out = {"steps": np.array([len(V) for V, _ in self.previous], dtype=np.int64)}
        if self.previous:
            out["V"] = np.array([c for V, _ in self.previous for c in V])
            out["W"] = np.array([c for _, W in self.previous for c in W])
        return out

    def load_state(self, saved: dict) -> None:
        self.previous.clear()
        start = 0
        for n in saved["steps"]:
            n = int(n)
            self.previous.append((list(saved["V"][start:start + n]), list(saved["W"][start:start + n])))
            start += n


ACCELERATIONS = {c.name: c for c in (ConstantRelaxation, Aitken, IQNILS)}


def make_acceleration(c: dict):
    """The acceleration that ``[coupling]`` names (IQN-ILS unless it names one), with its keys."""
    return ACCELERATIONS[c["acceleration"] or "iqn-ils"](relaxation=c["relaxation"], reuse=c["reuse"], filter=c["filter"])
