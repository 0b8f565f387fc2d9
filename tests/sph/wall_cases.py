"""Helpers of the wall-weight tests: load a case (its [[walls]] included), measure hydrostatics."""
from __future__ import annotations

import math
import types

import numpy as np


def sheet_state(x, mesh, h, dp, kernel):
    """A minimal state for ``wall_sheets.locate_sheets`` and ``wall_weight.update_sheets``: fluid
    positions ``x`` (N, dim) m, the wall ``mesh``, the SPH constants h and dp (m), ``kernel``'s name."""
    from particle_code.fields import ParticleSet
    from particle_code.pass_record import PassRecord
    from particle_code.sph.kernels import KERNELS
    from particle_code.sph.wall_sheets import sheet_fields

    n, dim = x.shape
    f = ParticleSet("fluid", n, dim)
    f.set("position", x)
    f.allocate(sheet_fields(dim))
    kern = KERNELS[kernel]
    fl = types.SimpleNamespace(h=h, dp=dp, kernel=kern, dim=dim, support=kern.support(h))
    return types.SimpleNamespace(fluid=f, walls=mesh, steps=0, sph=types.SimpleNamespace(fl=fl),
                                 pass_record=PassRecord())


def simulation(path, overrides=()):
    """The particle program's simulation of ``path``, walls built from its ``[[walls]]``."""
    import particle_code.catalogue  # noqa: F401  (registers the effects)
    from particle_code.program import Simulation

    return Simulation.from_file(path, list(overrides))


def wall_force_on_fluid(state):
    """Total force (N) of the wall terms on the fluid this step (pressure, viscous, repulsion)."""
    return state.wall_sph.force.sum(axis=(0, 1))


def vertical_reaction(state):
    """Total vertical force (N) of the fluid on all wall vertices this step (positive down)."""
    return -float(state.wall_loads.force[:, -1].sum())


def fill_depth(sim):
    """The depth (m) holding the water's volume N dp^3 over the plan area of the case's first fill
    region (a box or an upright cylinder): the rest depth of a column that settled."""
    region = sim.case["fluid"]["regions"][0]
    if region["shape"] == "cylinder":
        area = math.pi * region["radius"] ** 2
    else:
        area = float(np.prod(np.subtract(region["max"], region["min"])[:2]))
    return sim.state.fluid.count * sim.state.sph.fl.dp ** 3 / area


def inside_cylinder(state, radius):
    """Every fluid particle inside the upright tank of ``radius`` (m) about the z axis and above its floor z = 0."""
    x = state.fluid["position"]
    return bool(np.all((np.hypot(x[:, 0], x[:, 1]) < radius) & (x[:, 2] > 0.0)))


def hydrostatic_errors(state, H, depth_min):
    """(pressure L2 error / (rho0 g H) over particles deeper than depth_min, max speed / sqrt(g H))."""
    f = state.fluid
    fl = state.sph.fl
    g = float(np.linalg.norm(fl.gravity))
    z = f["position"][:, -1]
    deep = (H - z) > depth_min
    p_ref = fl.rho0 * g * (H - z[deep])
    err = math.sqrt(np.mean((f["pressure"][deep] - p_ref) ** 2)) / (fl.rho0 * g * H)
    vmax = float(np.sqrt((f["velocity"] ** 2).sum(axis=1)).max())
    return err, vmax / math.sqrt(g * H)
