"""Particle-side sections of a case file, gathered from the effect families.

``sph/schema.py`` declares ``[fluid]``, ``dem/schema.py`` declares ``[granular]``
(and rigid bodies), ``walls/schema.py`` declares ``[[walls]]``; each family also
declares the probe kinds it offers.  ``[[probes]]`` is one list whose ``kind``
selects among them.  ``PART`` is the program's entry in ``scene.parts``.
"""
from __future__ import annotations

from scene.parts import Part
from scene.schema import CaseError, SectionList, Text

from . import containment, probes, sizes, watch
from .dem import schema as dem
from .sph import schema as sph
from .walls import motion as wall_motion
from .walls import schema as walls

PROBE_VARIANTS = {**sph.PROBES, **dem.PROBES, **probes.PROBES}

SECTIONS = {
    **sph.SECTIONS,
    **dem.SECTIONS,
    **walls.SECTIONS,
    **watch.SECTIONS,
    "probes": SectionList(default=[], kind_key="kind", variants=PROBE_VARIANTS,
                          fields={"name": Text(doc="dataset name in timeseries.h5")},
                          doc="monitored quantities written to timeseries.h5"),
}


def has_particles(case: dict) -> bool:
    return case.get("fluid") is not None or case.get("granular") is not None


def loads_interface(case: dict) -> bool:
    """Whether the particle program has work: particles, or a prescribed load on the interface."""
    return has_particles(case) or "prescribed_load" in case["effects"]


def check_case(case: dict, file: str | None) -> None:
    for family in (sph, dem, walls, wall_motion):
        family.check_case(case, file)
    sizes.check_case(case, file)
    containment.check_case(case, file)
    names = [p["name"] for p in case["probes"]]
    walls_named = [w["name"] for w in case.get("walls") or []]
    for i, p in enumerate(case["probes"]):
        for family, section in ((sph.PROBES, "fluid"), (dem.PROBES, "granular")):
            if p["kind"] in family and case.get(section) is None:
                raise CaseError(file, f"probes[{i}].kind", f"\"{p['kind']}\" samples the [{section}], which the "
                                                           "case does not have")
        if names.index(p["name"]) != i:
            raise CaseError(file, f"probes[{i}].name", f"probe name {p['name']!r} is used twice")
        if p["kind"] == "overflow" and "overflow" not in case["effects"]:
            raise CaseError(file, f"probes[{i}].kind", "\"overflow\" records what effect overflow removes; "
                                                       "the case has no [effects.overflow]")
        if p["kind"] == "pressure_solve" and "projection" not in case["effects"]:
            raise CaseError(file, f"probes[{i}].kind", "\"pressure_solve\" records the solves of effect "
                                                       "projection, which is off")
        if p["kind"] == "energy_budget" and "overflow" in case["effects"]:
            raise CaseError(file, f"probes[{i}].kind", "the energy budget assumes the fluid keeps its mass; "
                                                       "effect overflow takes fluid out of the run")
        if p["kind"] in ("wall_force", "wall_pressure_map", "wall_pressure") and p["wall"] is not None and p["wall"] not in walls_named:
            raise CaseError(file, f"probes[{i}].wall",
                            f"unknown wall {p['wall']!r}; [[walls]] names: {', '.join(walls_named) or 'none'}")
    impacts = case["output"]["impacts"]
    if impacts is not None:
        kinds = {p["name"]: p["kind"] for p in case["probes"]}
        if kinds.get(impacts["probe"]) != "wall_pressure_map":
            maps = [n for n, k in kinds.items() if k == "wall_pressure_map"]
            raise CaseError(file, "output.impacts.probe", f"{impacts['probe']!r} is not a probe of kind "
                            f"\"wall_pressure_map\"; those are: {', '.join(maps) or 'none'}")


PART = Part(name="particle", order=0, sections=SECTIONS, check_case=check_case, catalogue="particle_code.catalogue",
            program="particle_code", has_work=loads_interface)
