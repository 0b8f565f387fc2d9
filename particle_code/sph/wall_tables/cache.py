"""On-disk cache of the wall tables, next to numba's compiled kernels.

The continuous tables take several seconds on one core and the lattice ones
depend on h/dp, so each is kept as an ``.npz`` under
``NUMBA_CACHE_DIR/wall_tables`` (``scripts/_venv.sh`` sets the variable),
named by kernel, dimension and a version number that is bumped when the
integrals or the grids change.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np


def disk_cached(name: str, compute) -> dict:
    """The arrays ``compute()`` returns (a dict), kept as ``NUMBA_CACHE_DIR/wall_tables/name``.

    Without ``NUMBA_CACHE_DIR`` (``scripts/_venv.sh`` sets it) they are computed
    each time.  0-d entries come back as floats.  A stale or partial file is
    recomputed; the file is written atomically, so parallel test processes never
    read half of one.
    """
    root = os.environ.get("NUMBA_CACHE_DIR")
    path = Path(root) / "wall_tables" / name if root else None
    if path is not None and path.is_file():
        try:
            with np.load(path) as data:
                return {k: float(data[k]) if data[k].ndim == 0 else data[k] for k in data.files}
        except (OSError, KeyError, ValueError):
            pass
    out = compute()
    if path is not None:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")
            np.savez(tmp, **out)
            os.replace(tmp, path)
        except OSError:
            pass
    return out
