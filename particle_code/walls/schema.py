"""The ``[[walls]]`` section of a case file, and building the wall mesh from it.

Each entry is one wall region (its ``name`` names the region in force probes):

    [[walls]]
    name = "tank"
    shape = "cylinder"          # box | rectangle | cylinder | sphere | circle | file | fem_interface
    radius = 0.5                # m
    height = 1.0                # m
    spacing = 0.02              # m, target edge length of the generated triangles

Generated shapes need ``spacing``; a ``file`` carries its own triangles and the
``fem_interface`` (the wet surface of the structure, received from the FEM
program at run time) has no geometry here at all.  ``domain = "outside"`` turns
a closed shape into an obstacle (normals outward, particles around it).
Walls are fixed unless something moves them: the FEM program (``fem_interface``)
or the ``wall_motion`` effect (``walls/motion.py``: translation, squeeze).
"""
from __future__ import annotations


import numpy as np

from scene.schema import Bool, CaseError, Choice, File, Float, SectionList, Text, Vector

from . import shapes
from .mesh import WallMesh

GENERATED = ("box", "rectangle", "cylinder", "sphere", "circle")
BODY_REGION = "body:"   # prefix of the region of a body's faces that the fluid sees (fluid_solid.wet_blocks)


def body_regions(mesh) -> list[int]:
    """The regions of ``mesh`` that hold a wetted body's faces (named ``BODY_REGION`` + its name)."""
    return [k for k, name in enumerate(mesh.region_names) if name.startswith(BODY_REGION)]
SHAPE_DIMENSION = {"box": 3, "cylinder": 3, "sphere": 3, "file": 3, "fem_interface": 3,
                   "rectangle": 2, "circle": 2}

_DOMAIN = Choice(default="inside", choices=("inside", "outside"),
                 doc="where the particles are: inside the shape (a tank) or outside (an obstacle)")

WALL_FIELDS = {
    "name": Text(doc="name of the wall region (used by probes and in the results)"),
    "spacing": Float(default=None, positive=True, unit="m",
                     doc="target edge length of the generated cells; required for generated shapes, "
                         "not used by file and fem_interface"),
}

WALL_VARIANTS = {
    "box": {
        "lo": Vector(length=3, unit="m", doc="lower corner"),
        "hi": Vector(length=3, unit="m", doc="upper corner"),
        "open_top": Bool(default=False, doc="leave out the top face (z = hi)"),
        "open_face": Choice(default="none", choices=("none",) + shapes.BOX_FACES,
                            doc="leave out one more face: x0 is x = lo, x1 is x = hi, ... (e.g. the face an "
                                "elastic fem_interface panel closes, so that the rigid box does not double it)"),
        "domain": _DOMAIN,
    },
    "rectangle": {
        "lo": Vector(length=2, unit="m", doc="lower corner (2D)"),
        "hi": Vector(length=2, unit="m", doc="upper corner (2D)"),
        "open_top": Bool(default=False, doc="leave out the top side (y = hi)"),
        "domain": _DOMAIN,
    },
    "cylinder": {
        "radius": Float(positive=True, unit="m", doc="radius"),
        "height": Float(positive=True, unit="m", doc="height"),
        "center": Vector(default=[0.0, 0.0], length=2, unit="m", doc="axis position (x, y)"),
        "bottom": Float(default=0.0, unit="m", doc="z of the base"),
        "base": Bool(default=True, doc="close the bottom with a flat base"),
        "roof": Bool(default=False, doc="close the top with a flat roof"),
        "domain": _DOMAIN,
    },
    "sphere": {
        "center": Vector(length=3, unit="m", doc="centre"),
        "radius": Float(positive=True, unit="m", doc="radius"),
        "domain": _DOMAIN,
    },
    "circle": {
        "center": Vector(length=2, unit="m", doc="centre (2D)"),
        "radius": Float(positive=True, unit="m", doc="radius"),
        "domain": _DOMAIN,
    },
    "file": {
        "path": File(doc="triangle surface mesh read by meshio (STL, OBJ, PLY, VTU, ...), "
                         "relative to the case file"),
        "flip_normals": Bool(default=False, doc="reverse the file's normals (they must point to the particles)"),
        "scale": Float(default=1.0, positive=True, doc="factor from file units to m"),
    },
    "fem_interface": {},
}

SECTIONS = {
    "walls": SectionList(default=[], fields=WALL_FIELDS, kind_key="shape", variants=WALL_VARIANTS,
                         doc="triangle-patch (3D) or polyline (2D) walls shared by SPH and DEM"),
}


def _smallest_size(entry: dict) -> float:
    shape = entry["shape"]
    if shape in ("box", "rectangle"):
        return float(np.min(np.subtract(entry["hi"], entry["lo"])))
    if shape == "cylinder":
        return min(entry["radius"], entry["height"])
    return entry["radius"]


def check_case(case: dict, file) -> None:
    """Cross-field checks of ``[[walls]]``; raises ``CaseError(file, "walls[i].key", message)``."""
    walls = case.get("walls") or []
    dim = case.get("case", {}).get("dimension", 3)
    seen: dict[str, int] = {}
    n_fem = 0
    for i, w in enumerate(walls):
        key = f"walls[{i}]"
        shape = w["shape"]
        if w["name"] in seen:
            raise CaseError(file, f"{key}.name", f"{w['name']!r} is already the name of walls[{seen[w['name']]}]; "
                                                 "wall names must be unique")
        seen[w["name"]] = i
        need = SHAPE_DIMENSION[shape]
        if need != dim:
            other = {"box": "rectangle", "sphere": "circle", "cylinder": "circle",
                     "rectangle": "box", "circle": "sphere or cylinder"}.get(shape)
            hint = f' (use "{other}")' if other else ""
            raise CaseError(file, f"{key}.shape", f'"{shape}" is a {need}D shape but case.dimension = {dim}{hint}')
        if shape in GENERATED:
            if w["spacing"] is None:
                raise CaseError(file, f"{key}.spacing", f'missing; required for shape "{shape}" '
                                                        "(target edge length in m)")
            if shape in ("box", "rectangle"):
                lo, hi = np.asarray(w["lo"]), np.asarray(w["hi"])
                if np.any(hi <= lo):
                    raise CaseError(file, f"{key}.hi", f"got {w['hi']}; every component must exceed lo = {w['lo']}")
            if w["spacing"] > _smallest_size(w):
                raise CaseError(file, f"{key}.spacing", f"got {w['spacing']:g} m; larger than the shape's smallest "
                                                        f"size {_smallest_size(w):g} m")
        elif w["spacing"] is not None:
            what = "the file's triangles" if shape == "file" else "the FEM mesh"
            raise CaseError(file, f"{key}.spacing", f'not used with shape "{shape}" ({what} define the cells); remove it')
        if shape == "fem_interface":
            n_fem += 1
            if n_fem > 1:
                raise CaseError(file, f"{key}.shape", 'only one wall may be the "fem_interface"')
            if case.get("structure") is None:
                raise CaseError(file, f"{key}.shape", '"fem_interface" needs a [structure] section '
                                                      "(the FEM program sends this wall)")
        if shape == "file":
            try:
                mesh = shapes.from_file(w["path"], flip_normals=w["flip_normals"], scale=w["scale"])
            except ValueError as err:
                raise CaseError(file, f"{key}.path", str(err)) from None
            _check_file_mesh(mesh, walls, f"{key}.path", file)


def _check_file_mesh(mesh: WallMesh, walls: list, key: str, file) -> None:
    """A file's triangles: none degenerate, and closed (but for an open top) when the file is the
    case's only container."""
    size = float(np.ptp(mesh.vertices, axis=0).max())
    flat = np.flatnonzero(mesh.cell_area <= 1e-12 * size * size)
    if len(flat):
        corner = np.round(mesh.vertices[mesh.cells[flat[0], 0]], 6).tolist()
        raise CaseError(file, key, f"{len(flat)} degenerate triangles (zero area; the first has a corner at "
                                   f"{corner} m): the normal and the distance are undefined there; clean the mesh")
    if all(w["shape"] == "file" for w in walls):
        top = mesh.vertices[:, 2].max() - 1e-9 * size
        rim = mesh.edges[mesh.edge_cell_count == 1]
        below = rim[(mesh.vertices[rim, 2] < top).any(axis=1)]
        if len(below):
            at = np.round(mesh.vertices[below[0]].mean(axis=0), 6).tolist()
            raise CaseError(file, key, f"the surface is not closed: {len(below)} edges below its top belong to one "
                                       f"triangle only (a hole, e.g. at {at} m); only the top may be open when "
                                       "the file is the case's container")


def _entry_mesh(w: dict) -> WallMesh | None:
    shape, name = w["shape"], w["name"]
    inward = w.get("domain", "inside") == "inside"
    sp = w["spacing"]
    if shape == "box":
        return shapes.box(w["lo"], w["hi"], sp, open_top=w["open_top"], inward=inward, region=name,
                          open_faces=() if w["open_face"] == "none" else (w["open_face"],))
    if shape == "rectangle":
        return shapes.rectangle(w["lo"], w["hi"], sp, open_top=w["open_top"], inward=inward, region=name)
    if shape == "cylinder":
        return shapes.cylinder(w["radius"], w["height"], sp, base=w["base"], roof=w["roof"],
                               center=w["center"], z0=w["bottom"], inward=inward, region=name)
    if shape == "sphere":
        return shapes.sphere(w["center"], w["radius"], sp, inward=inward, region=name)
    if shape == "circle":
        return shapes.circle(w["center"], w["radius"], sp, inward=inward, region=name)
    if shape == "file":
        return shapes.from_file(w["path"], flip_normals=w["flip_normals"], scale=w["scale"], region=name)
    return None  # fem_interface: supplied at run time


def build_walls(case: dict, fem_surface=None, bodies=()) -> WallMesh:
    """The merged wall mesh of a checked case; region i is ``walls[i].name``.

    ``fem_surface`` = (vertices (V, 3) m, triangles (T, 3)) of the FEM wet
    surface, ordered so that the normals point into the fluid; without it the
    fem_interface region is present by name but has no cells yet.  ``bodies``:
    further meshes of one region each (the wetted blocks' faces,
    ``fluid_solid.wet_blocks``), after the entries' regions.
    """
    walls = case.get("walls") or []
    dim = case.get("case", {}).get("dimension", 3)
    names = [w["name"] for w in walls] + [m.region_names[0] for m in bodies]
    parts = []
    for w in walls:
        m = _entry_mesh(w)
        if m is None and fem_surface is not None:
            m = WallMesh(fem_surface[0], fem_surface[1], region_names=[w["name"]])
        if m is not None:
            parts.append(m)
    parts += list(bodies)
    if not parts:
        return WallMesh(np.zeros((0, dim)), np.zeros((0, dim), dtype=np.int64), region_names=names or ["wall"])
    merged = shapes.merge(parts)
    # region index = entry index, also for entries without cells (stable for probes)
    remap = np.array([names.index(n) for n in merged.region_names], dtype=np.int32)
    return WallMesh(merged.vertices, merged.cells, merged.vertex_velocity, remap[merged.cell_region], names)
