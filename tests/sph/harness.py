"""Running SPH cases in tests through the particle program's driver."""
from __future__ import annotations

from pathlib import Path

import numpy as np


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


def zero_crossing_period(t, s):
    """(period (s), crossing count) of an oscillating signal s(t), its mean removed: the
    mean spacing of the upward zero crossings and that of the downward ones, averaged (an
    error in the mean shifts the two kinds of crossing in opposite directions, so it
    cancels); each crossing time interpolated linearly between the samples."""
    e = s - s.mean()
    periods, count = [], 0
    for q in (e, -e):
        up = np.nonzero((q[:-1] < 0) & (q[1:] >= 0))[0]
        cross = t[up] - q[up] * (t[up + 1] - t[up]) / (q[up + 1] - q[up])
        periods.append(np.mean(np.diff(cross)) if len(cross) > 1 else np.nan)
        count += len(cross)
    return float(np.mean(periods)), count


def record_probes(sim, names, every=0.005):
    """Run ``sim`` to its end, sampling the probes ``names``; (times, {name: samples})."""
    probes = dict(sim.probes)
    ts, out = [], {n: [] for n in names}

    def sample(s):
        ts.append(s.state.t)
        for n in names:
            out[n].append(probes[n].sample(s.state, s.state.t))

    run_until(sim, sim.case["time"]["end"], every=every, callback=sample)
    return np.array(ts), {n: np.array(v) for n, v in out.items()}
