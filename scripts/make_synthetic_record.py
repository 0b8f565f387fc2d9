"""Write the synthetic ground-acceleration record the record-driven roof-impact case ships with.

    python scripts/make_synthetic_record.py [OUT]     # default cases/records/synthetic_long_period.txt

Not a real earthquake: white noise (seed 2026) through a Kanai-Tajimi ground filter
(Kanai 1957, Tajimi 1960) tuned to a long-period site, omega_g = 2 pi / 1.0 s, zeta_g = 0.3, so that
it drives the first sloshing mode of the laboratory tank (T1 = 1.05 s); a Saragoni-Hart envelope
(t/t_peak)^2 exp(2 (1 - t/t_peak)), t_peak = 3 s; 12 s at 100 Hz; scaled to a peak ground
acceleration of 2.0 m/s^2.  Two columns: time (s), acceleration (m/s^2).  A real record (K-NET,
PEER NGA, a two-column file) is used the same way: [effects.base_excitation] kind = "record".
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy import signal

ROOT = Path(__file__).resolve().parents[1]


def synthetic_record(duration=12.0, rate=100.0, period=1.0, zeta=0.3, t_peak=3.0, pga=2.0, seed=2026):
    t = np.arange(0.0, duration, 1.0 / rate)
    noise = np.random.default_rng(seed).standard_normal(len(t))
    w = 2 * np.pi / period
    # Kanai-Tajimi: H(s) = (2 zeta w s + w^2) / (s^2 + 2 zeta w s + w^2), absolute ground acceleration
    _, a, _ = signal.lsim(signal.lti([2 * zeta * w, w * w], [1.0, 2 * zeta * w, w * w]), noise, t)
    a *= (t / t_peak) ** 2 * np.exp(2 * (1 - t / t_peak))
    a -= np.linspace(a[0], a[-1], len(a))  # both ends at rest
    return t, a * pga / np.abs(a).max()


def main(argv=None) -> int:
    args = sys.argv[1:] if argv is None else argv
    out = Path(args[0]) if args else ROOT / "cases" / "records" / "synthetic_long_period.txt"
    t, a = synthetic_record()
    header = ("synthetic long-period ground acceleration (scripts/make_synthetic_record.py): "
              "Kanai-Tajimi T_g = 1.0 s, zeta_g = 0.3, Saragoni-Hart envelope, PGA 2.0 m/s^2\n"
              "time (s)  acceleration (m/s^2)")
    np.savetxt(out, np.column_stack([t, a]), fmt="%.4f %.6e", header=header)
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
