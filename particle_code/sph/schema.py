"""The ``[fluid]`` section of a case file and the SPH probe kinds.

``[fluid]`` declares the liquid: rest density, particle spacing, smoothing
length ratio, kernel (a named choice), speed of sound (or the expected maximum
speed, c0 = 10 v_max after Monaghan 1994), kinematic viscosity, periodic axes,
the initial pressure field and the regions the liquid fills initially
(``[[fluid.regions]]`` with ``shape = "box" | "rectangle" | "cylinder" |
"sphere" | "circle"``, filled with a square/cubic lattice at ``spacing``).
"""
from __future__ import annotations

import math

from scene.schema import CaseError, Choice, Float, Section, SectionList, Vector

from .kernels import KERNELS

_VELOCITY = Vector(default=None, length="dim", unit="m/s", doc="initial velocity; default at rest")

REGION_SHAPES = {
    "box": {"min": Vector(length="dim", unit="m", doc="lower corner"),
            "max": Vector(length="dim", unit="m", doc="upper corner")},
    "rectangle": {"min": Vector(length=2, unit="m", doc="lower corner (2D)"),
                  "max": Vector(length=2, unit="m", doc="upper corner (2D)")},
    "cylinder": {"base_center": Vector(length=3, unit="m", doc="centre of the bottom disc (3D)"),
                 "radius": Float(positive=True, unit="m"),
                 "height": Float(positive=True, unit="m", doc="along the vertical (last) axis")},
    "sphere": {"center": Vector(length="dim", unit="m"), "radius": Float(positive=True, unit="m")},
    "circle": {"center": Vector(length=2, unit="m"), "radius": Float(positive=True, unit="m")},
}

FLUID_FIELDS = {
    "rest_density": Float(default=1000.0, positive=True, unit="kg/m^3", doc="rho0"),
    "spacing": Float(positive=True, unit="m", doc="initial particle spacing dp"),
    "smoothing_ratio": Float(default=1.3, min=0.5, max=4.0,
                             doc="h / dp (below 0.5 a kernel support holds no neighbour at all)"),
    "kernel": Choice(default="wendland_c2", choices=tuple(KERNELS),
                     doc="smoothing kernel: Morris quintic spline (support 3h) or Wendland C2 (support 2h)"),
    "sound_speed": Float(default=None, positive=True, unit="m/s", doc="c0 of the Tait equation of state"),
    "expected_max_speed": Float(default=None, positive=True, unit="m/s",
                                doc="v_max; c0 = 10 v_max when sound_speed is not given"),
    "viscosity": Float(default=0.0, min=0.0, unit="m^2/s",
                       doc="kinematic viscosity nu (laminar_viscosity, implicit_viscosity)"),
    "initial_pressure": Choice(default="hydrostatic", choices=("hydrostatic", "zero"),
                               doc="hydrostatic: p = rho0 |g| (surface - z) per region, density from Tait"),
    "periodic_length": Vector(default=None, length="dim", unit="m",
                              doc="period per axis, 0 = not periodic (e.g. [1e-3, 0] for x-periodic)"),
    "periodic_origin": Vector(default=None, length="dim", unit="m", doc="start of the periodic interval; default 0"),
    "regions": SectionList(kind_key="shape", variants=REGION_SHAPES, fields={"velocity": _VELOCITY},
                           doc="initial fluid regions, lattice-filled at spacing"),
}

SECTIONS = {"fluid": Section(optional=True, fields=FLUID_FIELDS, doc="the liquid (SPH)")}

PROBES = {
    "pressure": {"point": Vector(length="dim", unit="m", doc="where the pressure is interpolated")},
    "water_height": {"point": Vector(length="dim", unit="m",
                                     doc="gauge foot; the height is measured upwards from it"),
                     "top": Float(default=None, unit="m", doc="upper end of the gauge; default the highest particle")},
    "surge_front": {"direction": Vector(default=None, length="dim",
                                        doc="horizontal direction the front runs along; default +x"),
                    "floor": Float(default=0.0, unit="m", doc="height (last coordinate) of the floor"),
                    "layer": Float(default=None, positive=True, unit="m",
                                   doc="height above the floor within which a particle counts; default 3 dp")},
    "max_speed": {},
    "kinetic_energy": {},
    "volume": {},
    "momentum": {},
    "energy_budget": {},
    "overflow": {},
    "pressure_solve": {},
}


def check_case(case: dict, file: str | None) -> None:
    """Cross-field checks of ``[fluid]`` (raise CaseError naming the key)."""
    fluid = case.get("fluid")
    if fluid is None:
        return
    dim = case["case"]["dimension"]
    effects = case.get("effects", {})
    compressible = [e for e in ("tait_eos", "artificial_viscosity") if e in effects]
    if "wall_viscosity" in effects and effects["wall_viscosity"]["alpha"] > 0:   # its artificial part uses c0
        compressible.append("wall_viscosity")
    if fluid["sound_speed"] is None and fluid["expected_max_speed"] is None and (
            compressible or "projection" not in effects):
        raise CaseError(file, "fluid.sound_speed", "missing; give sound_speed or expected_max_speed"
                        + (f" ({', '.join(compressible)} use c0)" if compressible else ""))
    if fluid["sound_speed"] is not None and fluid["expected_max_speed"] is not None:
        raise CaseError(file, "fluid.expected_max_speed", "give either sound_speed or expected_max_speed, not both")
    if "particle_walls" in effects and not ("tait_eos" in effects or "projection" in effects):
        raise CaseError(file, "effects.particle_walls", "needs a pressure scheme for the wall pressure: add "
                                                        "[effects.tait_eos] or [effects.projection]")
    eos = effects.get("tait_eos")
    if eos is not None and eos.get("density_floor"):
        from .eos import density_floor

        if eos.get("minimum_pressure", "none") == "none":
            raise CaseError(file, "effects.tait_eos.density_floor",
                            "needs effects.tait_eos.minimum_pressure (the pressure whose density is the floor)")
        if not density_floor(case) > 0.0:
            raise CaseError(file, "effects.tait_eos.minimum_pressure",
                            f"{eos['minimum_pressure']:g} Pa is at or below Tait's lowest pressure p_b - B: "
                            "no density has it, so density_floor has none to hold")
    proj = effects.get("projection")
    if proj is not None and proj.get("solver") == "cg" and "particle_walls" in effects:
        raise CaseError(file, "effects.projection.solver", "cg needs a symmetric system; the particle walls' rows "
                                                           "are not: use bicgstab or gmres")
    if not fluid["regions"]:
        raise CaseError(file, "fluid.regions", "missing; the fluid needs at least one [[fluid.regions]]")
    for i, reg in enumerate(fluid["regions"]):
        shape = reg["shape"]
        if shape in ("rectangle", "circle") and dim != 2:
            raise CaseError(file, f"fluid.regions[{i}].shape", f"{shape!r} is 2D; use \"box\"/\"sphere\" in 3D")
        if shape == "cylinder" and dim != 3:
            raise CaseError(file, f"fluid.regions[{i}].shape", "\"cylinder\" is 3D; use \"rectangle\" in 2D")
        if shape in ("box", "rectangle") and any(a >= b for a, b in zip(reg["min"], reg["max"])):
            raise CaseError(file, f"fluid.regions[{i}].max", "must exceed min on every axis")
        _warn_partial_layers(reg, fluid["spacing"], f"fluid.regions[{i}]")
    per = fluid["periodic_length"]
    if per is not None:
        if any(p < 0 for p in per):
            raise CaseError(file, "fluid.periodic_length", "lengths must be >= 0 (0 = not periodic)")
        h = fluid["spacing"] * fluid["smoothing_ratio"]
        support = KERNELS[fluid["kernel"]].support_ratio * h
        for k, p in enumerate(per):
            if 0 < p < 3 * support:
                raise CaseError(file, "fluid.periodic_length",
                                f"axis {k}: {p} m is shorter than 3 kernel supports ({3 * support:g} m)")
            if p > 0 and abs(p / fluid["spacing"] - round(p / fluid["spacing"])) > 1e-6:
                raise CaseError(file, "fluid.periodic_length",
                                f"axis {k}: {p} m is not a whole number of spacings ({fluid['spacing']} m)")
    for i, probe in enumerate(case.get("probes") or []):
        if probe["kind"] == "surge_front":
            _check_surge_front(probe, fluid["spacing"], f"probes[{i}]", file)
    for viscous in ("laminar_viscosity", "implicit_viscosity"):
        if viscous in case.get("effects", {}) and fluid["viscosity"] <= 0:
            raise CaseError(file, "fluid.viscosity", f"{viscous} is on but the viscosity is 0; give nu > 0")


def _warn_partial_layers(region: dict, dp: float, key: str) -> None:
    """Warn when the lattice cannot fill a region's extent: it holds floor(extent / dp) layers, so
    the fluid ends short of the declared size (a water depth 0.8 m at dp 0.0625 m fills 0.75 m)."""
    import warnings

    if region["shape"] in ("box", "rectangle"):
        extents = {f"axis {k}": b - a for k, (a, b) in enumerate(zip(region["min"], region["max"]))}
    elif region["shape"] == "cylinder":
        extents = {"height": region["height"], "radius": region["radius"]}
    else:
        return
    for name, size in extents.items():
        layers = size / dp
        if abs(layers - round(layers)) > 1e-6:
            filled = math.floor(layers + 1e-9) * dp
            warnings.warn(f"{key}: {name} {size:g} m is {layers:.4g} spacings of {dp:g} m; the lattice fills "
                          f"{filled:g} m of it ({size - filled:.3g} m short): a spacing that divides {size:g} m "
                          "fills the region as declared", UserWarning, stacklevel=3)


def _check_surge_front(probe: dict, spacing: float, key: str, file: str | None) -> None:
    e = probe["direction"]
    if e is not None and (not any(e[:-1]) or e[-1] != 0):
        raise CaseError(file, f"{key}.direction", f"got {e}; expected a horizontal direction (last component 0, "
                                                  "not all zero)")
    if probe["layer"] is not None and probe["layer"] < spacing:
        raise CaseError(file, f"{key}.layer", f"{probe['layer']:g} m is less than dp = {spacing:g} m: the "
                                              "particles of the first row on the floor (at dp/2) would drop in "
                                              "and out of it")
