"""Impacts of liquid on a wall region, read off a wall-pressure map (Pa per vertex and sample).

An impact is an interval in which the largest vertex pressure exceeds ``threshold`` (Pa);
intervals closer than ``min_gap`` (s) are one impact (a slam rings for a few samples).
For each impact:

- ``start_s``, ``end_s``; ``peak_pressure_Pa`` (largest vertex pressure), ``peak_time_s`` and
  ``peak_at_m`` (where);
- ``impulse_Pa_s``: the pressure impulse, max over the vertices of int p dt over the impact's
  wet spell (from the last dry sample before it to the first after it, at most half way to the
  next impact; trapezoidal, p clipped at 0: a vertex sees no suction from a liquid that has left);
- ``area_m2``: the impacted area, max over the impact of the tributary areas of the vertices
  whose pressure exceeds the threshold;
- ``force_impulse_N_s``: int (sum_v p_v A_v) dt over the impact, the region's total.

``first_contact_s``: the first sample at which any vertex carries a positive pressure.
"""
from __future__ import annotations

import numpy as np


def _intervals(active: np.ndarray, t: np.ndarray, min_gap: float) -> list[tuple[int, int]]:
    """Index ranges [i0, i1] of the runs of ``active``, merging runs less than ``min_gap`` apart."""
    idx = np.flatnonzero(active)
    if idx.size == 0:
        return []
    runs = [[idx[0], idx[0]]]
    for i in idx[1:]:
        if t[i] - t[runs[-1][1]] <= min_gap:
            runs[-1][1] = i
        else:
            runs.append([i, i])
    return [(a, b) for a, b in runs]


def find_impacts(t: np.ndarray, pressure: np.ndarray, area: np.ndarray, position: np.ndarray,
                 threshold: float, min_gap: float) -> dict:
    """Impacts in a map ``pressure`` (n_samples, n_vertices) Pa sampled at ``t`` (s), vertex
    tributary ``area`` (m^2) and ``position`` (m); see the module doc."""
    t = np.asarray(t, float)
    p = np.asarray(pressure, float)
    peak_now = p.max(axis=1) if p.size else np.zeros(len(t))
    contact = np.flatnonzero(peak_now > 0.0)
    impacts = []
    cores = _intervals(peak_now > threshold, t, min_gap)
    for n, (i0, i1) in enumerate(cores):
        # the impulse window: the whole wet spell around the core (rise and decay below the
        # threshold included), but not past half way to a neighbouring impact's core
        lo = (cores[n - 1][1] + i0) // 2 + 1 if n > 0 else 0
        hi = (i1 + cores[n + 1][0]) // 2 if n + 1 < len(cores) else len(t) - 1
        a, b = i0, i1
        while a > lo and peak_now[a - 1] > 0.0:
            a -= 1
        while b < hi and peak_now[b + 1] > 0.0:
            b += 1
        a, b = max(a - 1, 0), min(b + 1, len(t) - 1)  # the dry samples that bracket it
        window = np.clip(p[a:b + 1], 0.0, None)
        tw = t[a:b + 1]
        impulse = np.trapezoid(window, tw, axis=0) if len(tw) > 1 else np.zeros(p.shape[1])
        k_t, k_v = np.unravel_index(int(np.argmax(p[i0:i1 + 1])), p[i0:i1 + 1].shape)
        wet = (p[i0:i1 + 1] > threshold) @ area
        impacts.append({
            "start_s": float(t[i0]), "end_s": float(t[i1]),
            "peak_pressure_Pa": float(p[i0 + k_t, k_v]), "peak_time_s": float(t[i0 + k_t]),
            "peak_at_m": [float(x) for x in position[k_v]],
            "impulse_Pa_s": float(impulse.max()),
            "area_m2": float(wet.max()),
            "force_impulse_N_s": float(np.trapezoid(window @ area, tw)) if len(tw) > 1 else 0.0,
        })
    return {
        "threshold_Pa": float(threshold), "min_gap_s": float(min_gap),
        "first_contact_s": float(t[contact[0]]) if contact.size else None,
        "impact_count": len(impacts),
        "peak_pressure_Pa": max((i["peak_pressure_Pa"] for i in impacts), default=0.0),
        "max_impulse_Pa_s": max((i["impulse_Pa_s"] for i in impacts), default=0.0),
        "impacts": impacts,
    }
