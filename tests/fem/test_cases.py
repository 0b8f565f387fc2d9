"""Every cases/fem_*.toml runs a few steps through `python -m fem_code` and writes the run contract."""
from pathlib import Path

import h5py
import json
import pytest

from fem_code.__main__ import main

CASES = sorted((Path(__file__).parents[2] / "cases").glob("fem_*.toml"))


@pytest.mark.parametrize("path", CASES, ids=[p.stem for p in CASES])
def test_case_runs(path, tmp_path):
    over = (["time.max_steps=3", "structure.mesh.circumferential=8"] if "tank" in path.stem
            else ["time.max_steps=3"])
    assert main([str(path), "--out", str(tmp_path)] + [x for o in over for x in ("--set", o)]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "ok", summary
    with h5py.File(tmp_path / "timeseries.h5") as f:
        assert f["time"].attrs["unit"] == "s" and f["reaction"].attrs["unit"] == "N"
        assert len(f["time"]) == len(f["reaction"])
    assert list((tmp_path / "structure").glob("*.vtu"))
