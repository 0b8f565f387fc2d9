"""Dirichlet supports from named boundary regions.

A support fixes displacement components (``"xyz"``, ``"z"``, ...) of every
degree of freedom on the facets of a named region (corner and, for quadratic
elements, mid-side nodes).  Prescribed values are zero: in base excitation the
structure is solved in the frame of its base (DESIGN.md).
"""
from __future__ import annotations

import numpy as np

AXES = "xyz"


def region_facets(mesh, name: str) -> np.ndarray:
    b = mesh.boundaries or {}
    if name not in b:
        raise KeyError(f"unknown region {name!r}; the mesh has: {', '.join(sorted(b)) or 'none'}")
    return b[name]


def fixed_dofs(basis, mesh, supports: list[dict]) -> np.ndarray:
    """Sorted global DOF indices fixed by ``supports`` [{"region": name, "fix": "xyz"}].

    Vector DOFs are interleaved (global index 3 s + c for scalar DOF s, component c).
    """
    out = [np.zeros(0, dtype=np.int64)]
    for s in supports:
        dofs = basis.get_dofs(facets=region_facets(mesh, s["region"])).all()
        out.append(dofs[np.isin(dofs % 3, [AXES.index(c) for c in s["fix"]])])
    return np.unique(np.concatenate(out))


def line_dofs(basis, predicate, fix: str) -> np.ndarray:
    """DOFs at nodes (of the basis) whose location satisfies ``predicate(x)``; used for
    a pinned (hinged) wall foot, i.e. a line of fixed nodes about which the solid wall
    can rotate."""
    sel = np.nonzero(predicate(basis.doflocs))[0]
    return sel[np.isin(sel % 3, [AXES.index(c) for c in fix])]
