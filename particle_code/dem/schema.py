"""The ``[granular]`` case section, the DEM probe kinds and the cross-field checks.

``[granular]`` declares the materials and where the grains come from:

- ``[[granular.materials]]``: name, density and the contact-law parameters;
- ``[[granular.spheres]]``: single spheres; ``[[granular.lattice]]``: a box filled
  on a cubic lattice; ``[[granular.packing]]``: a packing file written by
  ``particle_code.dem.packing`` (a sand bed made once, used by many cases);
- ``[[granular.clumps]]``: rigid clumps of spheres (Tanaka et al.): explicit
  members or a drop-weight shape; ``[[granular.blocks]]``: rigid polyhedral blocks
  of triangle faces.

DEM is 3D only.  Units SI.
"""
from __future__ import annotations

import numpy as np

from scene.schema import (CaseError, Choice, File, Float, Int, Section, SectionList, Text,
                          Vector)

MATERIAL = {
    "name": Text(doc="name the sources refer to"),
    "density": Float(positive=True, unit="kg/m^3", doc="solid density"),
    "normal_stiffness": Float(default=None, positive=True, unit="N/m",
                              doc="linear law: normal spring k_n of a like pair (needed by linear_spring_dashpot)"),
    "tangential_stiffness_ratio": Float(default=2.0 / 7.0, positive=True,
                                        doc="linear law: k_t / k_n (2/7 gives equal normal and tangential periods)"),
    "young_modulus": Float(default=None, positive=True, unit="Pa",
                           doc="Hertz-Mindlin: Young's modulus (needed by hertz_mindlin)"),
    "poisson_ratio": Float(default=0.3, min=0.0, max=0.5, doc="Hertz-Mindlin: Poisson's ratio"),
    "restitution": Float(default=0.5, positive=True, max=1.0,
                         doc="normal coefficient of restitution; sets the damping"),
    "friction": Float(default=0.5, min=0.0, doc="Coulomb sliding friction coefficient"),
    "rolling_friction": Float(default=0.0, min=0.0,
                              doc="rolling resistance coefficient (used by rolling_resistance)"),
}

_KINEMATICS = {
    "velocity": Vector(default=[0.0, 0.0, 0.0], length=3, unit="m/s", doc="initial velocity"),
    "angular_velocity": Vector(default=[0.0, 0.0, 0.0], length=3, unit="rad/s",
                               doc="initial angular velocity (world frame)"),
}

SPHERE = {
    "position": Vector(length=3, unit="m", doc="centre"),
    "radius": Float(positive=True, unit="m"),
    "material": Text(doc="a material name"),
    **_KINEMATICS,
}

LATTICE = {
    "box_min": Vector(length=3, unit="m", doc="lower corner of the filled box"),
    "box_max": Vector(length=3, unit="m", doc="upper corner"),
    "radius": Float(positive=True, unit="m"),
    "spacing": Float(default=None, positive=True, unit="m", doc="lattice spacing; default 2.02 radius"),
    "jitter": Float(default=0.0, min=0.0, max=0.5, doc="random offset of each sphere, fraction of the gap"),
    "radius_spread": Float(default=0.0, min=0.0, max=0.5,
                           doc="radii uniform in radius*(1 +- spread) (a size distribution)"),
    "seed": Int(default=0, min=0),
    "material": Text(doc="a material name"),
    **_KINEMATICS,
}

PACKING = {
    "file": File(suffixes=(".npz", ".h5", ".hdf5"), doc="packing written by particle_code.dem.packing"),
    "material": Text(doc="a material name for every sphere of the file"),
    "offset": Vector(default=[0.0, 0.0, 0.0], length=3, unit="m", doc="shift applied to the file's positions"),
    "below": Float(default=None, unit="m", doc="keep only spheres whose top is below this height"),
}

MEMBER = {
    "offset": Vector(length=3, unit="m", doc="member centre relative to the clump position"),
    "radius": Float(positive=True, unit="m"),
}

_BODY = {
    "position": Vector(length=3, unit="m", doc="reference point of the shape (its origin)"),
    "orientation": Vector(default=[1.0, 0.0, 0.0, 0.0], length=4,
                          doc="unit quaternion (w, x, y, z) rotating the shape into the world"),
    "material": Text(doc="a material name (density and contact parameters)"),
    "mass": Float(default=None, positive=True, unit="kg",
                  doc="total mass; default density times the volume; inertia scales with it"),
    "name": Text(default=None, doc="name for probes; default clump<i> / block<i>"),
    **_KINEMATICS,
}

CLUMP = {
    **_BODY,
    "shape": Choice(default="members", choices=("members", "flat_cylinder", "round_bottom"),
                    doc="members: the listed spheres; flat_cylinder / round_bottom: a drop weight of "
                        "radius size_radius and height size_height filled with spheres of member_radius"),
    "members": SectionList(default=[], fields=MEMBER, doc="the spheres (shape = members)"),
    "size_radius": Float(default=None, positive=True, unit="m", doc="drop-weight radius"),
    "size_height": Float(default=None, positive=True, unit="m", doc="drop-weight height"),
    "member_radius": Float(default=None, positive=True, unit="m", doc="radius of the filling spheres"),
    "voxels": Int(default=48, min=8, max=400,
                  doc="voxels along the longest axis for the mass properties of the union of members"),
}

BLOCK = {
    **_BODY,
    "shape": Choice(default="box", choices=("box", "mesh"),
                    doc="box of edge lengths size, or the closed triangle mesh vertices/faces"),
    "size": Vector(default=None, length=3, unit="m", doc="box edge lengths (shape = box)"),
    "vertices": Vector(default=None, min_length=12, unit="m",
                       doc="flat list x0, y0, z0, x1, ... (shape = mesh), relative to position"),
    "faces": Vector(default=None, min_length=12,
                    doc="flat list of vertex indices, three per triangle, outward normals (right hand)"),
    "vertex_radius": Float(default=None, positive=True, unit="m",
                           doc="radius of the rounded corners that touch walls and other blocks; "
                               "default 2 % of the smallest extent"),
}

GRANULAR = {
    "materials": SectionList(fields=MATERIAL, doc="granular materials"),
    "spheres": SectionList(default=[], fields=SPHERE, doc="single spheres"),
    "lattice": SectionList(default=[], fields=LATTICE, doc="boxes filled with spheres on a lattice"),
    "packing": SectionList(default=[], fields=PACKING, doc="packings read from files"),
    "clumps": SectionList(default=[], fields=CLUMP, doc="rigid clumps of spheres"),
    "blocks": SectionList(default=[], fields=BLOCK, doc="rigid polyhedral blocks"),
    "skin": Float(default=0.2, positive=True, max=2.0,
                  doc="Verlet skin of the pair list, fraction of the smallest radius"),
}

SECTIONS = {"granular": Section(optional=True, fields=GRANULAR, doc="DEM grains and rigid bodies")}

PROBES = {
    "body_force": {"body": Text(doc="name of a clump or block"),
                   "quantity": Choice(default="contact_force",
                                      choices=("contact_force", "position", "velocity", "torque",
                                               "orientation"),
                                      doc="contact force (N) on the body, or its centre position / velocity, "
                                          "or its contact torque (N m), or its attitude quaternion (w, x, y, z) "
                                          "of the principal frame")},
    "sphere": {"sphere": Int(min=0, doc="index of the sphere in [[granular.spheres]]"),
               "quantity": Choice(default="velocity", choices=("position", "velocity", "angular_velocity", "force"),
                                  doc="centre position (m), velocity (m/s), angular velocity (rad/s), or the "
                                      "force on it this step (N)")},
    "granular_energy": {},
}

CONTACT_MODELS = ("linear_spring_dashpot", "hertz_mindlin")


def body_names(g: dict) -> list[str]:
    names = [c["name"] or f"clump{i}" for i, c in enumerate(g["clumps"])]
    names += [b["name"] or f"block{i}" for i, b in enumerate(g["blocks"])]
    return names


def check_case(case: dict, file) -> None:
    """Cross-field checks of [granular] and of the DEM effects and probes (raise CaseError)."""
    g = case.get("granular")
    effects = case.get("effects", {})
    dem_effects = [n for n in effects if n in CONTACT_MODELS + (
        "rolling_resistance", "sphere_wall_contact", "dem_integrator", "grain_neighbours", "block_contact")]
    if g is None:
        if dem_effects:
            raise CaseError(file, f"effects.{dem_effects[0]}", "needs a [granular] section")
        return
    if case["case"]["dimension"] != 3:
        raise CaseError(file, "case.dimension", "DEM ([granular]) runs in 3D only; set dimension = 3")
    names = [m["name"] for m in g["materials"]]
    if not names:
        raise CaseError(file, "granular.materials", "at least one [[granular.materials]] is needed")
    for i, n in enumerate(names):
        if names.index(n) != i:
            raise CaseError(file, f"granular.materials[{i}].name", f"material {n!r} is defined twice")
    mats = {m["name"]: m for m in g["materials"]}
    for section in ("spheres", "lattice", "packing", "clumps", "blocks"):
        for i, item in enumerate(g[section]):
            if item["material"] not in mats:
                raise CaseError(file, f"granular.{section}[{i}].material",
                                f"unknown material {item['material']!r}; defined: {', '.join(names)}")
    for i, item in enumerate(g["lattice"]):
        if any(a >= b for a, b in zip(item["box_min"], item["box_max"])):
            raise CaseError(file, f"granular.lattice[{i}].box_max", "must exceed box_min in every axis")
    for i, c in enumerate(g["clumps"]):
        key = f"granular.clumps[{i}]"
        if c["shape"] == "members" and not c["members"]:
            raise CaseError(file, f"{key}.members", "shape = \"members\" needs at least one [[...members]]")
        if c["shape"] != "members":
            for k in ("size_radius", "size_height", "member_radius"):
                if c[k] is None:
                    raise CaseError(file, f"{key}.{k}", f"shape = {c['shape']!r} needs {k}")
        _check_quaternion(c["orientation"], file, f"{key}.orientation")
    for i, b in enumerate(g["blocks"]):
        key = f"granular.blocks[{i}]"
        if b["shape"] == "box" and b["size"] is None:
            raise CaseError(file, f"{key}.size", "shape = \"box\" needs size = [lx, ly, lz]")
        if b["shape"] == "mesh":
            if b["vertices"] is None or b["faces"] is None:
                raise CaseError(file, f"{key}.vertices", "shape = \"mesh\" needs vertices and faces")
            if len(b["vertices"]) % 3 or len(b["faces"]) % 3:
                raise CaseError(file, f"{key}.faces", "vertices and faces need three numbers per entry")
            nv = len(b["vertices"]) // 3
            if any(f != int(f) or not 0 <= f < nv for f in b["faces"]):
                raise CaseError(file, f"{key}.faces", f"face indices must be integers in [0, {nv})")
            above = _convexity_defect(b["vertices"], b["faces"])
            if above > 0.0:
                raise CaseError(file, f"{key}.vertices",
                                f"the block is not convex (a vertex {above:.3g} m outside the plane of a face "
                                "with outward normal): its rounded corners and its contacts with wall edges "
                                "assume a convex block; split it into convex blocks")
        _check_quaternion(b["orientation"], file, f"{key}.orientation")
    bnames = body_names(g)
    for i, n in enumerate(bnames):
        if bnames.index(n) != i:
            raise CaseError(file, "granular", f"rigid body name {n!r} is used twice")
    # Effect combinations that the registry's requires/excludes cannot express.
    on_models = [m for m in CONTACT_MODELS if m in effects]
    need_k = {"linear_spring_dashpot": "normal_stiffness", "hertz_mindlin": "young_modulus"}
    for model in on_models:
        for i, m in enumerate(g["materials"]):
            if m[need_k[model]] is None:
                raise CaseError(file, f"granular.materials[{i}].{need_k[model]}",
                                f"effect {model} needs {need_k[model]} for every material")
    names_on = list(effects)
    if "rolling_resistance" in effects and on_models and names_on.index("rolling_resistance") < names_on.index(
            on_models[0]):
        raise CaseError(file, "effects.rolling_resistance",
                        f"must come after [effects.{on_models[0]}] (it uses this step's normal forces)")
    for w in ("sphere_wall_contact",):
        if "rolling_resistance" in effects and w in effects and names_on.index("rolling_resistance") < \
                names_on.index(w):
            raise CaseError(file, "effects.rolling_resistance",
                            f"must come after [effects.{w}] (it uses this step's wall contacts)")
    for name in ("rolling_resistance", "sphere_wall_contact", "block_contact"):
        if name in effects and not on_models:
            raise CaseError(file, f"effects.{name}",
                            "needs a contact law: add [effects.linear_spring_dashpot] or [effects.hertz_mindlin]")
    if "sphere_wall_contact" in effects and not case.get("walls"):
        raise CaseError(file, "effects.sphere_wall_contact", "needs at least one [[walls]] entry")
    if g["blocks"] and on_models and "block_contact" not in effects:
        raise CaseError(file, "effects.block_contact",
                        "the case has [[granular.blocks]]: add [effects.block_contact] so their faces touch spheres")
    for i, p in enumerate(case.get("probes", [])):
        if p["kind"] == "body_force" and p["body"] not in bnames:
            raise CaseError(file, f"probes[{i}].body",
                            f"unknown rigid body {p['body']!r}; defined: {', '.join(bnames) or 'none'}")
        if p["kind"] == "sphere" and p["sphere"] >= len(g["spheres"]):
            raise CaseError(file, f"probes[{i}].sphere",
                            f"sphere {p['sphere']} does not exist: the case has {len(g['spheres'])} "
                            "[[granular.spheres]]")
        if p["kind"] in PROBES and "dem_integrator" not in effects:
            raise CaseError(file, f"probes[{i}].kind", f"probe {p['kind']!r} needs the DEM ([effects.dem_integrator])")


def _convexity_defect(vertices, faces) -> float:
    """The largest distance (m) of a vertex outside the plane of a face (outward normals, right hand),
    beyond 1e-9 of the block's size; 0 for a convex block."""
    from ..walls.geometry import cell_normals_and_areas

    v = np.asarray(vertices, float).reshape(-1, 3)
    f = np.asarray(faces, float).reshape(-1, 3).astype(np.int64)
    n, _ = cell_normals_and_areas(v, f)
    out = np.einsum("fj,vfj->vf", n, v[:, None, :] - v[f[:, 0]][None, :, :]).max()
    size = float(np.ptp(v, axis=0).max())
    return float(out) if out > 1e-9 * size else 0.0


def _check_quaternion(q, file, key):
    n = sum(x * x for x in q) ** 0.5
    if abs(n - 1.0) > 1e-6:
        raise CaseError(file, key, f"got a quaternion of norm {n:.6g}; expected a unit quaternion (w, x, y, z)")


__all__ = ["SECTIONS", "PROBES", "check_case"]
