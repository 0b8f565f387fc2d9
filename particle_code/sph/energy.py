"""The fluid's energy budget, effect by effect (probe kind ``energy_budget``).

In the frame of the tank base (where base excitation acts as the body force -a_g) the
fluid's energy is kinetic + gravitational potential + internal (elastic energy of the
weakly compressible liquid):

    E = sum_a m_a |v_a|^2 / 2  -  sum_a m_a g . x_a  +  sum_a m_a e(rho_a),
    e(rho) = int_rho0^rho p/rho'^2 drho'
           = B [(rho^6 - rho0^6) / (6 rho0^7) + 1/rho - 1/rho0] + p_b (1/rho0 - 1/rho)   (Tait, gamma = 7)

Each step the meter records what every effect added to the fluid's acceleration
(forces phase) and density rate (density phase), and books

    work_e     += dt sum_a m_a  da_a^e . (v_a^n + v_a^{n+1}) / 2      (exactly the kinetic energy
                                                                  change that term caused: leapfrog)
    internal_e += dt sum_a m_a (p_a / rho_a^2) drho_a^e               (p at the stored density rho*)

so that the kinetic energy changes by sum_e work_e to round-off, the internal energy by
sum_e internal_e, and the potential energy by -work_gravity, both to first order in dt.
``residual`` = E - E_0 - sum_{e != gravity} work_e - sum_e internal_e is the part of the
energy change no effect accounts for (time integration).  Pressure work and the continuity
equation's internal energy cancel pair by pair in the semi-discrete equations (symmetric
forms, Bonet & Lok 1999); viscosity, delta-SPH and damping dissipate; base excitation puts
work in; the wall terms exchange work with the walls.  Measured on one particle rank
(the meter needs every particle's rates in one place).
"""
from __future__ import annotations

from collections import defaultdict

import numpy as np
from numba import njit



@njit(cache=True)
def _power(mass, da, v0, v1):
    """sum_a m_a da_a . (v0_a + v1_a) / 2 (W)."""
    s = 0.0
    for i in range(mass.shape[0]):
        for k in range(da.shape[1]):
            s += 0.5 * mass[i] * da[i, k] * (v0[i, k] + v1[i, k])
    return s


@njit(cache=True)
def _internal_rate(mass, pressure, density, drho):
    """sum_a m_a p_a / rho_a^2 drho_a (W)."""
    s = 0.0
    for i in range(mass.shape[0]):
        s += mass[i] * pressure[i] / (density[i] * density[i]) * drho[i]
    return s


def tait_internal_energy(mass, density, rho0, B, background=0.0) -> float:
    """sum_a m_a e(rho_a) (J) for the Tait equation of state with gamma = 7."""
    r = np.asarray(density, float)
    e = B * ((r ** 6 - rho0 ** 6) / (6 * rho0 ** 7) + 1 / r - 1 / rho0) + background * (1 / rho0 - 1 / r)
    return float(np.sum(mass * e))


class FluidEnergyMeter:
    """Books each effect's work and internal-energy change on the fluid (J); see the module doc.
    Installed on the step by the ``energy_budget`` probe (``Step.meter``)."""

    TRACKED = {"forces": "acceleration", "density": "density_rate"}

    def __init__(self, effects):
        self.forces = [e.name for e in effects if e.phase == "forces"]
        self.density = [e.name for e in effects if e.phase == "density"]
        self.work = defaultdict(float)
        self.internal = defaultdict(float)
        self._before = None
        self._added: dict[str, np.ndarray] = {}

    def begin(self, effect, state) -> None:
        field = self.TRACKED.get(effect.phase)
        if field is not None and state.fluid is not None:
            self._before = state.fluid[field].copy()

    def end(self, effect, state) -> None:
        field = self.TRACKED.get(effect.phase)
        if field is None or state.fluid is None:
            return
        added = state.fluid[field] - self._before
        self._added[effect.name] = self._added[effect.name] + added if effect.name in self._added else added

    def before_integrate(self, state) -> None:
        self._v0 = state.fluid["velocity"].copy()

    def after_integrate(self, state, dt: float) -> None:
        f = state.fluid
        for name, added in self._added.items():
            if added.ndim == 2:
                self.work[name] += dt * _power(f["mass"], added, self._v0, f["velocity"])
            else:
                self.internal[name] += dt * _internal_rate(f["mass"], f["pressure"], f["density"], added)
        self._added.clear()


class EnergyBudgetProbe:
    """The fluid's energy and what each effect did to it (J), as datasets ``<name>/<component>``."""

    unit = "J"
    shape = ()
    doc = "fluid energy budget"

    def __init__(self, spec: dict, case: dict):
        self.fl = None
        self.meter = None
        self.e0 = None

    def attach(self, step, state) -> None:
        if state.decomposition is not None:
            raise ValueError("probe kind \"energy_budget\" runs on one particle rank (--particle-ranks 1)")
        self.fl = state.fluid_constants
        self.background = self.fl.background_pressure
        self.meter = step.meter = FluidEnergyMeter(step.effects)
        self.components = (["kinetic", "potential", "internal", "total", "residual"]
                           + [f"work_{n}" for n in self.meter.forces] + [f"internal_{n}" for n in self.meter.density])

    def sample(self, state, t) -> dict:
        f = state.fluid
        kinetic = 0.5 * float(np.sum(f["mass"][:, None] * f["velocity"] ** 2))
        potential = -float(np.sum(f["mass"] * (f["position"] @ self.fl.gravity)))
        internal = tait_internal_energy(f["mass"], f["density"], self.fl.rho0, self.fl.B, self.background)
        total = kinetic + potential + internal
        if self.e0 is None:
            self.e0 = total
        m = self.meter
        booked = sum(v for k, v in m.work.items() if k != "gravity") + sum(m.internal.values())
        out = {"kinetic": kinetic, "potential": potential, "internal": internal, "total": total,
               "residual": total - self.e0 - booked}
        out.update({f"work_{n}": m.work[n] for n in m.forces})
        out.update({f"internal_{n}": m.internal[n] for n in m.density})
        return out
