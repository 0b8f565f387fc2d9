"""Running SPH cases in tests through the particle program's driver."""
from __future__ import annotations

from pathlib import Path


ROOT = Path(__file__).resolve().parents[2]
CASES = ROOT / "cases"


def load(path, overrides=()):
    """The checked case dict."""
    from scene.case import load_case

    return load_case(path, list(overrides))


def simulation(path, overrides=()):
    """A particle-program Simulation of a case file (no output files)."""
    from particle_code.program import Simulation

    return Simulation(load(path, overrides))


def run_until(sim, t_end, every=None, callback=None):
    """Advance to t_end (s); call callback(sim) every ``every`` seconds."""
    next_t = 0.0
    while sim.state.t < t_end * (1 - 1e-12):
        if callback is not None and every is not None and sim.state.t >= next_t:
            callback(sim)
            next_t += every
        dt = sim.time_step()
        sim.advance(min(dt, t_end - sim.state.t) if t_end - sim.state.t > 1e-9 * dt else dt)
    return sim
