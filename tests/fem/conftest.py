"""Helpers for the structure tests: build a checked case dict without a file."""
from __future__ import annotations

from pathlib import Path

import pytest

from scene.schema import _Context, validate_table


def make_case(structure: dict, effects: dict | None = None, dimension: int = 3) -> dict:
    """Validate a [structure] table (and [effects]) as load_case would, without other sections."""
    from fem_code.schema import SECTIONS, check_case
    from scene.excitation import PARAMETERS

    ctx = _Context(file="<test>", base_dir=Path("."), dimension=dimension)
    case = validate_table({"structure": structure}, SECTIONS, ctx)
    case["case"] = {"name": "test", "dimension": dimension}
    case["effects"] = {name: validate_table(p, PARAMETERS, ctx, f"effects.{name}")
                       for name, p in (effects or {}).items()}
    case["_file"] = None
    check_case(case, "<test>")
    return case


STEEL = {"E": 200e9, "nu": 0.3, "density": 7850.0}


def cantilever_case(L=1.0, b=0.1, h=0.1, div=(8, 1, 1), loads=(), order=2, **extra) -> dict:
    s = {"geometry": {"kind": "cantilever", "length": L, "width": b, "thickness": h},
         "mesh": {"element_order": order, "divisions": list(div)},
         "material": dict(STEEL), "supports": [{"region": "root", "fix": "xyz"}],
         "loads": list(loads)}
    s.update(extra)
    return s


@pytest.fixture
def make():
    return make_case
