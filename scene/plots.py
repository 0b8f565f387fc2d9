"""Plots of a run's time series: one PNG per quantity group of its ``timeseries.h5``.

    python -m scene.plots RESULTS_DIR      # writes RESULTS_DIR/plots/*.png and prints their paths

    from scene.plots import plot_timeseries
    plot_timeseries("results/x/timeseries.h5", "results/x/plots")

A quantity group is the HDF5 group a dataset sits in and its ``unit`` attribute:
the root's pressures (Pa) go to ``plot_root_Pa.png``, the structure's forces (N)
to ``plot_structure_N.png``, an energy budget (J) to ``plot_energy_J.png``.
Each dataset gets its own axes (stacked, shared time axis, at most
``MAX_AXES`` per file, the rest in ``..._2.png`` and on); a vector dataset
(n_samples, k) is drawn as one line per component.  A dataset is plotted
against the ``time`` of its own group, or of the nearest enclosing group that
has one (the root's).  Datasets with more than ``MAX_COLUMNS`` columns (maps,
e.g. a pressure per interface vertex), empty ones and ones without a time are
left out.
"""
from __future__ import annotations

import re
import sys
from pathlib import Path

import h5py

MAX_COLUMNS = 6        # wider datasets are maps, not a handful of curves
MAX_AXES = 8           # per figure; more stacked axes become unreadable


def unit_slug(unit: str) -> str:
    """A file-name form of a unit: ``N m`` -> ``N_m``, ``m/s`` -> ``m_s``; no unit -> ``1``."""
    return re.sub(r"[^A-Za-z0-9]+", "_", unit).strip("_") or "1"


def _text(value) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def _time_path(f: h5py.File, dataset: str) -> str | None:
    """The ``time`` dataset a dataset is sampled at: its group's, else the nearest enclosing one's."""
    parts = dataset.split("/")[:-1]
    while True:
        candidate = "/".join(parts + ["time"])
        if isinstance(f.get(candidate), h5py.Dataset):
            return candidate
        if not parts:
            return None
        parts.pop()


def _plottable(f: h5py.File, path: str) -> bool:
    d = f.get(path)
    if not isinstance(d, h5py.Dataset) or path.split("/")[-1] == "time" or d.size == 0:
        return False
    if d.dtype.kind not in "fiu" or d.ndim not in (1, 2) or (d.ndim == 2 and d.shape[1] > MAX_COLUMNS):
        return False
    return _time_path(f, path) is not None


def quantity_groups(path_h5: str | Path) -> dict[str, list[str]]:
    """{file stem: [dataset paths]} of the automatic grouping, by (HDF5 group, unit), in name order."""
    groups: dict[str, list[str]] = {}
    with h5py.File(path_h5, "r") as f:
        def visit(path, obj):
            if isinstance(obj, h5py.Dataset) and _plottable(f, path):
                parent = path.rpartition("/")[0].replace("/", "_") or "root"
                unit = unit_slug(_text(obj.attrs.get("unit", "")))
                groups.setdefault(f"plot_{parent}_{unit}", []).append(path)
        f.visititems(visit)
    return groups


def _component_labels(k: int) -> list[str]:
    return list("xyz"[:k]) if k <= 3 else [f"c{i}" for i in range(k)]


def _figure(f: h5py.File, paths: list[str], out: Path) -> None:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(paths), 1, sharex=True, squeeze=False,
                             figsize=(8.0, 1.0 + 1.9 * len(paths)), layout="constrained")
    for ax, path in zip(axes[:, 0], paths):
        d = f[path]
        t = f[_time_path(f, path)][()]
        y = d[()]
        n = min(len(t), len(y))  # a run stopped mid-sample may leave one series a sample short
        y = y[:n].reshape(n, -1)
        if y.shape[1] == 1:
            ax.plot(t[:n], y[:, 0], lw=1.0)
        else:
            for c, label in enumerate(_component_labels(y.shape[1])):
                ax.plot(t[:n], y[:, c], lw=1.0, label=label)
            ax.legend(loc="upper right", fontsize="small", ncols=y.shape[1])
        ax.set_title(path, fontsize="medium", loc="left")
        ax.set_ylabel(_text(d.attrs.get("unit", "")) or "-")
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time (s)")
    fig.savefig(out, dpi=110)
    plt.close(fig)


def plot_timeseries(path_h5: str | Path, out_dir: str | Path,
                    groups: dict[str, list[str]] | None = None) -> list[Path]:
    """Write one PNG per quantity group of ``path_h5`` into ``out_dir``; return the paths written.

    ``groups`` ({file stem: [dataset paths]}) replaces the automatic grouping of
    ``quantity_groups``; paths that are missing or not plottable are skipped.
    """
    import matplotlib

    matplotlib.use("Agg")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    groups = quantity_groups(path_h5) if groups is None else groups
    written = []
    with h5py.File(path_h5, "r") as f:
        for stem, paths in groups.items():
            paths = [p.strip("/") for p in paths if _plottable(f, p.strip("/"))]
            for i in range(0, len(paths), MAX_AXES):
                page = i // MAX_AXES + 1
                out = out_dir / (f"{stem}.png" if page == 1 else f"{stem}_{page}.png")
                _figure(f, paths[i:i + MAX_AXES], out)
                written.append(out)
    return written


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m scene.plots RESULTS_DIR", file=sys.stderr)
        return 2
    results = Path(args[0])
    h5 = results / "timeseries.h5"
    if not h5.is_file():
        print(f"error: {h5}: no such file (is {results} a run's results folder?)", file=sys.stderr)
        return 2
    for path in plot_timeseries(h5, results / "plots"):
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
