"""Declarative schema for case files: typed parameters with defaults, units and docs.

A schema is a plain dict mapping key -> parameter (``Float``, ``Int``, ``Bool``,
``Choice``, ``Text``, ``Vector``, ``File``, ``Section``, ``SectionList``,
``Dynamic``).  ``validate`` walks a parsed TOML document against it, fills in
defaults, refuses unknown keys (suggesting the nearest known one) and raises
``CaseError`` naming the file, the dotted key, the bad value and what is allowed.
Nothing here knows about physics; the programs declare their sections with it.
"""
from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

REQUIRED = object()


class CaseError(Exception):
    """Bad input in a case file: names the file, the dotted key and what is allowed."""

    def __init__(self, file: str | Path | None, key: str, message: str):
        self.file = str(file) if file is not None else "<case>"
        self.key = key
        self.message = message
        super().__init__(f"{self.file}: {key}: {message}" if key else f"{self.file}: {message}")


@dataclass(frozen=True)
class Param:
    default: Any = REQUIRED
    unit: str = ""
    doc: str = ""

    def describe(self) -> str:
        """What is allowed, as said in error messages."""
        return type(self).__name__.lower()

    def check(self, value: Any, ctx: "_Context", key: str) -> Any:
        raise NotImplementedError


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _with_unit(text: str, unit: str) -> str:
    return f"{text} in {unit}" if unit else text


@dataclass(frozen=True)
class Float(Param):
    min: float | None = None
    max: float | None = None
    positive: bool = False

    def describe(self) -> str:
        bounds = []
        if self.positive:
            bounds.append("> 0")
        if self.min is not None:
            bounds.append(f">= {self.min:g}")
        if self.max is not None:
            bounds.append(f"<= {self.max:g}")
        return _with_unit("a number" + (" " + " and ".join(bounds) if bounds else ""), self.unit)

    def check(self, value, ctx, key):
        if not _is_number(value) or not math.isfinite(float(value)):
            ctx.fail(key, f"got {value!r}; expected {self.describe()}")
        v = float(value)
        if (self.positive and v <= 0) or (self.min is not None and v < self.min) or (
            self.max is not None and v > self.max
        ):
            ctx.fail(key, f"got {value!r}; expected {self.describe()}")
        return v


@dataclass(frozen=True)
class FloatOrName(Float):
    """A number (checked as ``Float``) or one of ``names``, a value the code derives."""

    names: tuple[str, ...] = ()

    def describe(self) -> str:
        return super().describe() + " or one of " + ", ".join(f'"{n}"' for n in self.names)

    def check(self, value, ctx, key):
        if isinstance(value, str):
            if value not in self.names:
                ctx.fail(key, f"got {value!r}; expected {self.describe()}")
            return value
        return super().check(value, ctx, key)


@dataclass(frozen=True)
class Int(Param):
    min: int | None = None
    max: int | None = None

    def describe(self) -> str:
        bounds = [f">= {self.min}"] if self.min is not None else []
        bounds += [f"<= {self.max}"] if self.max is not None else []
        return _with_unit("an integer" + (" " + " and ".join(bounds) if bounds else ""), self.unit)

    def check(self, value, ctx, key):
        if isinstance(value, bool) or not isinstance(value, int):
            ctx.fail(key, f"got {value!r}; expected {self.describe()}")
        if (self.min is not None and value < self.min) or (self.max is not None and value > self.max):
            ctx.fail(key, f"got {value!r}; expected {self.describe()}")
        return int(value)


@dataclass(frozen=True)
class Bool(Param):
    def describe(self) -> str:
        return "true or false"

    def check(self, value, ctx, key):
        if not isinstance(value, bool):
            ctx.fail(key, f"got {value!r}; expected {self.describe()}")
        return value


@dataclass(frozen=True)
class Text(Param):
    def describe(self) -> str:
        return "a string"

    def check(self, value, ctx, key):
        if not isinstance(value, str) or not value:
            ctx.fail(key, f"got {value!r}; expected a non-empty string")
        return value


@dataclass(frozen=True)
class Choice(Param):
    choices: tuple[str, ...] = ()

    def describe(self) -> str:
        return "one of " + ", ".join(f'"{c}"' for c in self.choices)

    def check(self, value, ctx, key):
        if value not in self.choices:
            near = difflib.get_close_matches(str(value), self.choices, n=1)
            hint = f' (did you mean "{near[0]}"?)' if near else ""
            ctx.fail(key, f"got {value!r}; expected {self.describe()}{hint}")
        return value


@dataclass(frozen=True)
class Vector(Param):
    """A list of numbers. ``length="dim"`` ties it to the case's dimension."""

    length: int | str | None = None
    min_length: int = 1

    def describe(self) -> str:
        n = "dimension" if self.length == "dim" else self.length
        what = f"a list of {n} numbers" if n else "a list of numbers"
        return _with_unit(what, self.unit)

    def check(self, value, ctx, key):
        if not isinstance(value, list) or not all(_is_number(v) for v in value):
            ctx.fail(key, f"got {value!r}; expected {self.describe()}")
        n = ctx.dimension if self.length == "dim" else self.length
        if (n is not None and len(value) != n) or len(value) < self.min_length:
            ctx.fail(key, f"got {len(value)} values; expected {self.describe()}"
                     + (f" (dimension = {n})" if self.length == "dim" else ""))
        if not all(math.isfinite(float(v)) for v in value):
            ctx.fail(key, f"got {value!r}; expected finite numbers")
        return [float(v) for v in value]


@dataclass(frozen=True)
class File(Param):
    """A path, relative to the case file's folder. Must exist when given."""

    suffixes: tuple[str, ...] = ()

    def describe(self) -> str:
        return "a path to an existing file" + (
            f" ({', '.join(self.suffixes)})" if self.suffixes else "")

    def check(self, value, ctx, key):
        if not isinstance(value, str) or not value:
            ctx.fail(key, f"got {value!r}; expected {self.describe()}")
        path = Path(value)
        if not path.is_absolute():
            path = ctx.base_dir / path
        if not path.is_file():
            ctx.fail(key, f"file {value!r} not found (looked at {path})")
        if self.suffixes and path.suffix.lower() not in self.suffixes:
            ctx.fail(key, f"got {value!r}; expected {self.describe()}")
        return str(path.resolve())


@dataclass(frozen=True)
class Section(Param):
    """A TOML table with its own schema. Optional sections default to absent (None)."""

    fields: dict = field(default_factory=dict)
    optional: bool = False

    def describe(self) -> str:
        return "a table with keys " + ", ".join(self.fields)

    def check(self, value, ctx, key):
        if not isinstance(value, dict):
            ctx.fail(key, f"got {value!r}; expected {self.describe()}")
        return validate_table(value, self.fields, ctx, key)


@dataclass(frozen=True)
class SectionList(Param):
    """An array of tables ([[key]]), each checked against ``fields``.

    ``kind_key`` names a key whose value selects a variant schema from ``variants``
    (e.g. a probe's ``kind``): the common ``fields`` plus the variant's own.
    """

    fields: dict = field(default_factory=dict)
    kind_key: str | None = None
    variants: dict = field(default_factory=dict)

    def describe(self) -> str:
        return "a list of tables ([[...]])"

    def check(self, value, ctx, key):
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            ctx.fail(key, f"got {value!r}; expected {self.describe()}")
        out = []
        for i, item in enumerate(value):
            sub = f"{key}[{i}]"
            fields = dict(self.fields)
            if self.kind_key:
                kinds = tuple(self.variants)
                kind = Choice(choices=kinds).check(item.get(self.kind_key, REQUIRED), ctx,
                                                   f"{sub}.{self.kind_key}") \
                    if self.kind_key in item else ctx.fail(
                        f"{sub}.{self.kind_key}", "missing; expected one of "
                        + ", ".join(f'"{k}"' for k in kinds))
                fields[self.kind_key] = Choice(choices=kinds)
                fields.update(self.variants[kind])
            out.append(validate_table(item, fields, ctx, sub))
        return out


@dataclass(frozen=True)
class Dynamic(Param):
    """A table whose keys are names from a registry (e.g. effects).

    ``lookup(name)`` returns the schema (dict) of one entry or None when the name
    is unknown; ``names()`` lists what is allowed.
    """

    lookup: Callable[[str], dict | None] | None = None
    names: Callable[[], list[str]] | None = None

    def check(self, value, ctx, key):
        if not isinstance(value, dict):
            ctx.fail(key, f"got {value!r}; expected a table of named entries")
        out = {}
        for name, params in value.items():
            schema = self.lookup(name)
            sub = f"{key}.{name}"
            if schema is None:
                allowed = self.names()
                near = difflib.get_close_matches(name, allowed, n=1)
                hint = f' (did you mean "{near[0]}"?)' if near else ""
                ctx.fail(sub, f"unknown name {name!r}{hint}; known: {', '.join(sorted(allowed))}")
            if not isinstance(params, dict):
                ctx.fail(sub, f"got {params!r}; expected a table of parameters ({{}} for defaults)")
            out[name] = validate_table(params, schema, ctx, sub)
        return out


@dataclass
class _Context:
    file: str | None
    base_dir: Path
    dimension: int | None = None

    def fail(self, key: str, message: str):
        raise CaseError(self.file, key, message)


def validate_table(data: dict, schema: dict, ctx: _Context, prefix: str = "") -> dict:
    """Check ``data`` against ``schema``; return a new dict with defaults filled in."""
    for key in data:
        if key not in schema:
            near = difflib.get_close_matches(key, list(schema), n=1)
            hint = f' (did you mean "{near[0]}"?)' if near else ""
            where = f"{prefix}.{key}" if prefix else key
            ctx.fail(where, f"unknown key{hint}; allowed here: {', '.join(schema) or 'none'}")
    out = {}
    for key, param in schema.items():
        where = f"{prefix}.{key}" if prefix else key
        if key in data:
            out[key] = param.check(data[key], ctx, where)
        elif isinstance(param, Section) and param.optional:
            out[key] = None
        elif isinstance(param, Section):
            out[key] = param.check({}, ctx, where)
        elif param.default is REQUIRED:
            ctx.fail(where, f"missing; expected {param.describe()}"
                     + (f" ({param.doc})" if param.doc else ""))
        else:
            out[key] = param.default
    return out


def document(schema: dict, prefix: str = "") -> list[str]:
    """Lines documenting a schema (key, allowed values, default, unit, doc)."""
    lines = []
    for key, param in schema.items():
        where = f"{prefix}.{key}" if prefix else key
        if isinstance(param, (Section, SectionList)):
            lines.append(f"[{where}]" + (f"  {param.doc}" if param.doc else ""))
            lines += document(param.fields, where)
            for kind, fields in getattr(param, "variants", {}).items():
                lines += document(fields, f"{where}({param.kind_key}={kind})")
            continue
        default = "required" if param.default is REQUIRED else f"default {param.default!r}"
        lines.append(f"  {where}: {param.describe()}; {default}. {param.doc}".rstrip())
    return lines
