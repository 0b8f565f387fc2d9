"""What every hard case asserts, read from the run's own output as a user would open it.

A hard case runs through ``scripts/run``'s entry point (``tests.conftest.run_case``) into a
folder; ``HardRun`` holds its ``summary.json`` and every ``timeseries.h5`` dataset.  The
checks (each raises AssertionError naming the value and the bound):

- ``finite``: the run ended ok and no particle had a non-finite position, velocity or
  density at any sample (the run's watch), and no recorded dataset holds NaN or Inf;
- ``inside``: no fluid particle or grain outside the walls at any sample, counted by the
  run's watch against the wall surface (``particle_code.watch``); a case whose walls the
  watch cannot check is a defect of the test, not a pass;
- ``inside_box``: every snapshot's particles of a set within a box, for a case whose walls the
  watch cannot check (a periodic channel between particle-wall blocks); at the snapshots only;
- ``density_bounded``: rho / rho0 over the fluid stayed in [lo, hi] at every sample;
- ``bounded``: a probe's largest magnitude stays below a bound (pressure, speed);
- ``energy_not_growing``: the energy never exceeds its initial value plus the work put in
  by more than ``rel`` of the energy scale (the largest of the initial energy's magnitude
  and the energy exchanged);
- ``energies_not_growing``: the same for the sum of several energy probes (a fluid's
  ``energy_budget`` and the ``granular_energy`` of the solids in it, which exchange work);
- ``repeatable``: two runs with the same ranks wrote the same time series, bit for bit.

``bounds(run)`` is the line of measured bounds each test prints for the closing note.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tests.conftest import run_case


@dataclass
class HardRun:
    folder: Path
    summary: dict
    series: dict          # dataset name in timeseries.h5 -> array (time first)
    stdout: str = ""

    @property
    def watch(self) -> dict:
        return self.summary["particle"]["watch"]


def run(case: Path, out: Path, *sets: str, timeout: float = 900, options=()) -> HardRun:
    """Run ``case`` with the ``--set`` overrides ``sets`` into ``out``; it must end ok (exit 0)."""
    args = [a for s in ("output.plots=false",) + sets for a in ("--set", s)]
    proc = run_case(case, out, *args, *options, timeout=timeout)
    summary_file = out / "summary.json"
    summary = json.loads(summary_file.read_text()) if summary_file.exists() else {}
    assert proc.returncode == 0 and summary.get("status") == "ok", (
        f"{case.name} {' '.join(sets)}: exit {proc.returncode}, status {summary.get('status')}\n"
        f"{proc.stdout[-2000:]}\n{proc.stderr[-3000:]}")
    return HardRun(out, summary, read_series(out / "timeseries.h5"), proc.stdout)


def read_series(path: Path) -> dict:
    import h5py

    out = {}
    with h5py.File(path) as f:
        f.visititems(lambda name, obj: out.__setitem__(name, obj[()]) if isinstance(obj, h5py.Dataset) else None)
    return out


def finite(run: HardRun) -> None:
    assert run.watch["non_finite_max"] == 0, f"{run.watch['non_finite_max']} particles with non-finite values"
    bad = [name for name, a in run.series.items() if a.dtype.kind == "f" and not np.isfinite(a).all()]
    assert not bad, f"non-finite values recorded in {bad}"


def inside(run: HardRun) -> None:
    walls = run.watch["outside_walls"]
    assert isinstance(walls, dict), f"the run's watch could not check the walls: {walls}"
    assert all(n == 0 for n in walls["max"].values()), f"outside {walls['against']}: {walls['max']}"


def inside_box(run: HardRun, lo, hi, kind: str = "fluid") -> None:
    """Every snapshot (particles.h5) of the ``kind`` particles has them within [lo, hi] (m, per axis;
    +-inf leaves an axis free)."""
    import h5py

    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    with h5py.File(run.folder / "particles.h5") as f:
        steps = sorted(k for k in f[kind] if k.isdigit())
        for step in steps:
            x = f[kind][step]["position"][()][:, :len(lo)]
            out = np.count_nonzero(((x < lo) | (x > hi)).any(axis=1))
            assert out == 0, f"{out} {kind} particles outside {lo.tolist()} .. {hi.tolist()} at step {int(step)}"
    assert steps, f"no {kind} snapshot in {run.folder / 'particles.h5'}"


def density_bounded(run: HardRun, lo: float, hi: float) -> None:
    r = run.watch["density_ratio"]
    assert lo <= r["min"] and r["max"] <= hi, (
        f"rho/rho0 in [{r['min']:.4f} (t = {r['time_of_min_s']:.4g} s), {r['max']:.4f} (t = "
        f"{r['time_of_max_s']:.4g} s)], bound [{lo}, {hi}]")


def peak(run: HardRun, name: str) -> float:
    """Largest magnitude of a probe over the run (a vector probe: of its norm)."""
    a = np.asarray(run.series[name], float)
    return float(np.abs(a).max() if a.ndim == 1 else np.linalg.norm(a.reshape(len(a), -1), axis=1).max())


def bounded(run: HardRun, name: str, bound: float) -> None:
    assert peak(run, name) <= bound, f"{name}: largest magnitude {peak(run, name):.4g} above {bound:.4g}"


def energy_history(run: HardRun, probe: str = "energy", inputs=()) -> tuple[np.ndarray, np.ndarray, float]:
    """(energy (J), work put in (J), scale (J)) over the samples of a ``granular_energy`` probe
    (kinetic + potential + elastic; dissipation is a loss, not booked as energy) or an
    ``energy_budget`` probe (its total: kinetic + potential + internal), ``inputs`` naming the
    budget's works that are put in from outside (base excitation, a driven wall)."""
    if probe in run.series:                                    # granular_energy: one (n, 5) array
        e = run.series[probe]
        energy = e[:, 0] + e[:, 1] + e[:, 2]
        put_in = np.zeros(len(e))
    else:
        energy = run.series[f"{probe}/total"]
        put_in = sum((run.series[f"{probe}/{w}"] for w in inputs), np.zeros(len(energy)))
    exchanged = max(np.ptp(energy), np.abs(put_in).max())
    return energy, put_in, max(abs(energy[0]), exchanged)


def energy_growth(run: HardRun, probe: str = "energy", inputs=()) -> float:
    """Largest excess of the energy over its initial value plus the work put in, over the scale."""
    energy, put_in, scale = energy_history(run, probe, inputs)
    return float((energy - energy[0] - put_in).max() / scale)


def energy_not_growing(run: HardRun, rel: float, probe: str = "energy", inputs=()) -> None:
    growth = energy_growth(run, probe, inputs)
    assert growth <= rel, f"energy grew by {growth:.3g} of its scale beyond the work put in (bound {rel:g})"


def energies_growth(run: HardRun, probes) -> float:
    """``energy_growth`` of the sum of the energies of several probes (none with inputs): the
    largest excess of the summed energy over its initial value, over the sum's scale."""
    energy = sum(energy_history(run, p)[0] for p in probes)
    scale = max(abs(energy[0]), np.ptp(energy))
    return float((energy - energy[0]).max() / scale)


def energies_not_growing(run: HardRun, rel: float, probes) -> None:
    growth = energies_growth(run, probes)
    assert growth <= rel, f"the energy of {' + '.join(probes)} grew by {growth:.3g} of its scale (bound {rel:g})"


def repeatable(one: HardRun, two: HardRun) -> None:
    assert one.series.keys() == two.series.keys()
    differ = [n for n in one.series if not np.array_equal(one.series[n], two.series[n], equal_nan=True)]
    assert not differ, f"two identical runs differ in {differ}"


def bounds(run: HardRun, **extra) -> str:
    """The measured bounds of a run, one line: steps, non-finite, outside, density range, extras."""
    s, w = run.summary, run.watch
    parts = [f"{s['steps']} steps to t = {s['t_end']:g} s in {s['wall_time_s']:.1f} s",
             f"particles {s.get('particles')}", f"non-finite {w['non_finite_max']}"]
    if isinstance(w["outside_walls"], dict):
        parts.append(f"outside {w['outside_walls']['max']}")
    if "density_ratio" in w:
        parts.append(f"rho/rho0 [{w['density_ratio']['min']:.4f}, {w['density_ratio']['max']:.4f}]")
    parts += [f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in extra.items()]
    return "; ".join(parts)
