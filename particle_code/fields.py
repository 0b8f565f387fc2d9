"""Named per-particle fields of one particle set (structure of arrays).

Effects declare the fields they need (``Effect.fields``); the program allocates
exactly the union of those for each particle set, so a scene without, say,
surface tension holds no surface-tension arrays.
"""
from __future__ import annotations

import numpy as np


class ParticleSet:
    """The particles of one kind (``"fluid"``, ``"grains"``): ``count`` rows of named arrays."""

    def __init__(self, kind: str, count: int, dim: int):
        self.kind = kind
        self.count = int(count)
        self.dim = int(dim)
        self.arrays: dict[str, np.ndarray] = {}
        self.units: dict[str, str] = {}
        self.origins: dict[str, np.ndarray] = {}   # see follow_rows

    def add(self, name: str, components: int | str = 1, dtype=np.float64, fill=0.0, unit: str = "") -> np.ndarray:
        """Allocate field ``name`` (``components`` per particle, ``"dim"`` for vectors) unless present."""
        if name in self.arrays:
            return self.arrays[name]
        k = self.dim if components == "dim" else int(components)
        shape = (self.count,) if k == 1 else (self.count, k)
        self.arrays[name] = np.full(shape, fill, dtype=dtype)
        self.units[name] = unit
        return self.arrays[name]

    def set(self, name: str, values: np.ndarray, unit: str = "") -> None:
        values = np.ascontiguousarray(values)
        if values.shape[0] != self.count:
            raise ValueError(f"{self.kind}.{name}: {values.shape[0]} rows for {self.count} particles")
        self.arrays[name] = values
        self.units[name] = unit or self.units.get(name, "")

    def __getitem__(self, name: str) -> np.ndarray:
        return self.arrays[name]

    def __contains__(self, name: str) -> bool:
        return name in self.arrays

    def permute(self, order: np.ndarray) -> None:
        """Reorder every field by ``order`` (e.g. cell order, for memory locality), or keep the
        subset of rows it lists (particles removed)."""
        for name, a in self.arrays.items():
            self.arrays[name] = np.ascontiguousarray(a[order])
        for name, origin in self.origins.items():
            self.origins[name] = origin[order]

    def follow_rows(self, name: str) -> None:
        """Follow the rows from now on: after later ``permute`` calls, ``origins[name][i]`` is the
        row that particle i has now (why: per-particle data kept outside the set, such as wall
        candidate lists, stay valid across the neighbour sort).  A new set has no origins."""
        self.origins[name] = np.arange(self.count)

    def allocate(self, declared: dict[str, int | str]) -> None:
        for name, components in declared.items():
            self.add(name, components)


# Fields that effects add into during the rate phases; zeroed at the start of every step.
ACCUMULATORS = ("acceleration", "density_rate", "force", "torque")
