"""Build DEM cases from Python dicts and run them with the program's ``Simulation``.

``make_case`` validates the given tables against the real schemas (core
sections, ``[granular]``, DEM probes, the effects registry) and the DEM
cross-field checks, the same as a case file; walls are given as a ``WallMesh``
and attached to the state (the ``[[walls]]`` section is the walls module's).
"""
from __future__ import annotations


from scene import effects as fx
from scene.case import CORE_SCHEMA
from scene.schema import Dynamic, SectionList, Text, _Context, validate_table
from particle_code import probes as shared_probes
from particle_code.dem import schema as dem_schema


def make_case(granular: dict, effects: dict, end: float, dt: float | None = None, probes=(), cfl=0.25,
              max_steps=None, walls=False):
    data = {"case": {"name": "dem_test", "dimension": 3},
            "time": {"end": end, "cfl": cfl, **({"dt": dt} if dt else {}),
                     **({"max_steps": max_steps} if max_steps else {})},
            "granular": granular, "effects": effects, "probes": list(probes)}
    schema = dict(CORE_SCHEMA)
    schema.update(dem_schema.SECTIONS)
    schema["probes"] = SectionList(default=[], kind_key="kind", variants={**dem_schema.PROBES, **shared_probes.PROBES},
                                   fields={"name": Text()})
    schema["effects"] = Dynamic(default={}, lookup=fx.effect_schema, names=fx.effect_names)
    ctx = _Context(file="<test>", base_dir=__import__("pathlib").Path("."), dimension=3)
    case = validate_table(data, schema, ctx)
    case["_file"] = "<test>"
    case["walls"] = [{"name": "wall"}] if walls else None
    fx.check_dependencies(case, "<test>")
    dem_schema.check_case(case, "<test>")
    case["walls"] = None
    return case


def simulation(case, mesh=None):
    from particle_code.program import Simulation

    sim = Simulation(case)
    sim.state.walls = mesh
    return sim


def material(name="m", **kw):
    out = {"name": name, "density": 2500.0, "normal_stiffness": 1e5, "restitution": 0.5, "friction": 0.5}
    out.update(kw)
    return out
