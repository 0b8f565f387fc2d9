"""The accuracy/cost study (scripts/accuracy_cost.py) on its cheap cases, and its cache.

Default run: the DEM impact and Hertz cases and the FEM cantilever frequency (14 runs, a few
seconds), through the script's ``main`` as a user runs it:

- every run ends ok and is a row of the CSV with error, wall time, size, steps, peak memory;
- the linear spring-dashpot restitution converges at first order in the time step (leapfrog
  with a velocity-dependent dashpot force: measured 0.99 on a wall, 1.04 sphere on sphere, over
  t_c/20 .. t_c/160), within 0.85 .. 1.15; its error halves from each rung to the next within
  30 % (measured ratios 1.93-2.13);
- P2 tetrahedra meet the 2 % frequency target already at 6 elements along (measured 0.58 %),
  P1 do not at 24 (5.4 %: shear locking of linear tetrahedra in bending) -- the table says so;
- the Markdown holds the three tables (runs, convergence orders, cheapest setting per level) and
  a PNG is written per case;
- a rerun computes nothing (every result read back from the cache, files untouched) and gives the
  same CSV.

``-m slow``: the whole quick study (SPH, DEM, FEM, coupled) runs; every run ends ok but the known
failures (``KNOWN_FAILURES``, each with its diagnosis), which still fail.
"""
from __future__ import annotations

import csv

import numpy as np
import pytest

from scripts import accuracy_cost as study


def rows_of(folder):
    with open(folder / "accuracy_cost.csv") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def cheap(tmp_path_factory):
    out = tmp_path_factory.mktemp("accuracy_cost")
    code = study.main(["--quick", "--cases", "dem_restitution", "dem_hertz", "fem_frequency", "--out", str(out)])
    return out, code


def test_every_run_is_a_row_with_its_cost(cheap):
    out, code = cheap
    rows = rows_of(out)
    assert code == 0 and len(rows) == 8 + 4 + 6
    for r in rows:
        assert r["status"] == "ok"
        for key in ("error", "wall_s", "size", "steps", "peak_rss_mb"):
            assert np.isfinite(float(r[key])) and float(r[key]) >= 0, (r["case"], key)


def test_restitution_converges_at_first_order(cheap):
    rows = rows_of(cheap[0])
    for method in ("sphere on a wall", "sphere on sphere"):
        sel = sorted((r for r in rows if r["case"] == "dem_restitution" and r["method"] == method),
                     key=lambda r: -float(r["h"]))
        order, _, _ = study.convergence_order([{"h": float(r["h"]), "error": float(r["error"]), "status": "ok"}
                                               for r in sel])
        errors = np.array([float(r["error"]) for r in sel])
        print(method, f"order {order:.3f}", "error ratios", errors[:-1] / errors[1:])
        assert 0.85 < order < 1.15
        assert np.all(np.abs(errors[:-1] / errors[1:] / 2 - 1) < 0.3)


def test_element_order_shows_in_the_frequency_errors(cheap):
    rows = [r for r in rows_of(cheap[0]) if r["case"] == "fem_frequency"]
    p2 = {r["resolution"]: float(r["error"]) for r in rows if r["method"] == "P2 tetrahedra"}
    p1 = {r["resolution"]: float(r["error"]) for r in rows if r["method"] == "P1 tetrahedra"}
    assert p2["n=6"] < 0.02 and p1["n=24"] > 0.02
    md = (cheap[0] / "accuracy_cost.md").read_text()
    assert "| fem_frequency | P1 tetrahedra |" in md
    one_percent = next(ln for ln in md.splitlines() if ln.startswith("| Cantilever, first natural frequency |"))
    assert one_percent.split(" | ")[2].startswith("P2 tetrahedra")   # only P2 reaches 1 % (which rung: timing)


def test_tables_and_plots_are_written(cheap):
    out = cheap[0]
    md = (out / "accuracy_cost.md").read_text()
    for heading in ("| case | method | resolution |", "Observed convergence order", "How to choose a resolution"):
        assert heading in md
    for case in ("dem_restitution", "dem_hertz", "fem_frequency"):
        assert (out / f"{case}.png").stat().st_size > 10_000


def test_rerun_reads_every_result_from_the_cache(cheap):
    out = cheap[0]
    before = {p: p.stat().st_mtime_ns for p in (out / "runs").glob("*.json")}
    first = rows_of(out)
    assert study.main(["--quick", "--cases", "dem_restitution", "dem_hertz", "fem_frequency", "--out", str(out)]) == 0
    assert {p: p.stat().st_mtime_ns for p in (out / "runs").glob("*.json")} == before
    assert rows_of(out) == first


# Runs that fail, each with its diagnosis; the slow test asserts they still fail (and nothing else does),
# so that a fix shows up.  None in the quick study.  (The full study's failures are rows of its table: the
# staggered coupling at 4 x the panel's coupling step, lam = 0.065 past its limit, is stopped by the energy
# guard at dp = 0.02 and 0.016 m, not at the quick dp = 0.04 m; the roof tank's implicit run at 2 dt_c
# stalls at t = 1.51 s.  The implicit coupling on the coarse tank, dp = 0.05 m, did not converge at coupling
# step 7 until the repeated passes took the first pass's wall sheets: particle_code.pass_record.)
KNOWN_FAILURES = set()


@pytest.mark.slow
def test_quick_study_runs_every_case(tmp_path):
    study.main(["--quick", "--out", str(tmp_path)])
    rows = rows_of(tmp_path)
    assert {r["case"] for r in rows} == set(study.studies())
    failed = {(r["case"], r["method"], r["resolution"]) for r in rows if r["status"] != "ok"}
    assert failed == KNOWN_FAILURES
