"""Stop a sequential-staggered run whose interface energy grows: the added-mass instability.

In the weak (explicit, one exchange per step) coupling the structure moves under
forces the fluid computed with the wall where it was one coupling step earlier.
When the fluid mass that reacts to the wall within a step is large against the
structure's mass, this lag does positive work on the structure every cycle and
the interface oscillation grows without bound (Causin, Gerbeau & Nobile 2005,
CMAME 194:4506, sec. 3; for a compressible fluid the reacting mass is the layer
rho_f c dt_c that sound crosses in a step, van Brummelen 2009, J. Appl. Mech.
76:021206).  The run then produces garbage; this guard ends it with a clear error.

Test, every coupling step n on the structure side (J, N, m):

- E_n = 1/2 v'Mv + 1/2 u'Ku, the structure's mechanical energy (its energy
  balance closes, so E_n - E_0 is the interface work less the damping loss);
- S_n = max over the steps so far of |sum_v Fbar_v . u_v|, with Fbar the mean
  interface vertex force over the last ``window`` steps and u the vertex
  displacement: the work that the fluid's sustained load (its weight and mean
  pressure) can do through the interface motion, i.e. what the fluid's potential
  energy can supply.  A structure under a suddenly applied dead load F has
  E = F . u <= S exactly (undamped), so E / S <= 1 in a stable run;
- unstable when E_n > ``ceiling`` S_n and the energy is still growing: fast,
  E_n > ``growth`` E_{n - window}, or slowly and steadily, rising from each of the
  last ``trend`` windows' starts to the next and by ``growth`` over them all
  (E_{n - trend window} < ... < E_{n - window} < E_n, E_n > ``growth`` E_{n - trend window});
  well beyond the supply either way.  For an oscillation of amplitude A
  about the static deflection u_s, E / S ~ A / (2 u_s): the default ceiling 5
  trips at about ten times the static deflection.  The slow test is there because
  just past the limit the growth is slow: measured on the panel at twice its limit,
  x1.15 per 20-step window, the energy x250 over 0.4 s, which the fast test alone
  let run to the end with status "ok".

The guard assumes a passive fluid: a fluid driven by base excitation or a fast
impact can legitimately put more energy in (raise ``ceiling`` or set
``guard = "off"``); a prescribed load has no fluid behind it (``auto`` leaves
the guard off there).  After a restart the window refills before it can trip.
"""
from __future__ import annotations

from collections import deque

import numpy as np

from .link import CouplingError


# A DEM contact on the structure is a stiff spring whose force the structure receives one coupling step late:
# the lag acts as a negative damping k_c dt_c against the structure's own (tests/coupling/test_fsi_panel_wet_sphere.py)
CONTACT_CAUSE = ("; or grains in contact with the structure: the contact force, one coupling step late, acts as a "
                 "negative damping of contact stiffness x coupling.dt against the structure's own damping")


class UnstableCoupling(CouplingError):
    """The interface energy grows beyond what the fluid can supply: the staggered scheme is unstable."""


def guard_active(case: dict) -> bool:
    """``[coupling.stability] guard``: energy, off, or auto (energy when fluid or grains load the interface)."""
    mode = case["coupling"]["stability"]["guard"]
    if mode == "auto":
        return case.get("fluid") is not None or case.get("granular") is not None
    return mode == "energy"


class EnergyGuard:
    """The test of the module doc over a sliding window; ``report`` is a plain dict for summary.json."""

    def __init__(self, case: dict):
        s = case["coupling"]["stability"]
        self.active = guard_active(case)
        self.grains = case.get("granular") is not None
        self.window, self.growth, self.ceiling = int(s["window"]), float(s["growth"]), float(s["ceiling"])
        self.trend = int(s["trend"])
        self.energy = deque(maxlen=self.trend * self.window + 1)   # E over the last trend windows + 1 steps
        self.forces = deque(maxlen=self.window)       # vertex forces (V, 3) of the last window steps
        self.force_sum = None
        self.supply = 0.0
        self.report = {"guard": "energy" if self.active else "off", "window": self.window,
                       "growth": self.growth, "trend": self.trend, "ceiling": self.ceiling, "max_energy_J": 0.0,
                       "max_energy_over_supply": 0.0, "max_interface_displacement_m": 0.0,
                       "unstable_at_s": None}

    def check(self, step: int, t: float, forces: np.ndarray, displacement: np.ndarray, energy: float) -> None:
        """Record coupling step ``step`` (ends at t, s); raise UnstableCoupling when the test trips.

        forces, displacement: interface vertex forces (V, 3) N and displacements (V, 3) m;
        energy: kinetic + strain energy of the structure (J).
        """
        if not self.active:
            return
        if len(self.forces) == self.window:
            self.force_sum -= self.forces[0]
        f = np.array(forces, dtype=float)
        self.force_sum = f.copy() if self.force_sum is None else self.force_sum + f
        self.forces.append(f)
        mean = self.force_sum / len(self.forces)
        self.supply = max(self.supply, abs(float(np.sum(mean * displacement))))
        self.energy.append(energy)
        r = self.report
        umax = float(np.max(np.linalg.norm(displacement, axis=1))) if len(displacement) else 0.0
        r["max_interface_displacement_m"] = max(r["max_interface_displacement_m"], umax)
        r["max_energy_J"] = max(r["max_energy_J"], energy)
        ratio = energy / self.supply if self.supply > 0 else (np.inf if energy > 0 else 0.0)
        if len(self.energy) <= self.window:
            return  # the first window: the start-up transient, nothing to compare with yet
        r["max_energy_over_supply"] = max(r["max_energy_over_supply"], float(ratio))
        if ratio <= self.ceiling:
            return
        growing = self.growing()
        if growing:
            before, steps = growing
            r["unstable_at_s"] = t
            raise UnstableCoupling(
                f"fem side, coupling step {step}, t = {t:.6g} s: interface energy grows: the structure's energy "
                f"rose from {before:.3g} J to {energy:.3g} J over the last {steps} coupling steps, "
                f"{ratio:.3g} times the {self.supply:.3g} J that the fluid's mean load can supply through the "
                f"interface motion (max interface displacement {umax:.3g} m). The sequential-staggered coupling "
                "is unstable (added-mass effect: too much fluid mass against the structure's mass per "
                f"coupling step{CONTACT_CAUSE if self.grains else ''}); use a smaller coupling.dt, a "
                "heavier/thicker structure or coupling.scheme = \"implicit\", or set [coupling.stability] "
                "guard = \"off\" to run on")

    def growing(self):
        """(energy at its start J, coupling steps) of the growth the test of the module doc sees, or None."""
        e, w = self.energy, self.window
        now = e[-1]
        if now > self.growth * e[-1 - w]:
            return e[-1 - w], w
        if len(e) < self.trend * w + 1:
            return None
        starts = [e[-1 - k * w] for k in range(self.trend, -1, -1)]   # oldest first, now last
        if all(a < b for a, b in zip(starts, starts[1:])) and now > self.growth * starts[0]:
            return starts[0], self.trend * w
        return None
