"""The validation cases of the accuracy/cost study (``scripts/accuracy_cost.py``), one module per program.

A ``Study`` is one validation case with a reference: its methods (the variants that matter,
each a set of case overrides or parameters), its ladder of resolutions (coarse first, each with
the length or step that sets it, for the convergence order) and ``run(method, resolution)``,
which runs the case once in this process and returns

    {"error": the case's metric against its reference (a fraction, 0.01 = 1 %),
     "size": particles or degrees of freedom, "size_kind": "particles" | "DOF",
     "steps": time steps (or solves), "wall_s": wall time of the run's solving part (s),
     ...: what else the case reports (periods, speeds)}

The wall time is what the user waits for once the program is loaded: the stepping loop (SPH,
DEM) after a first untimed step that loads numba's cached kernels, the assembly and solve (FEM).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable


@dataclass
class Study:
    name: str                    # short key (--cases)
    title: str                   # what the case is, for tables and plots
    metric: str                  # the error's definition and its reference
    target: float                # the VALIDATION.md tolerance on the metric
    methods: list[str]
    ladder: list[tuple[str, float]]      # (label, resolution length or step) coarse to fine
    run: Callable[[str, str], dict]      # (method, resolution label) -> result
    quick: list[str] = field(default_factory=list)   # the ladder labels --quick keeps (default: all)
    skip: Callable[[str, str], bool] = lambda method, res: False   # a pair that is not run (why: docstring)
    resolution_unit: str = "m"

    def runs(self, quick: bool) -> list[tuple[str, str, float]]:
        labels = self.quick if quick and self.quick else [lab for lab, _ in self.ladder]
        return [(m, lab, h) for m in self.methods for lab, h in self.ladder
                if lab in labels and not self.skip(m, lab)]


def studies() -> dict[str, Study]:
    """Every study, by name, in the order of the tables."""
    from . import coupled, dem, fem, sph

    return {s.name: s for module in (sph, dem, fem, coupled) for s in module.STUDIES}
