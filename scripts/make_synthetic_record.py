"""Write the synthetic ground-acceleration records the cases and the record readers' tests ship with.

    python scripts/make_synthetic_record.py [FOLDER]     # default cases/records/

- ``synthetic_long_period.txt``: two columns, time (s) and acceleration (m/s^2), the record
  the record-driven roof-impact case runs;
- ``synthetic_knet.EW``, ``.NS``, ``.UD``: three components in K-NET ASCII (counts with a
  digitiser offset, scale factor 3920(gal)/6170270), the EW one the same motion as the table;
- ``synthetic_long_period.AT2``: the EW component as a PEER NGA .AT2 file (g).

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


COMPONENTS = {"EW": {}, "NS": {"seed": 2027, "pga": 1.6}, "UD": {"seed": 2028, "period": 0.2, "pga": 0.8}}
KNET_SCALE = (3920.0, 6170270.0)     # gal per count, as K-NET writes it
KNET_OFFSET = 1234                   # counts: the digitiser offset the reader removes with the mean
DIRECTIONS = {"EW": "E-W", "NS": "N-S", "UD": "U-D"}


def knet_text(a, component: str, rate: float = 100.0) -> str:
    """The acceleration ``a`` (m/s^2) as a K-NET ASCII file of ``component``."""
    counts = np.rint(a / 0.01 * KNET_SCALE[1] / KNET_SCALE[0]).astype(int) + KNET_OFFSET
    header = [("Origin Time", "2026/12/18 00:00:00"), ("Lat.", "35.000"), ("Long.", "139.000"),
              ("Depth. (km)", "30"), ("Mag.", "6.5"), ("Station Code", "SYN001"), ("Station Lat.", "35.100"),
              ("Station Long.", "139.100"), ("Station Height(m)", "10"), ("Record Time", "2026/12/18 00:00:10"),
              ("Sampling Freq(Hz)", f"{rate:g}Hz"), ("Duration Time(s)", f"{len(a) / rate:g}"),
              ("Dir.", DIRECTIONS[component]), ("Scale Factor", f"{KNET_SCALE[0]:.0f}(gal)/{KNET_SCALE[1]:.0f}"),
              ("Max. Acc. (gal)", f"{np.abs(a).max() / 0.01:.3f}"), ("Last Correction", "2026/12/18 00:00:00"),
              ("Memo.", "synthetic: scripts/make_synthetic_record.py")]
    lines = [f"{k:<18}{v}" for k, v in header]
    lines += [" ".join(f"{c:8d}" for c in counts[i:i + 8]) for i in range(0, len(counts), 8)]
    return "\n".join(lines) + "\n"


def at2_text(a, dt: float) -> str:
    """The acceleration ``a`` (m/s^2) as a PEER NGA .AT2 file (g, 5 values a line)."""
    g = a / 9.80665
    lines = ["PEER NGA STRONG MOTION DATABASE RECORD",
             "SYNTHETIC 2026/12/18, SYN001, EW (scripts/make_synthetic_record.py)",
             "ACCELERATION TIME SERIES IN UNITS OF G",
             f"NPTS= {len(g):6d}, DT= {dt:.4f} SEC"]
    lines += ["".join(f"{v:15.7E}" for v in g[i:i + 5]) for i in range(0, len(g), 5)]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    args = sys.argv[1:] if argv is None else argv
    folder = Path(args[0]) if args else ROOT / "cases" / "records"
    out = folder / "synthetic_long_period.txt"
    for component, options in COMPONENTS.items():
        tc, ac = synthetic_record(**options)
        (folder / f"synthetic_knet.{component}").write_text(knet_text(ac, component))
        if component == "EW":
            (folder / "synthetic_long_period.AT2").write_text(at2_text(ac, tc[1] - tc[0]))
    t, a = synthetic_record()
    header = ("synthetic long-period ground acceleration (scripts/make_synthetic_record.py): "
              "Kanai-Tajimi T_g = 1.0 s, zeta_g = 0.3, Saragoni-Hart envelope, PGA 2.0 m/s^2\n"
              "time (s)  acceleration (m/s^2)")
    np.savetxt(out, np.column_stack([t, a]), fmt="%.4f %.6e", header=header)
    print(folder)
    return 0


if __name__ == "__main__":
    sys.exit(main())
