"""SPHERIC Test 2 (Kleefsman et al. 2005): the measurement and the errors VALIDATION.md scores.

The measured histories (``data/spheric_test2/experiment.dat.gz``, about 1 kHz) and, for a
run of ``cases/spheric_dam_break.toml``, the errors against them:

- P1 (box front face, 2.1 cm above the floor): time (s) and value (Pa) of the first impact's
  peak, against the measured 11.2 kPa at 0.415 s; targets 0.02 s and 25 %;
- P1's arrival (the first sample above 2 kPa) against the measured 0.395 s, reported (no target);
- H2 (x = 0.992 m) and H4 (x = 2.638 m, in the reservoir): RMS difference (m) over 0-2 s,
  the computed series interpolated to the measurement's times; target 0.05 m.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

EXPERIMENT = Path(__file__).resolve().parent.parent / "data" / "spheric_test2" / "experiment.dat.gz"
COLUMNS = ("t",) + tuple(f"P{k}" for k in range(1, 9)) + tuple(f"H{k}" for k in range(1, 5))
UNITS = {"P": "Pa", "H": "m"}
FIRST_IMPACT = (0.3, 0.8)      # s: the window in which the front first hits the box
RMS_WINDOW = (0.0, 2.0)        # s
ARRIVAL_PA = 2000.0            # Pa: the front's arrival at P1, well above the noise floor (50-90 Pa)
TARGETS = {"P1_peak_time_error_s": 0.02, "P1_peak_relative_error": 0.25,
           "H2_rms_m": 0.05, "H4_rms_m": 0.05}


def experiment() -> dict[str, np.ndarray]:
    """The measured series by column name: t (s), P1..P8 (Pa), H1..H4 (m)."""
    data = np.loadtxt(EXPERIMENT, skiprows=1)
    return {name: data[:, k] for k, name in enumerate(COLUMNS)}


def first_peak(t: np.ndarray, p: np.ndarray, window=FIRST_IMPACT) -> tuple[float, float]:
    """(time s, value) of the largest sample of ``p`` within ``window``."""
    inside = (t >= window[0]) & (t <= window[1])
    if not np.any(inside):
        raise ValueError(f"no sample within {window} s")
    k = np.flatnonzero(inside)[np.argmax(p[inside])]
    return float(t[k]), float(p[k])


def arrival(t: np.ndarray, p: np.ndarray, level: float = ARRIVAL_PA) -> float:
    """First time (s) ``p`` exceeds ``level`` (Pa): when the front reaches the transducer."""
    above = np.flatnonzero(p > level)
    return float(t[above[0]]) if above.size else float("nan")


def rms_difference(t: np.ndarray, h: np.ndarray, t_ref: np.ndarray, h_ref: np.ndarray, window=RMS_WINDOW) -> float:
    """RMS of (computed - measured) over the measurement's samples within ``window``; the computed
    series is interpolated linearly to those times (it must cover the window)."""
    inside = (t_ref >= window[0]) & (t_ref <= window[1])
    if t[0] > window[0] + 0.05 or t[-1] < window[1] - 0.05:
        raise ValueError(f"the computed series covers {t[0]:.3g}-{t[-1]:.3g} s, not the window {window} s")
    return float(np.sqrt(np.mean((np.interp(t_ref[inside], t, h) - h_ref[inside]) ** 2)))


def errors(series: dict[str, np.ndarray], measured: dict[str, np.ndarray] | None = None) -> dict[str, float]:
    """The VALIDATION.md errors of a run; ``series`` holds "time" (s), "P1", "H2", "H4" as the
    case's probes record them.  H2 and H4 are scored only when the run reaches 2 s."""
    m = experiment() if measured is None else measured
    t = series["time"]
    t_sim, p_sim = first_peak(t, series["P1"])
    t_exp, p_exp = first_peak(m["t"], m["P1"])
    out = {"P1_peak_time_s": t_sim, "P1_peak_Pa": p_sim,
           "P1_peak_time_error_s": t_sim - t_exp, "P1_peak_relative_error": p_sim / p_exp - 1.0,
           "P1_arrival_error_s": arrival(t, series["P1"]) - arrival(m["t"], m["P1"])}
    if t[-1] >= RMS_WINDOW[1] - 0.01:
        for gauge in ("H2", "H4"):
            out[f"{gauge}_rms_m"] = rms_difference(t, series[gauge], m["t"], m[gauge])
    return out


def met(errs: dict[str, float]) -> dict[str, bool]:
    """Which targets an ``errors`` result meets (absolute values against TARGETS)."""
    return {k: abs(errs[k]) <= limit for k, limit in TARGETS.items() if k in errs}
