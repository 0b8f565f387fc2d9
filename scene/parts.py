"""The parts a scene is made of, found through the package's entry points.

``scene/`` reads and checks cases, composes the step and launches the programs, and
the programs import it; it does not import them.  Each part (the particle program,
the structural program, the coupling layer) describes itself by a ``Part`` in its own
package and names it in ``pyproject.toml`` under the entry-point group
``slamsim.parts``: that table is the composition root, the one place that lists what
the code is made of.  A new program is a new line there, not an edit of ``scene/``.
"""
from __future__ import annotations

import functools
import importlib
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import Callable

GROUP = "slamsim.parts"


@dataclass(frozen=True)
class Part:
    """What one part contributes to a scene."""

    name: str
    order: int                       # where it stands: schema sections, case checks, the mpiexec line
    sections: dict                   # top-level case sections it declares (scene.schema.Section)
    check_case: Callable             # (case, file) -> None; raises CaseError on a cross-field error
    catalogue: str | None = None     # module whose import registers its effects (scene.effects.register)
    program: str | None = None       # module run by ``python -m`` under mpiexec; None: not a program
    has_work: Callable | None = None  # (case) -> bool: whether a case starts the program


@functools.cache
def all_parts() -> tuple[Part, ...]:
    """The installed parts in their order, their effect catalogues imported (registered)."""
    found = entry_points(group=GROUP)
    if not found:
        raise RuntimeError(f"no entry points in group {GROUP!r}: the package is not installed "
                           "(scripts/run and scripts/test install it; or pip install -e .)")
    loaded = sorted((ep.load() for ep in found), key=lambda p: p.order)
    for part in loaded:
        if part.catalogue is not None:
            importlib.import_module(part.catalogue)
    return tuple(loaded)


def program_parts() -> dict[str, Part]:
    """The parts that are programs, by name, in launch order."""
    return {p.name: p for p in all_parts() if p.program is not None}
