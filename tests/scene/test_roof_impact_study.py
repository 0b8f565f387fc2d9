"""scripts/roof_impact_study.py without simulations: the queues, the resume logic, the table and plots."""
from __future__ import annotations

import csv
import importlib.util
import json
import sys

import matplotlib.image
import pytest

from scene.case import load_case
from tests.conftest import ROOT


@pytest.fixture(scope="module")
def study():
    path = ROOT / "scripts" / "roof_impact_study.py"
    spec = importlib.util.spec_from_file_location("roof_impact_study", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module   # dataclasses look their module up while the class is made
    spec.loader.exec_module(module)
    yield module
    del sys.modules[spec.name]


def _sets(command):
    return [command[i + 1] for i, word in enumerate(command) if word == "--set"]


def test_queues(study):
    quick, full = study.sweep(quick=True), study.sweep(quick=False)
    assert len(quick) == 4 and len(full) == 10
    for runs in (quick, full):
        names = [r.name for r in runs]
        assert len(set(names)) == len(names)
        for r in runs:
            assert ("structure.response=rigid" in r.overrides()) == (r.tank == "rigid")
    assert not {r.name for r in quick} & {r.name for r in full}   # quick runs never pass for full ones
    assert all("time.end=2.5" in r.overrides() for r in quick)
    assert not any(s.startswith("time.end") for r in full for s in r.overrides())
    assert full[0].name == "fill0.80_a100gal_dp0.050_flexible"
    assert sum(r.tank == "rigid" for r in full) == 4                 # each amplitude + the fine spacing
    assert {r.fill_m for r in full} == {0.7, 0.75, 0.8}
    assert {r.amplitude_gal for r in full if r.tank == "rigid"} == {50, 100, 150}
    assert {(r.spacing_m, r.tank) for r in full if r.spacing_m == 0.035} == {(0.035, "flexible"), (0.035, "rigid")}


def test_overrides_are_accepted_by_the_case(study):
    for r in study.sweep(quick=True) + study.sweep(quick=False):
        case = load_case(study.CASE, r.overrides())
        assert case["fluid"]["regions"][0]["height"] == r.fill_m
        assert case["effects"]["base_excitation"]["amplitude"][0] == pytest.approx(r.amplitude_gal * 9.81e-3)
        assert case["fluid"]["spacing"] == r.spacing_m
        assert case["structure"]["response"] == ("rigid" if r.tank == "rigid" else "elastic")


def test_resume_logic(study, tmp_path):
    done, partial, fresh = (study.Run(amplitude_gal=a) for a in (50, 100, 150))
    rigid = study.Run(tank="rigid")
    runs = [done, partial, fresh, rigid]
    folders = {r.name: tmp_path / "runs" / r.name for r in runs}
    for folder in folders.values():
        folder.mkdir(parents=True)
    (folders[done.name] / "summary.json").write_text(json.dumps({"status": "ok"}))
    checkpoint = folders[partial.name] / "checkpoint"
    checkpoint.mkdir()
    (checkpoint / "particle.h5").write_bytes(b"")
    (checkpoint / "fem.npz").write_bytes(b"")
    recorded = partial.overrides() + ["time.end=3.0"]    # what it was started with wins on resume
    (folders[partial.name] / "study_run.json").write_text(json.dumps({"overrides": recorded}))
    (folders[rigid.name] / "checkpoint").mkdir()
    (folders[rigid.name] / "checkpoint" / "fem.npz").write_bytes(b"")   # no particle.h5: nothing to resume

    queue = {r.name: (status, command) for r, status, command in study.plan(runs, tmp_path, timeout=600)}
    assert queue[done.name] == ("done", None)
    status, command = queue[partial.name]
    assert status == "partial"
    assert command[command.index("--restart") + 1] == str(folders[partial.name])
    assert command[command.index("--out") + 1] == str(folders[partial.name])
    assert _sets(command) == recorded
    assert command[command.index("--timeout") + 1] == "600"
    for run in (fresh, rigid):
        status, command = queue[run.name]
        assert status == "pending" and "--restart" not in command
        assert _sets(command) == run.overrides()
        assert command[:2] == [str(study.RUN), str(study.CASE)]

    assert [study.row(r, folders[r.name])["status"] for r in runs] == ["ok", "partial", "pending", "pending"]
    assert study.row(fresh, folders[fresh.name], failed=True)["status"] == "failed"


def _summary(peak_pa, impulse, wall_s, particles, dof=None):
    s = {"status": "ok", "t_end": 6.0, "wall_time_s": wall_s, "particles": {"fluid": particles},
         "impacts": {"first_contact_s": 1.8, "impact_count": 3, "peak_pressure_Pa": peak_pa,
                     "max_impulse_Pa_s": impulse, "impacts": [{"start_s": 1.9}]},
         "design": {"max_wave_height_m": 0.21, "max_base_shear_N": 1500.0, "max_overturning_moment_N_m": 900.0,
                    "max_von_mises_Pa": 4.2e7, "max_roof_force_N": 300.0},
         "particle": {"coupling": {"steps": 12000, "first_step": 2000, "dt": 5e-4}}}
    if dof is not None:
        s["fem"] = {"structure": {"dof": dof}}
    return s


def test_table_and_plots(study, tmp_path):
    flexible, rigid, failed = study.Run(), study.Run(tank="rigid"), study.Run(amplitude_gal=150)
    summaries = {flexible: _summary(5200.0, 31.0, 1000.0, 5024, dof=37470),
                 rigid: _summary(6100.0, 35.0, 400.0, 5024),
                 failed: {"status": "failed", "error": "interface energy grows"}}
    for run, summary in summaries.items():
        folder = tmp_path / "runs" / run.name
        folder.mkdir(parents=True)
        (folder / "summary.json").write_text(json.dumps(summary))
    del summaries[rigid]["design"]["max_von_mises_Pa"]                   # missing keys come out empty
    (tmp_path / "runs" / rigid.name / "summary.json").write_text(json.dumps(summaries[rigid]))
    rows = [study.row(r, tmp_path / "runs" / r.name) for r in summaries]

    table = study.write_table(rows, tmp_path)
    with open(tmp_path / "study.csv", newline="") as fh:
        read = list(csv.DictReader(fh))
    assert list(read[0].keys()) == study.COLUMNS
    by_name = {r["name"]: r for r in read}
    f, g, x = by_name[flexible.name], by_name[rigid.name], by_name[failed.name]
    assert (f["tank"], f["status"], f["fill_m"], f["amplitude_gal"], f["spacing_m"]) == (
        "flexible", "ok", "0.8", "100", "0.05")
    assert float(f["peak_roof_pressure_kPa"]) == pytest.approx(5.2)
    assert float(f["max_impulse_Pa_s"]) == 31.0
    assert float(f["max_wall_stress_MPa"]) == pytest.approx(42.0)
    assert (f["first_impact_s"], f["impacts"], f["particles"], f["dof"]) == ("1.9", "3", "5024", "37470")
    assert float(f["wall_s_per_sim_s"]) == pytest.approx(1000.0 / 5.0)   # last leg: steps 2000..12000 of 0.5 ms
    assert (g["tank"], g["dof"], g["max_wall_stress_MPa"]) == ("rigid", "", "")
    assert float(g["peak_roof_pressure_kPa"]) == pytest.approx(6.1)
    assert x["status"] == "failed" and x["peak_roof_pressure_kPa"] == "" and x["amplitude_gal"] == "150"

    header = "| " + " | ".join(study.COLUMNS) + " |"
    assert table.splitlines()[0] == header and (tmp_path / "study.md").read_text() == table
    line = next(ln for ln in table.splitlines() if ln.startswith(f"| {flexible.name} |"))
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert dict(zip(study.COLUMNS, cells))["peak_roof_pressure_kPa"] == "5.2"
    assert len(table.splitlines()) == 2 + len(rows)

    written = study.plot_study(rows, tmp_path)
    assert {p.name for p in written} == {"peak_pressure_vs_amplitude.png", "impulse_vs_fill.png",
                                         "flexible_vs_rigid.png", "cost.png"}
    for path in written:
        assert matplotlib.image.imread(path).shape[0] > 0
    assert study.plot_study([study.row(failed, tmp_path / "runs" / failed.name)], tmp_path / "none") == []


def test_queue_records_settings_and_logs(study, tmp_path, monkeypatch):
    """run_queue against a stand-in for scripts/run: ok when it writes an ok summary, failed on exit 2."""
    fake = tmp_path / "fake_run"
    fake.write_text(f"#!{sys.executable}\n"
                    "import json, pathlib, sys\n"
                    "out = pathlib.Path(sys.argv[sys.argv.index('--out') + 1])\n"
                    "if 'structure.response=rigid' in sys.argv: sys.exit(2)\n"
                    "(out / 'summary.json').write_text(json.dumps({'status': 'ok'}))\n")
    fake.chmod(0o755)
    monkeypatch.setattr(study, "RUN", fake)
    runs = [study.Run(), study.Run(tank="rigid")]
    results = study.run_queue(study.plan(runs, tmp_path), tmp_path)
    assert results == {runs[0].name: "ok", runs[1].name: "failed"}
    for run in runs:
        folder = tmp_path / "runs" / run.name
        assert json.loads((folder / "study_run.json").read_text())["overrides"] == run.overrides()
        assert str(fake) in (folder / "run.log").read_text()
    assert [status for _, status, _ in study.plan(runs, tmp_path)] == ["done", "pending"]
