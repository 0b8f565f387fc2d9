"""What a run writes into its results folder (the run contract, kept stable).

- ``summary.json``: case, status ("ok" | "leaked": particles left the walls and the case
  said to go on, ``particle.watch`` | "failed" with "error"), effects,
  effect_calls, effect_wall_time_s, steps, t_end, wall_time_s, particles,
  ranks, version, and per-program details.  Each program writes its own
  fragment ``.summary.<program>.json``; ``merge_summaries`` joins them.
- ``timeseries.h5``: ``time`` (s) and one dataset per probe, each with a
  ``unit`` attribute.  In a coupled run the particle program's series are at the
  root and the structure's under ``structure/`` (with its own ``time``).
- ``particles.h5`` + ``<set>.xdmf``: particle snapshots, one XDMF temporal
  collection per particle set, opened directly by ParaView (and meshio's
  ``xdmf.TimeSeriesReader``).  Structure fields are meshio-written ``.vtu`` files.
- progress on stderr: a tqdm bar on a terminal, plain log lines otherwise.
"""
from __future__ import annotations

import json
import math
import os
import sys
import time
from pathlib import Path
from xml.etree import ElementTree as ET

import h5py
import numpy as np

VERSION = "0.1.0"


def default_out_dir(case: dict) -> Path:
    return Path("results") / case["case"]["name"]


class TimeSeries:
    """Samples of monitored quantities against time, kept in memory and written to HDF5."""

    def __init__(self):
        self.time: list[float] = []
        self.values: dict[str, list] = {}
        self.units: dict[str, str] = {}
        self.docs: dict[str, str] = {}
        self.attrs: dict[str, dict] = {}

    def declare(self, name: str, unit: str, doc: str = "", attrs: dict | None = None) -> None:
        """A dataset ``name`` (a "/" puts it in a group) in ``unit``; ``attrs`` go with it to HDF5."""
        if name in self.values or name == "time":
            raise ValueError(f"time series {name!r} declared twice")
        self.values[name] = []
        self.units[name] = unit
        self.docs[name] = doc
        self.attrs[name] = attrs or {}

    def sample(self, t: float, values: dict) -> None:
        self.time.append(float(t))
        for name, series in self.values.items():
            series.append(np.asarray(values[name], dtype=float))

    def arrays(self) -> dict:
        """The samples so far as arrays, ``time`` and one per series (for a checkpoint)."""
        return {"time": np.asarray(self.time), **{n: np.asarray(v) for n, v in self.values.items()}}

    def load_arrays(self, saved: dict) -> None:
        """Continue from ``arrays()`` of a checkpoint (the same series declared)."""
        self.time = list(saved["time"])
        for name in self.values:
            self.values[name] = list(saved[name])

    def write(self, path: Path) -> None:
        with h5py.File(path, "w") as g:
            d = g.create_dataset("time", data=np.asarray(self.time, dtype=float))
            d.attrs["unit"] = "s"
            for name, series in self.values.items():
                data = np.asarray(series, dtype=float) if series else np.zeros(0)
                d = g.create_dataset(name, data=data)
                d.attrs["unit"] = self.units[name]
                if self.docs[name]:
                    d.attrs["description"] = self.docs[name]
                d.attrs.update(self.attrs[name])


class ParticleSnapshots:
    """Particle fields at chosen times: one HDF5 file, one XDMF temporal collection per set."""

    def __init__(self, out_dir: Path, dim: int):
        self.out_dir = Path(out_dir)
        self.dim = dim
        self.h5_path = self.out_dir / "particles.h5"
        self.index: dict[str, list[tuple[int, float, int, dict]]] = {}
        self.h5_path.unlink(missing_ok=True)  # a new run replaces the snapshots of the last one

    def write(self, step: int, t: float, particle_sets) -> None:
        with h5py.File(self.h5_path, "a") as f:
            for pset in particle_sets:
                g = f.require_group(f"{pset.kind}/{step:09d}")
                fields = {}
                for name, a in pset.arrays.items():
                    if a.ndim == 2 and a.shape[1] == self.dim and self.dim == 2:
                        a = np.column_stack([a, np.zeros(len(a))])  # ParaView wants 3-vectors
                    g.create_dataset(name, data=a)
                    fields[name] = (a.shape, str(a.dtype), pset.units.get(name, ""))
                name = self.connectivity(pset.kind, pset.count)
                if name not in f[pset.kind]:   # a set that loses particles (overflow) gets one per count
                    f[pset.kind].create_dataset(name, data=np.arange(pset.count, dtype=np.int64))
                self.index.setdefault(pset.kind, []).append((step, t, pset.count, fields))
        self._write_xdmf()

    def connectivity(self, kind: str, count: int) -> str:
        """Name of the vertex list of ``count`` particles: the first count's is "connectivity"."""
        first = self.index[kind][0][2] if self.index.get(kind) else count
        return "connectivity" if count == first else f"connectivity_{count}"

    def _write_xdmf(self) -> None:
        h5name = self.h5_path.name
        for kind, entries in self.index.items():
            root = ET.Element("Xdmf", Version="3.0")
            domain = ET.SubElement(root, "Domain")
            coll = ET.SubElement(domain, "Grid", Name=kind, GridType="Collection", CollectionType="Temporal")
            for step, t, n, fields in entries:
                grid = ET.SubElement(coll, "Grid", Name=f"{kind}_{step}", GridType="Uniform")
                ET.SubElement(grid, "Time", Value=repr(t))
                topo = ET.SubElement(grid, "Topology", TopologyType="Polyvertex", NumberOfElements=str(n))
                item = ET.SubElement(topo, "DataItem", DataType="Int", Precision="8", Format="HDF",
                                     Dimensions=f"{n} 1")
                item.text = f"{h5name}:/{kind}/{self.connectivity(kind, n)}"
                geo = ET.SubElement(grid, "Geometry", GeometryType="XYZ")
                item = ET.SubElement(geo, "DataItem", DataType="Float", Precision="8", Format="HDF",
                                     Dimensions=f"{n} 3")
                item.text = f"{h5name}:/{kind}/{step:09d}/position"
                for name, (shape, dtype, _unit) in fields.items():
                    if len(shape) == 1:
                        atype, dims = "Scalar", f"{n}"
                    elif shape[1] == 3:
                        atype, dims = "Vector", f"{n} 3"
                    else:
                        atype, dims = "Matrix", f"{n} {shape[1]}"
                    att = ET.SubElement(grid, "Attribute", Name=name, AttributeType=atype, Center="Node")
                    is_int = dtype.startswith("int") or dtype.startswith("uint") or dtype == "bool"
                    item = ET.SubElement(att, "DataItem", Format="HDF", Dimensions=dims,
                                         DataType="Int" if is_int else "Float",
                                         Precision="8" if dtype.endswith("64") else "4" if not dtype == "bool" else "1")
                    item.text = f"{h5name}:/{kind}/{step:09d}/{name}"
            ET.indent(root)
            ET.ElementTree(root).write(self.out_dir / f"{kind}.xdmf", xml_declaration=True, encoding="utf-8")


class Progress:
    """Simulated time, steps/s and ETA: a tqdm bar on a terminal, log lines otherwise."""

    def __init__(self, t_end: float, mode: str = "auto", label: str = "", stream=None):
        self.stream = stream or sys.stderr
        self.t_end = t_end
        self.label = label
        if mode == "auto":
            mode = "bar" if self.stream.isatty() else "log"
        self.mode = mode
        self.start = time.perf_counter()
        self.last_log = -math.inf
        self.bar = None
        if mode == "bar":
            from tqdm import tqdm

            self.bar = tqdm(total=t_end, unit="s(sim)", desc=label, file=self.stream,
                            bar_format="{desc} {bar} {n:.4g}/{total:.4g} s [{elapsed}<{remaining}] {postfix}")

    def update(self, t: float, steps: int) -> None:
        if self.mode == "none":
            return
        elapsed = time.perf_counter() - self.start
        rate = steps / elapsed if elapsed > 0 else 0.0
        if self.bar is not None:
            self.bar.n = min(t, self.t_end)
            self.bar.set_postfix_str(f"{rate:.0f} steps/s", refresh=False)
            self.bar.refresh()
        elif elapsed - self.last_log >= 10.0 or t >= self.t_end:
            self.last_log = elapsed
            eta = elapsed * (self.t_end - t) / t if t > 0 else math.inf
            print(f"[{self.label}] t = {t:.5g} / {self.t_end:.5g} s, step {steps}, "
                  f"{rate:.1f} steps/s, elapsed {elapsed:.1f} s, ETA {eta:.1f} s",
                  file=self.stream, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def h5_datasets(group) -> dict:
    """{path: array} of every dataset below an HDF5 group (series names may hold a "/")."""
    out = {}
    group.visititems(lambda name, item: out.__setitem__(name, item[()]) if isinstance(item, h5py.Dataset) else None)
    return out


def fragment_path(out_dir: Path, program: str) -> Path:
    return Path(out_dir) / f".summary.{program}.json"


def heartbeat_path(out_dir: Path, program: str, rank: int) -> Path:
    return Path(out_dir) / f".alive.{program}.{rank}.json"


class Heartbeat:
    """Each rank's sign of life: ``.alive.<program>.<rank>.json`` with its pid and the last step
    and time it reached, rewritten at most once per ``interval`` s of wall time.  If mpiexec
    reports a rank dead (killed, crashed without a word), the launcher finds out from these
    which program it was and how far both had got (``scene.launcher``)."""

    def __init__(self, out_dir: Path, program: str, rank: int, interval: float = 1.0):
        self.path = heartbeat_path(out_dir, program, rank)
        self.interval = interval
        self.last = -math.inf
        self.beat(-1, 0.0, force=True)

    def beat(self, step: int, t: float, force: bool = False) -> None:
        now = time.monotonic()
        if not force and now - self.last < self.interval:
            return
        self.last = now
        tmp = self.path.with_suffix(".tmp")
        tmp.write_text(json.dumps({"pid": os.getpid(), "step": step, "t": t}))
        os.replace(tmp, self.path)


def write_fragment(out_dir: Path, program: str, summary: dict) -> None:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    tmp = fragment_path(out_dir, program).with_suffix(".tmp")
    tmp.write_text(json.dumps(summary, indent=2, default=float))
    os.replace(tmp, fragment_path(out_dir, program))


def merge_summaries(out_dir: Path, programs: list[str], case: dict, extra: dict | None = None) -> dict:
    """Join the programs' fragments into ``summary.json``; a missing fragment is a failure."""
    out_dir = Path(out_dir)
    parts = {}
    for program in programs:
        path = fragment_path(out_dir, program)
        parts[program] = json.loads(path.read_text()) if path.is_file() else {
            "status": "failed", "error": f"the {program} program ended without writing its summary"}
    failed = [p for p, s in parts.items() if s.get("status") not in ("ok", "leaked")]
    leaked = any(s.get("status") == "leaked" for s in parts.values())
    summary = {
        "case": case["case"]["name"],
        "case_file": case["_file"],
        "status": "failed" if failed else "leaked" if leaked else "ok",
        "effects": [],
        "effect_calls": {},
        "effect_wall_time_s": {},
        "steps": 0,
        "t_end": 0.0,
        "wall_time_s": 0.0,
        "particles": {},
        "ranks": {"particle": 0, "fem": 0},
        "version": VERSION,
    }
    if failed:
        summary["error"] = "; ".join(f"{p}: {parts[p].get('error', 'failed')}" for p in failed)
    for program, part in parts.items():
        for name in part.get("effects", []):
            if name not in summary["effects"]:
                summary["effects"].append(name)
        summary["effect_calls"].update(part.get("effect_calls", {}))
        summary["effect_wall_time_s"].update(part.get("effect_wall_time_s", {}))
        summary["steps"] = max(summary["steps"], part.get("steps", 0))
        summary["t_end"] = max(summary["t_end"], part.get("t_end", 0.0))
        summary["wall_time_s"] = max(summary["wall_time_s"], part.get("wall_time_s", 0.0))
        summary["particles"].update(part.get("particles", {}))
        summary["ranks"].update(part.get("ranks", {}))
        summary[program] = part
    if "_excitation" in case:
        summary["excitation"] = case["_excitation"]
    if extra:
        summary.update(extra)
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    return summary


def merge_timeseries(out_dir: Path, programs: list[str]) -> None:
    """Join the programs' series into ``timeseries.h5`` (particle at the root, structure in a group)."""
    out_dir = Path(out_dir)
    target = out_dir / "timeseries.h5"
    sources = [(p, out_dir / f".timeseries.{p}.h5") for p in programs]
    sources = [(p, s) for p, s in sources if s.is_file()]
    if not sources:
        return
    with h5py.File(target, "w") as dst:
        for i, (program, path) in enumerate(sources):
            group = "/" if i == 0 else {"fem": "structure"}.get(program, program)
            with h5py.File(path, "r") as src:
                for name in src:
                    src.copy(src[name], dst.require_group(group), name=name)
    for _, path in sources:
        path.unlink()
