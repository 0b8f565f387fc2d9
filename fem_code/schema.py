"""The ``[structure]`` section of a case file: geometry, mesh, material, supports,
loads, monitored points, time integration and damping of the structural program.

Cross-field checks (what a geometry kind needs, region names, damping given
twice) are in ``check_case``; they raise ``CaseError`` naming the dotted key.
``PART`` is the program's entry in ``scene.parts``.
"""
from __future__ import annotations

from scene.parts import Part
from scene.schema import (Bool, CaseError, Choice, File, Float, Int, Section, SectionList,
                          Text, Vector)

KINDS = ("cylindrical_tank", "plate", "cantilever", "mesh_file")
FIX = ("xyz", "x", "y", "z", "xy", "xz", "yz")

# keys of [structure.geometry] each kind needs (N) and may use (U)
_NEEDS = {
    "cylindrical_tank": ("radius", "height", "wall_thickness"),
    "plate": ("length", "width", "thickness"),
    "cantilever": ("length", "width", "thickness"),
    "mesh_file": ("file",),
}
_USES = {
    "cylindrical_tank": ("base_thickness", "roof", "roof_thickness", "base", "sector"),
    "plate": (), "cantilever": (), "mesh_file": ("regions",),
}

GEOMETRY = {
    "kind": Choice(choices=KINDS, doc="cylindrical_tank: upright tank (wall, base plate, roof); "
                   "plate: flat plate or wall panel [0,L]x[0,W]x[0,t] (regions: edges = the four edge faces, "
                   "wetted = top); cantilever: box beam along x "
                   "clamped at x = 0 (height along z given as thickness); mesh_file: a tetra/hexa mesh meshio reads"),
    "radius": Float(default=None, positive=True, unit="m", doc="tank: inner radius R of the wall"),
    "height": Float(default=None, positive=True, unit="m", doc="tank: wall height H above the base plate"),
    "wall_thickness": Float(default=None, positive=True, unit="m", doc="tank: wall thickness t"),
    "base_thickness": Float(default=None, min=0.0, unit="m",
                            doc="tank: base plate thickness (0: no plate, the wall foot is the support)"),
    "roof": Choice(default=None, choices=("open", "fixed"), doc="tank: open top or a fixed flat roof plate"),
    "roof_thickness": Float(default=None, positive=True, unit="m", doc="tank: roof plate thickness (fixed roof)"),
    "base": Choice(default=None, choices=("clamped", "pinned"),
                   doc="tank: clamped (bottom face fixed) or pinned (mid-thickness ring of the wall foot "
                       "fixed, the base plate underside held vertically)"),
    "sector": Choice(default=None, choices=("quarter", "half", "full"),
                     doc="tank: model 90 deg (symmetry planes x = 0, y = 0), 180 deg (plane y = 0) or 360 deg"),
    "length": Float(default=None, positive=True, unit="m", doc="plate/cantilever: length along x"),
    "width": Float(default=None, positive=True, unit="m", doc="plate/cantilever: width along y"),
    "thickness": Float(default=None, positive=True, unit="m", doc="plate/cantilever: size along z"),
    "file": File(default=None, suffixes=(".msh", ".vtu", ".vtk", ".xdmf", ".med", ".inp"),
                 doc="mesh_file: the mesh; its named facet groups become regions"),
    "regions": SectionList(default=[], doc="mesh_file: extra plane regions (boundary facets on a plane)", fields={
        "name": Text(doc="region name"),
        "axis": Choice(choices=("x", "y", "z"), doc="normal axis of the plane"),
        "value": Float(unit="m", doc="coordinate of the plane"),
        "tolerance": Float(default=1e-6, positive=True, unit="m", doc="distance counted as on the plane"),
    }),
}

MESH = {
    "element_order": Int(default=2, min=1, max=2,
                         doc="1: trilinear/linear, 2: quadratic (Hex2 / TetP2; needed for thin walls)"),
    "element_size": Float(default=None, positive=True, unit="m",
                          doc="tank: axial element size away from the graded ends; default 4 x the fine size"),
    "divisions": Vector(default=None, length=3, doc="plate/cantilever: elements along x, y, z"),
    "circumferential": Int(default=16, min=2, doc="tank: element intervals per 90 deg (even)"),
    "layers": Int(default=2, min=1, doc="tank: element layers through the wall thickness (>= 2 for bending)"),
    "plate_layers": Int(default=2, min=1, doc="tank: element layers through the base and roof plates"),
    "elements_per_bending_length": Int(default=4, min=1,
                                       doc="tank: elements per 0.78 sqrt(R t) at the base (and roof)"),
    "growth": Float(default=1.25, min=1.0, max=2.0, doc="tank: ratio of neighbouring axial element sizes"),
}

MATERIAL = {
    "E": Float(positive=True, unit="Pa", doc="Young's modulus"),
    "nu": Float(min=-0.99, max=0.499, doc="Poisson's ratio"),
    "density": Float(positive=True, unit="kg/m^3", doc="mass density"),
}

LOAD_VARIANTS = {
    "pressure": {"region": Text(doc="named surface"),
                 "value": Float(unit="Pa", doc="uniform pressure, positive into the solid")},
    "hydrostatic": {"region": Text(doc="named wetted surface"),
                    "specific_weight": Float(default=9810.0, positive=True, unit="N/m^3",
                                             doc="gamma = rho g of the liquid"),
                    "surface_level": Float(unit="m", doc="z of the free surface; p = gamma (z_s - z) below it")},
    "traction": {"region": Text(doc="named surface"),
                 "force": Vector(length=3, unit="N", doc="total force, spread as a uniform traction")},
    "point": {"point": Vector(length=3, unit="m", doc="location (the nearest mesh vertex takes the force)"),
              "force": Vector(length=3, unit="N", doc="force")},
}

SECTIONS = {
    "structure": Section(optional=True, doc="the structure solved by fem_code (scikit-fem)", fields={
        "geometry": Section(doc="what the structure is", fields=GEOMETRY),
        "mesh": Section(doc="discretisation", fields=MESH),
        "material": Section(doc="linear elastic isotropic material", fields=MATERIAL),
        "analysis": Choice(default="dynamic", choices=("dynamic", "static"),
                           doc="dynamic: Newmark in time; static: one solve K u = f at time.end"),
        "supports": SectionList(default=[], doc="Dirichlet supports (zero displacement, base frame)", fields={
            "region": Text(doc="named boundary region"),
            "fix": Choice(default="xyz", choices=FIX, doc="displacement components held"),
        }),
        "loads": SectionList(default=[], kind_key="kind", variants=LOAD_VARIANTS,
                             doc="prescribed loads (pressure, hydrostatic, traction, point)", fields={
                                 "ramp": Float(default=0.0, min=0.0, unit="s",
                                               doc="linear ramp time of the load (0: applied at once)")}),
        "monitors": SectionList(default=[], doc="points whose displacement and velocity go to timeseries.h5",
                                fields={"name": Text(doc="dataset name prefix"),
                                        "point": Vector(length=3, unit="m",
                                                        doc="location (nearest mesh vertex)")}),
        "newmark": Section(doc="Newmark time integration", fields={
            "beta": Float(default=0.25, positive=True, max=0.5, doc="1/4: average acceleration"),
            "gamma": Float(default=0.5, min=0.5, max=1.0, doc="1/2: no numerical damping"),
        }),
        "damping": Section(doc="Rayleigh damping C = alpha M + beta K, or from two damping ratios", fields={
            "alpha": Float(default=0.0, min=0.0, unit="1/s", doc="mass-proportional coefficient"),
            "beta": Float(default=0.0, min=0.0, unit="s", doc="stiffness-proportional coefficient"),
            "ratios": Vector(default=None, length=2, doc="damping ratios zeta_1, zeta_2 (instead of alpha, beta)"),
            "frequencies": Vector(default=None, length=2, unit="Hz", doc="frequencies of the two ratios"),
        }),
        "interface": Section(doc="the wet surface exchanged with the particle program", fields={
            "region": Text(default=None, doc="named region of the coupling interface (e.g. tank: wetted)"),
            "transfer": Choice(default="consistent", choices=("consistent", "nodal"),
                               doc="vertex forces -> load vector: consistent traction, or onto corner nodes"),
        }),
        "snapshots": Bool(default=True, doc="write displacement/velocity/von Mises .vtu files"),
        "stress_interval": Float(default=None, positive=True, unit="s",
                                 doc="coupled runs: record the largest element von Mises stress this often "
                                     "(timeseries max_von_mises); default: not recorded"),
        "response": Choice(default="elastic", choices=("elastic", "rigid"),
                           doc="elastic: the FEM program solves the structure; rigid: the particle program "
                               "runs alone against the same wet surface held fixed (the structure's "
                               "flexibility taken out, for comparison)"),
    }),
}


def check_case(case: dict, file: str | None) -> None:
    """Cross-field checks of [structure]; raises CaseError("structure.key", ...)."""
    s = case.get("structure")
    if s is None:
        return
    dim = case.get("case", {}).get("dimension", 3)
    if dim != 3:
        raise CaseError(file, "case.dimension", "a [structure] is three-dimensional; set dimension = 3")
    g = s["geometry"]
    kind = g["kind"]
    for key in _NEEDS[kind]:
        if g[key] is None:
            raise CaseError(file, f"structure.geometry.{key}", f"missing; kind = {kind!r} needs it")
    for key, value in g.items():
        if key == "kind" or key in _NEEDS[kind] or key in _USES[kind]:
            continue
        if value not in (None, []):
            raise CaseError(file, f"structure.geometry.{key}",
                            f"not used by kind = {kind!r}; allowed: {', '.join(_NEEDS[kind] + _USES[kind])}")
    if kind == "cylindrical_tank":
        if g["roof"] == "fixed" and g["roof_thickness"] is None:
            raise CaseError(file, "structure.geometry.roof_thickness", "missing; roof = \"fixed\" needs it")
        if g["roof"] != "fixed" and g["roof_thickness"] is not None:
            raise CaseError(file, "structure.geometry.roof_thickness", "given, but the roof is open")
        if s["mesh"]["circumferential"] % 2:
            raise CaseError(file, "structure.mesh.circumferential", "must be even (the O-grid of the plates)")
    if kind in ("plate", "cantilever"):
        d = s["mesh"]["divisions"]
        if d is None:
            raise CaseError(file, "structure.mesh.divisions", f"missing; kind = {kind!r} needs elements along x, y, z")
        if any(v < 1 or v != int(v) for v in d):
            raise CaseError(file, "structure.mesh.divisions", f"got {d}; expected three positive integers")
    names = set(region_names(s))
    if names:
        for i, sup in enumerate(s["supports"]):
            if sup["region"] not in names:
                raise CaseError(file, f"structure.supports[{i}].region",
                                f"unknown region {sup['region']!r}; known: {', '.join(sorted(names))}")
        for i, load in enumerate(s["loads"]):
            if "region" in load and load["region"] not in names:
                raise CaseError(file, f"structure.loads[{i}].region",
                                f"unknown region {load['region']!r}; known: {', '.join(sorted(names))}")
        r = s["interface"]["region"]
        if r is not None and r not in names:
            raise CaseError(file, "structure.interface.region", f"unknown region {r!r}; known: {', '.join(sorted(names))}")
    d = s["damping"]
    if (d["ratios"] is None) != (d["frequencies"] is None):
        raise CaseError(file, "structure.damping.ratios", "give ratios and frequencies together")
    if d["ratios"] is not None:
        if d["alpha"] or d["beta"]:
            raise CaseError(file, "structure.damping.alpha", "give either alpha/beta or ratios/frequencies")
        if d["frequencies"][0] == d["frequencies"][1] or min(d["frequencies"]) <= 0:
            raise CaseError(file, "structure.damping.frequencies", "need two different positive frequencies")
    nm = s["newmark"]
    if 2 * nm["beta"] < nm["gamma"]:
        # conditionally stable (omega_max dt <= 1 / sqrt(gamma/2 - beta)); the program does not
        # estimate the mesh's highest frequency, so such a scheme would blow up without warning
        raise CaseError(file, "structure.newmark.beta",
                        f"{nm['beta']:g} with gamma = {nm['gamma']:g} is only conditionally stable "
                        f"(2 beta < gamma); use beta >= gamma / 2 (0.25 with gamma = 0.5: average acceleration)")
    mon = [m["name"] for m in s["monitors"]]
    for i, n in enumerate(mon):
        if mon.index(n) != i:
            raise CaseError(file, f"structure.monitors[{i}].name", f"monitor name {n!r} is used twice")
    if not s["supports"] and not (kind == "cylindrical_tank") and s["analysis"] == "static":
        raise CaseError(file, "structure.supports", "a static analysis needs supports")


def region_names(s: dict) -> list[str]:
    """Region names a geometry kind provides (mesh files: known only after reading)."""
    kind = s["geometry"]["kind"]
    box = ["x0", "x1", "y0", "y1", "z0", "z1"]
    if kind == "cantilever":
        return box + ["root", "tip", "front", "back", "bottom", "top"]
    if kind == "plate":
        return box + ["bottom", "top", "edge_x0", "edge_x1", "edge_y0", "edge_y1", "edges", "wetted"]
    if kind == "cylindrical_tank":
        return ["base", "wall_foot", "wall_inner", "wall_outer", "wall_top", "base_top", "roof_bottom",
                "roof_top", "wetted", "symmetry_x", "symmetry_y"]
    return []  # mesh_file: checked when the mesh is read


def runs_structure(case: dict) -> bool:
    """Whether the structural program has work: an elastic [structure] (a rigid one is the particles' walls)."""
    return case.get("structure") is not None and case["structure"]["response"] == "elastic"


PART = Part(name="fem", order=1, sections=SECTIONS, check_case=check_case, catalogue="fem_code.catalogue",
            program="fem_code", has_work=runs_structure)
