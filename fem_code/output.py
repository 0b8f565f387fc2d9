"""Field output through meshio (.vtu files ParaView opens) and monitored quantities.

Fields: displacement and velocity (m, m/s) at the mesh vertices (the corner
nodes; mid-side values of quadratic elements are not written), and the von
Mises stress sigma_v = sqrt(3/2 s:s) (Pa, s the stress deviator) averaged over
each element's quadrature points, as cell data.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .material import von_mises


def element_von_mises(model, u: np.ndarray) -> np.ndarray:
    """Mean von Mises stress per element (Pa)."""
    lam, mu = model.material.lame
    g = model.basis.interpolate(u).grad            # (3, 3, nel, nqp)
    eps = 0.5 * (g + np.transpose(g, (1, 0, 2, 3)))
    tr = eps[0, 0] + eps[1, 1] + eps[2, 2]
    sig = 2 * mu * eps
    for i in range(3):
        sig[i, i] += lam * tr
    vm = von_mises(sig)
    w = model.basis.dx
    return (vm * w).sum(axis=1) / w.sum(axis=1)


def write_fields(path: Path, model, u: np.ndarray, v: np.ndarray | None = None) -> None:
    """Write a .vtu with point data displacement, velocity and cell data von_mises."""
    import meshio
    from skfem.io.meshio import to_meshio

    point = {"displacement": model.vertex_field(u)}
    if v is not None:
        point["velocity"] = model.vertex_field(v)
    m = to_meshio(model.mesh, point_data=point, encode_cell_data=False)
    m.cell_data["von_mises"] = [element_von_mises(model, u)]
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    meshio.write(str(path), m)


def monitor_values(model, u: np.ndarray, v: np.ndarray) -> dict:
    """{name_displacement: (3,), name_velocity: (3,)} at the monitored vertices."""
    U, V = model.vertex_field(u), model.vertex_field(v)
    out = {}
    for name, k in model.monitors.items():
        out[f"{name}_displacement"] = U[k]
        out[f"{name}_velocity"] = V[k]
    return out
