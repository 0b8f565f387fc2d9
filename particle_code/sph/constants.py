"""Derived constants of the fluid, shared by the SPH effects: computed once per run
(``ParticleState.fluid_constants``) from ``[fluid]`` and the parameters of the effects that
set the fluid's state for all others (gravity, the equation of state's background
pressure, the neighbour lists' Verlet skin), so that no effect reads another's
parameters from the case."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kernels import KERNELS, Kernel


@dataclass(frozen=True)
class Fluid:
    """rho0 (kg/m^3), dp (m), h (m), support (m), c0 (m/s), B = rho0 c0^2/7 (Pa), nu (m^2/s), mass (kg)."""

    dim: int
    rho0: float
    dp: float
    h: float
    kernel: Kernel
    support: float
    c0: float
    B: float
    nu: float
    mass: float
    period: np.ndarray        # (dim,) 0 = not periodic
    periodic_origin: np.ndarray
    gravity: np.ndarray       # (dim,) m/s^2, from [effects.gravity] (zero when off)
    background_pressure: float = 0.0   # Pa, [effects.tait_eos] background_pressure
    skin: float = 0.1                  # Verlet skin as a fraction of the support, [effects.fluid_neighbours] skin

    @property
    def periodic(self) -> bool:
        return bool(np.any(self.period > 0))


def gravity_of(case: dict) -> np.ndarray:
    """The gravity vector (m/s^2) the case's gravity effect applies; zero if it is off."""
    dim = case["case"]["dimension"]
    g = case.get("effects", {}).get("gravity")
    if g is None:
        return np.zeros(dim)
    if g.get("acceleration") is not None:
        return np.array(g["acceleration"], dtype=float)
    return np.eye(dim)[dim - 1] * -9.81


def fluid_constants(case: dict) -> Fluid:
    f = case["fluid"]
    effects = case.get("effects", {})
    dim = case["case"]["dimension"]
    kernel = KERNELS[f["kernel"]]
    h = f["spacing"] * f["smoothing_ratio"]
    # the projection scheme needs no sound speed: c0 (and B) are NaN when the case gives none
    c0 = (f["sound_speed"] if f["sound_speed"] is not None
          else 10.0 * f["expected_max_speed"] if f["expected_max_speed"] is not None else float("nan"))
    per = np.zeros(dim) if f["periodic_length"] is None else np.array(f["periodic_length"], dtype=float)
    org = np.zeros(dim) if f["periodic_origin"] is None else np.array(f["periodic_origin"], dtype=float)
    return Fluid(dim=dim, rho0=f["rest_density"], dp=f["spacing"], h=h, kernel=kernel,
                 support=kernel.support(h), c0=c0, B=f["rest_density"] * c0 * c0 / 7.0,
                 nu=f["viscosity"], mass=f["rest_density"] * f["spacing"] ** dim,
                 period=per, periodic_origin=org, gravity=gravity_of(case),
                 background_pressure=float(effects.get("tait_eos", {}).get("background_pressure", 0.0)),
                 skin=float(effects.get("fluid_neighbours", {}).get("skin", 0.1)))
