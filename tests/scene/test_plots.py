"""scene.plots: one PNG per (HDF5 group, unit) of a run's timeseries.h5; maps and empty series left out."""
from __future__ import annotations

import h5py
import matplotlib.image
import numpy as np

from scene.plots import MAX_AXES, main, plot_timeseries, quantity_groups


def _dataset(g, name, data, unit):
    d = g.create_dataset(name, data=data)
    d.attrs["unit"] = unit
    return d


def _timeseries(path):
    """Root series in Pa and m, a structure group with its own time, an energy group on the root time."""
    t = np.linspace(0.0, 1.0, 50)
    ts = np.linspace(0.0, 1.0, 20)
    with h5py.File(path, "w") as f:
        _dataset(f, "time", t, "s")
        _dataset(f, "p_roof", np.sin(t), "Pa")
        _dataset(f, "p_wall", np.cos(t), "Pa")
        _dataset(f, "pressure_map", np.ones((50, 10)), "Pa")     # a map: too many columns to plot
        _dataset(f, "empty", np.zeros(0), "Pa")
        _dataset(f, "eta_east", 0.8 + 0.01 * t, "m")
        s = f.create_group("structure")
        _dataset(s, "time", ts, "s")
        _dataset(s, "reaction", np.column_stack([ts, 2 * ts, 3 * ts]), "N")
        _dataset(s, "roof_displacement", 1e-6 * np.column_stack([ts, ts, ts]), "m")
        e = f.create_group("energy")
        for i in range(MAX_AXES + 1):
            _dataset(e, f"term_{i}", i * t, "J")


def _valid_png(path):
    image = matplotlib.image.imread(path)
    assert image.ndim == 3 and image.shape[0] > 0 and image.shape[1] > 0, path


def test_one_png_per_group_and_unit(tmp_path):
    h5 = tmp_path / "timeseries.h5"
    _timeseries(h5)
    written = plot_timeseries(h5, tmp_path / "plots")
    expected = {"plot_root_Pa.png", "plot_root_m.png", "plot_structure_N.png", "plot_structure_m.png",
                "plot_energy_J.png", "plot_energy_J_2.png"}
    assert {p.name for p in written} == expected
    assert {p.name for p in (tmp_path / "plots").iterdir()} == expected
    for path in written:
        _valid_png(path)
    groups = quantity_groups(h5)
    assert groups["plot_root_Pa"] == ["p_roof", "p_wall"]      # neither the 10-column map nor the empty one
    assert not any("pressure_map" in p for paths in groups.values() for p in paths)
    assert len(groups["plot_energy_J"]) == MAX_AXES + 1         # one figure's worth, the rest in _2


def test_explicit_groups_skip_missing(tmp_path):
    h5 = tmp_path / "timeseries.h5"
    _timeseries(h5)
    written = plot_timeseries(h5, tmp_path, groups={
        "roof": ["p_roof", "/structure/roof_displacement", "no_such_series"],
        "nothing": ["pressure_map", "empty", "missing/too"]})
    assert [p.name for p in written] == ["roof.png"]
    _valid_png(written[0])


def test_command_line(tmp_path, capsys):
    _timeseries(tmp_path / "timeseries.h5")
    assert main([str(tmp_path)]) == 0
    printed = capsys.readouterr().out.split()
    assert len(printed) == 6 and all(p.startswith(str(tmp_path / "plots")) for p in printed)
    assert main([str(tmp_path / "nowhere")]) == 2
