"""Every particle-side effect module; importing this registers their effects.

The folder tells what the program can do: body forces here, SPH in ``sph/``,
DEM in ``dem/``, solids in the liquid in ``fluid_solid/``.  Every module of those families is imported, so an effect
registers by being written there.
"""
import importlib
import pkgutil

from . import body_forces, frame_rotation, prescribed_load  # noqa: F401
from . import dem, fluid_solid, sph
from .walls import motion  # noqa: F401

for _family in (sph, dem, fluid_solid):
    for _info in pkgutil.iter_modules(_family.__path__):
        importlib.import_module(f"{_family.__name__}.{_info.name}")
