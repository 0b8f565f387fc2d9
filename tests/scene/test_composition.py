"""The step is composed from the effects a case names; what is off costs nothing."""
from __future__ import annotations

import json

import h5py

from tests.conftest import run_case
from tests.scene.test_bad_input import VALID


def _two_cases(tmp_path):
    with_delta = VALID.replace("[effects.tait_eos]", "[effects.delta_sph]\ndelta = 0.1\n[effects.tait_eos]")
    assert with_delta != VALID
    a, b = tmp_path / "with_delta.toml", tmp_path / "without_delta.toml"
    a.write_text(with_delta.replace('name = "bad_input_probe"', 'name = "with_delta"'))
    b.write_text(VALID.replace('name = "bad_input_probe"', 'name = "without_delta"'))
    return a, b


def test_one_effect_more_one_entry_more(tmp_path):
    a, b = _two_cases(tmp_path)
    runs = {}
    for path in (a, b):
        out = tmp_path / path.stem
        proc = run_case(path, out, "--set", "time.max_steps=5", timeout=300)
        assert proc.returncode == 0, proc.stderr[-2000:]
        runs[path.stem] = json.loads((out / "summary.json").read_text())
    on, off = runs["with_delta"], runs["without_delta"]
    assert set(on["effects"]) - set(off["effects"]) == {"delta_sph"}
    assert set(off["effects"]) <= set(on["effects"])
    assert on["effect_calls"]["delta_sph"] == 5
    assert off["effect_calls"].get("delta_sph", 0) == 0 and "delta_sph" not in off["effect_wall_time_s"]
    for name in off["effects"]:
        assert off["effect_calls"][name] == on["effect_calls"][name] == 5
    # phase order: the density effects run before the equation of state, forces before the integrator
    order = on["effects"]
    assert order.index("continuity_density") < order.index("delta_sph") < order.index("tait_eos")
    assert order.index("pressure_gradient") < order.index("leapfrog")


def test_a_scene_without_grains_allocates_no_grains(tmp_path):
    from particle_code.program import Simulation

    path = tmp_path / "fluid_only.toml"
    path.write_text(VALID)
    sim = Simulation.from_file(path, ["time.max_steps=2"])
    assert sim.state.grains is None and sim.state.walls is None
    assert not any(e.name in ("linear_spring_dashpot", "dem_integrator") for e in sim.step.effects)
    # the fluid holds exactly the fields its effects declared (and the ones it starts with)
    declared = set(sim.step.fields()["fluid"])
    assert declared <= set(sim.state.fluid.arrays)
    assert "force" not in sim.state.fluid.arrays and "torque" not in sim.state.fluid.arrays


def test_outputs_open_in_h5py_and_meshio(tmp_path):
    import meshio.xdmf

    path = tmp_path / "outputs.toml"
    path.write_text(VALID.replace("end = 0.01", "end = 0.004\n[output]\nsnapshot_interval = 0.002"))
    out = tmp_path / "out"
    proc = run_case(path, out, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = json.loads((out / "summary.json").read_text())
    for key in ("case", "status", "effects", "effect_calls", "effect_wall_time_s", "steps", "t_end",
                "wall_time_s", "particles", "ranks", "version"):
        assert key in summary, key
    assert summary["status"] == "ok" and summary["t_end"] == 0.004
    assert summary["particles"]["fluid"] == 50
    assert summary["ranks"] == {"particle": 1, "fem": 0}
    with h5py.File(out / "timeseries.h5") as f:
        assert f["time"].attrs["unit"] == "s"
        assert f["p_bottom"].attrs["unit"] == "Pa"
        assert len(f["p_bottom"]) == len(f["time"]) == summary["steps"] + 1
    reader = meshio.xdmf.TimeSeriesReader(out / "fluid.xdmf")
    points, cells = reader.read_points_cells()
    assert points.shape == (50, 3) and reader.num_steps == 3  # t = 0, 0.002, 0.004
    times = [reader.read_data(k)[0] for k in range(reader.num_steps)]
    assert times[0] == 0.0 and abs(times[-1] - 0.004) < 1e-12
    t, data, _ = reader.read_data(reader.num_steps - 1)
    assert data["position"].shape == (50, 3) and data["pressure"].shape == (50,)
