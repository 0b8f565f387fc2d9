"""Reading a case file: TOML, command-line overrides, the full schema, dependency checks.

Both programs and the launcher call ``load_case``; it either returns the checked
case (a plain dict with every default filled in) or raises ``CaseError`` before
any work is done.  The schema is assembled from the sections each part of the
code declares (``particle_code.schema``, ``fem_code.schema``,
``coupling.schema``, found by ``scene.parts``), so that a key is documented where it is used.
"""
from __future__ import annotations

import re
import tomllib
from pathlib import Path

from . import effects
from .parts import all_parts, program_parts
from .schema import Bool, CaseError, Choice, Dynamic, Float, Int, Section, Text, _Context, validate_table

CORE_SCHEMA = {
    "case": Section(doc="identity of the scene", fields={
        "name": Text(default=None, doc="name of the run; default: the file name without .toml"),
        "description": Text(default="", doc="what the scene is"),
        "dimension": Int(default=3, min=2, max=3,
                         doc="2 or 3; in 2D the vertical axis is y, in 3D it is z"),
    }),
    "time": Section(doc="time stepping", fields={
        "end": Float(positive=True, unit="s", doc="simulated time at which the run ends"),
        "dt": Float(default=None, positive=True, unit="s",
                    doc="fixed time step; default: from the stability limits of the active effects"),
        "cfl": Float(default=0.25, positive=True, max=1.0,
                     doc="fraction of the stability limits taken as the time step"),
        "max_steps": Int(default=None, min=1, doc="stop after this many steps (for smoke tests; a coupled run: "
                                                  "coupling steps)"),
    }),
    "output": Section(doc="what a run writes into its results folder", fields={
        "snapshot_interval": Float(default=None, positive=True, unit="s",
                                   doc="interval of field snapshots; default: first and last state only"),
        "probe_interval": Float(default=None, positive=True, unit="s",
                                doc="interval of probe samples; default: every step"),
        "checkpoint_interval": Float(default=None, positive=True, unit="s",
                                     doc="particle program alone: write checkpoint/particle.h5 this often in "
                                         "simulated time, for --restart (coupled runs: coupling.checkpoint_interval)"),
        "progress": Choice(default="auto", choices=("auto", "bar", "log", "none"),
                           doc="progress bar on a terminal (auto), always a bar, log lines, or nothing"),
        "effect_timing": Choice(default="fused", choices=("fused", "per_effect"),
                                doc="fused: the SPH pair terms of a phase run in one pass, timed as one entry "
                                    "(\"a+b\") in summary.json; per_effect: each effect its own pass, timed "
                                    "alone (slower; to see what each costs)"),
        "plots": Bool(default=True, doc="write a PNG per quantity group of timeseries.h5 into plots/"),
        "impacts": Section(optional=True, doc="impacts read off a wall_pressure_map probe (scene/impacts.py), "
                           "into summary.json", fields={
            "probe": Text(doc="name of a [[probes]] entry of kind wall_pressure_map"),
            "threshold": Float(default=500.0, positive=True, unit="Pa",
                               doc="vertex pressure above which the wall counts as impacted"),
            "min_gap": Float(default=0.05, min=0.0, unit="s", doc="impacts closer than this are one"),
        }),
    }),
}


def full_schema() -> dict:
    schema = dict(CORE_SCHEMA)
    for part in all_parts():
        schema.update(part.sections)
    schema["effects"] = Dynamic(default={}, lookup=effects.effect_schema, names=effects.effect_names,
                                doc="the physical effects that are on, each with its parameters")
    return schema


_INDEX = re.compile(r"^([A-Za-z_][\w-]*)\[(\d+)\]$")


def apply_override(data: dict, assignment: str, file: str | None) -> None:
    """Apply ``section.key=value`` (value in TOML syntax, bare words as strings)."""
    if "=" not in assignment:
        raise CaseError(file, assignment, "an override must read section.key=value")
    dotted, raw = assignment.split("=", 1)
    dotted, raw = dotted.strip(), raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    parts = dotted.split(".")
    node = data
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        m = _INDEX.match(part)
        if m:
            name, idx = m.group(1), int(m.group(2))
            lst = node.get(name)
            if not isinstance(lst, list) or idx >= len(lst):
                raise CaseError(file, dotted, f"--set: there is no entry {part} to override")
            if last:
                raise CaseError(file, dotted, "--set: give a key inside the entry")
            node = lst[idx]
            continue
        if last:
            node[part] = value
        else:
            nxt = node.setdefault(part, {})
            if not isinstance(nxt, dict):
                raise CaseError(file, dotted, f"--set: {part!r} is not a table")
            node = nxt


def parse(path: str | Path) -> dict:
    path = Path(path)
    if not path.is_file():
        raise CaseError(path, "", "case file not found")
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as err:
        raise CaseError(path, "", f"not valid TOML: {err}") from None
    except UnicodeDecodeError:
        raise CaseError(path, "", "not a text file") from None


def _merged(base: dict, top: dict) -> dict:
    """``top`` over ``base``: tables merge key by key, anything else (lists included) is replaced."""
    out = dict(base)
    for key, value in top.items():
        out[key] = _merged(base[key], value) if isinstance(value, dict) and isinstance(base.get(key), dict) \
            else value
    return out


def parse_extended(path: Path, seen: tuple = ()) -> dict:
    """A case file, on top of the file its ``extends`` names (relative to it), recursively."""
    data = parse(path)
    base = data.pop("extends", None)
    if base is None:
        return data
    if not isinstance(base, str):
        raise CaseError(path, "extends", f"got {base!r}; expected the file name of the case this one extends")
    base_path = (path.parent / base).resolve()
    if base_path in seen:
        raise CaseError(path, "extends", f"{base!r} extends itself (through {', '.join(map(str, seen))})")
    if not base_path.is_file():
        raise CaseError(path, "extends", f"{base!r}: no such case file next to this one")
    return _merged(parse_extended(base_path, seen + (path.resolve(),)), data)


def load_case(path: str | Path, overrides: list[str] = ()) -> dict:
    """Parse, override, check and complete a case file; raise ``CaseError`` if it is bad.

    A case may start from another: ``extends = "other.toml"`` at its top takes every table of
    that file and replaces what this one sets (tables key by key, lists as a whole)."""
    path = Path(path)
    data = parse_extended(path)
    file = str(path)
    for assignment in overrides:
        apply_override(data, assignment, file)
    ctx = _Context(file=file, base_dir=path.resolve().parent)
    # The dimension is needed to check vectors, so it is read first.
    head = data.get("case", {})
    if isinstance(head, dict) and "dimension" in head:
        ctx.dimension = Int(min=2, max=3).check(head["dimension"], ctx, "case.dimension")
    else:
        ctx.dimension = 3
    case = validate_table(data, full_schema(), ctx)
    case["case"]["name"] = case["case"]["name"] or path.stem
    case["_file"] = file
    case["_dir"] = str(ctx.base_dir)
    effects.check_dependencies(case, file)
    from .excitation import check_motion, resolve_period

    resolve_period(case, file)
    check_motion(case, file)
    for part in all_parts():
        part.check_case(case, file)
    return case


def coupled(case: dict) -> bool:
    """Whether the case runs both programs coupled (a [coupling] and an elastic structure)."""
    return case.get("coupling") is not None and case["structure"]["response"] == "elastic"


def programs(case: dict) -> list[str]:
    """Which programs a case starts, in launch order: 'particle' when it has particles (or a prescribed
    interface load), 'fem' when it has an elastic structure (each program's ``Part.has_work``)."""
    return [name for name, part in program_parts().items() if part.has_work(case)]

