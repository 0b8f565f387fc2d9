"""What a case would allocate, estimated from its parameters before anything is allocated.

A spacing a thousand times too fine (a typo, a unit slip: mm for m) asks for 1e9
times the particles; left alone the set-up fills the machine's memory and the
operating system kills the run without a word.  The estimate is an upper bound
from bounding volumes -- fluid and grain lattices: the region's box over
spacing^dim; generated walls: the surface over spacing^(dim-1), two triangles a square; wall particles:
the lattice of the box ``layers`` spacings around the region, from which the shell is cut -- at
``BYTES_PER_PARTICLE`` and ``BYTES_PER_CELL`` (the state, pair lists and a rollback
copy of a particle; the geometry and bins of a cell).  A case above the machine's
memory is refused naming the key that asks for the most.
"""
from __future__ import annotations

import math
import os

import numpy as np

from scene.schema import CaseError

BYTES_PER_PARTICLE = 4096
BYTES_PER_CELL = 2048


def machine_memory() -> float:
    """Physical memory of this machine (bytes)."""
    return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))


def _box_of(reg: dict, dim: int) -> tuple[np.ndarray, np.ndarray]:
    if "min" in reg and reg.get("min") is not None:
        return np.asarray(reg["min"], float), np.asarray(reg["max"], float)
    if "base_center" in reg:
        c = np.asarray(reg["base_center"], float)
        r = reg["radius"]
        return c - [r, r, 0.0], c + [r, r, reg["height"]]
    c = np.asarray(reg["center"], float)
    return c - reg["radius"], c + reg["radius"]


def _lattice_count(lo, hi, spacing: float, pad: float = 0.0) -> float:
    return float(np.prod(np.maximum(np.asarray(hi) - lo + 2 * pad, 0.0) / spacing + 1.0))


def estimates(case: dict) -> list[tuple[str, float]]:
    """(key, bytes) of everything the case fills with particles or cells."""
    dim = case["case"]["dimension"]
    out = []
    fluid = case.get("fluid")
    if fluid is not None:
        dp = fluid["spacing"]
        for i, reg in enumerate(fluid["regions"]):
            out.append((f"fluid.regions[{i}]", _lattice_count(*_box_of(reg, dim), dp) * BYTES_PER_PARTICLE))
        walls = (case.get("effects") or {}).get("particle_walls")
        for i, reg in enumerate((walls or {}).get("regions", [])):
            layers = reg.get("layers") or walls.get("layers") or 4
            lo, hi = _box_of(reg, dim)
            # a container's shell is cut from the lattice of its outer box: that is what is allocated
            count = _lattice_count(lo, hi, dp, 0.0 if reg["shape"] == "block" else layers * dp)
            out.append((f"effects.particle_walls.regions[{i}]", count * BYTES_PER_PARTICLE))
    for i, box in enumerate((case.get("granular") or {}).get("lattice", [])):
        spacing = box.get("spacing") or 2.02 * box["radius"]
        out.append((f"granular.lattice[{i}]", _lattice_count(box["box_min"], box["box_max"], spacing)
                    * BYTES_PER_PARTICLE))
    for i, w in enumerate(case.get("walls") or []):
        if w.get("spacing") is None:
            continue
        if w["shape"] in ("box", "rectangle"):
            size = np.subtract(w["hi"], w["lo"])
            surface = 2 * (size[0] * size[1] + size[1] * size[2] + size[0] * size[2]) if dim == 3 else 2 * size.sum()
        elif w["shape"] == "cylinder":
            surface = 2 * math.pi * w["radius"] * (w["height"] + w["radius"])
        else:
            surface = 4 * math.pi * w["radius"] ** 2 if dim == 3 else 2 * math.pi * w["radius"]
        cells = (2 if dim == 3 else 1) * surface / w["spacing"] ** (dim - 1)
        out.append((f"walls[{i}].spacing", cells * BYTES_PER_CELL))
    return out


def check_case(case: dict, file) -> None:
    """Refuse a case whose particles and cells would not fit in this machine's memory."""
    found = estimates(case)
    total = sum(b for _, b in found)
    memory = machine_memory()
    if total > memory:
        key, most = max(found, key=lambda kb: kb[1])
        raise CaseError(file, key, f"asks for about {most / 1e9:.3g} GB of particles or cells (the case for "
                                   f"{total / 1e9:.3g} GB at {BYTES_PER_PARTICLE} bytes a particle), more than "
                                   f"this machine's {memory / 1e9:.3g} GB: check the spacing and the sizes (m)")
