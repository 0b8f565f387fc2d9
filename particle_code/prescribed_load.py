"""A prescribed pressure field on the coupling interface (a verification partner).

Engineers load a structural model with a known pressure to check it before the
fluid is added: ``[effects.prescribed_load]`` applies p(x) on the interface
patches and the forces go to the structure through the real coupling protocol.

On each patch triangle the pressure is taken linear between its vertex values
(exact for a hydrostatic field on a submerged triangle); the consistent vertex
loads of a linear pressure on a flat triangle of area A and unit normal n (into
the fluid) are F_i = -n A/12 (2 p_i + p_j + p_k), which sum to the exact
resultant -n A p_mean and give its exact moment.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from scene.effects import Effect, register
from scene.schema import Choice, Float


@njit(cache=True)
def pressure_triangle_loads(vertices, triangles, vertex_pressure, out):
    """Add the consistent vertex loads (N) of a piecewise-linear pressure (Pa) into ``out`` (T, 3, 3)."""
    for t in range(triangles.shape[0]):
        i, j, k = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        e1 = vertices[j] - vertices[i]
        e2 = vertices[k] - vertices[i]
        # (e1 x e2)/2 = A n, n into the fluid; the fluid pushes the structure along -n
        an0 = 0.5 * (e1[1] * e2[2] - e1[2] * e2[1])
        an1 = 0.5 * (e1[2] * e2[0] - e1[0] * e2[2])
        an2 = 0.5 * (e1[0] * e2[1] - e1[1] * e2[0])
        pi, pj, pk = vertex_pressure[i], vertex_pressure[j], vertex_pressure[k]
        w = (2 * pi + pj + pk, pi + 2 * pj + pk, pi + pj + 2 * pk)
        for a in range(3):
            out[t, a, 0] -= an0 * w[a] / 12.0
            out[t, a, 1] -= an1 * w[a] / 12.0
            out[t, a, 2] -= an2 * w[a] / 12.0


def field_pressure(params: dict, points: np.ndarray) -> np.ndarray:
    """p (Pa) of the prescribed field at ``points`` (V, 3); zero above a hydrostatic surface."""
    if params["field"] == "uniform":
        return np.full(len(points), params["pressure"])
    depth = params["surface_level"] - points[:, 2]
    return params["specific_weight"] * np.maximum(depth, 0.0)


@register
class PrescribedLoad(Effect):
    """Pressure on the interface patches: hydrostatic gamma (d - z)^+ or uniform, fixed in time."""

    name = "prescribed_load"
    phase = "forces"
    needs = ("coupling",)
    parameters = {
        "field": Choice(default="hydrostatic", choices=("hydrostatic", "uniform"),
                        doc="hydrostatic: p = specific_weight (surface_level - z) below the surface; uniform: p"),
        "specific_weight": Float(default=9810.0, positive=True, unit="N/m^3", doc="gamma = rho g"),
        "surface_level": Float(default=0.0, unit="m", doc="z of the free surface (hydrostatic)"),
        "pressure": Float(default=0.0, unit="Pa", doc="the pressure of a uniform field"),
        "follow_motion": Choice(default="no", choices=("no", "yes"),
                                doc="yes: evaluate on the deformed patches (follower load)"),
    }

    def run(self, state, t, dt):
        patches = state.interface
        points = patches.vertices if self.params["follow_motion"] == "yes" else patches.reference
        p = field_pressure(self.params, points)
        pressure_triangle_loads(points, patches.owned_triangles, p, patches.triangle_load)
