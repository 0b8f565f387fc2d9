"""Save the particle program's state in memory and roll it back: the repeated coupling step.

An implicit coupling step runs the particles over the same interval several
times, each time with the walls where the latest structural iterate puts them
(coupling/participant.py).  Before the first pass the program saves its state;
before every further pass it rolls back to it.  "State" is everything a step
reads that a step can change: the particle sets, the walls and interface
patches, neighbour lists with their build positions, DEM contact histories and
candidate lists, the integrator's running limits, probe accumulators, the
overflow ledger, the time and step count.  All of it hangs off a few roots
(``ParticleState``, the composed step's effects, the probes); rather than have
every effect list what it keeps, ``save`` copies the object graph below the
roots and ``RollbackPoint.restore`` writes it back *into the same objects*, so
whoever holds a reference (the coupling loop holds the interface patches)
sees the rolled-back values.  A re-run from a restore is then the same
computation as the first pass: same arrays, same pair lists, same order of
summation, bit for bit (tests/coupling/test_implicit.py).

What is copied: numpy arrays, lists, dicts, tuples, sets, and instances of this
project's own classes (``particle_code``, ``scene``, ``coupling``).  Everything
else is taken as immutable and shared: numbers, strings, functions and numba
dispatchers, MPI communicators.  ``shared`` names objects to leave alone
although they are ours (the case dict, the wall-weight tables: large and
constant).

``dumps`` / ``loads`` write the same graph to bytes and read it back (pickle;
shared objects, numba kernels and communicators by reference), for checkpoint
files that restart a run exactly: contact histories, neighbour lists and
integrator state included, not just the particle arrays.
"""
from __future__ import annotations

import importlib
import io
import pickle
from enum import Enum

import numpy as np

OWN_PACKAGES = ("particle_code", "scene", "coupling")


def _ours(obj) -> bool:
    return type(obj).__module__.split(".")[0] in OWN_PACKAGES


def _slots(cls) -> list[str]:
    return [s for c in cls.__mro__ for s in getattr(c, "__slots__", ()) if s not in ("__dict__", "__weakref__")]


class RollbackPoint:
    """A saved copy of the object graph below ``roots``; ``restore`` writes it back in place."""

    def __init__(self, roots, shared=()):
        self.roots = roots
        self._memo: dict[int, object] = {id(s): s for s in shared}  # id(original) -> copy
        self._pairs: list[tuple[object, object]] = []               # (original, copy) that restore writes
        self._keep = []                                             # keeps originals alive (ids stay unique)
        self._saved = self._copy(roots)
        self.bytes = sum(c.nbytes for _, c in self._pairs if isinstance(c, np.ndarray))

    def _copy(self, obj):
        key = id(obj)
        if key in self._memo:
            return self._memo[key]
        if isinstance(obj, np.ndarray):
            if not obj.flags.writeable:
                return obj  # read-only: constant
            out = obj.copy()
        elif isinstance(obj, list):
            out = []
            self._memo[key] = out
            out.extend(self._copy(x) for x in obj)
        elif isinstance(obj, dict):
            out = {}
            self._memo[key] = out
            out.update((k, self._copy(v)) for k, v in obj.items())
        elif isinstance(obj, tuple):
            out = tuple(self._copy(x) for x in obj)
        elif isinstance(obj, (set, frozenset)):
            out = type(obj)(self._copy(x) for x in obj)
        elif _ours(obj) and not isinstance(obj, (Enum, BaseException)):
            out = object.__new__(type(obj))
            self._memo[key] = out
            if hasattr(obj, "__dict__"):
                out.__dict__.update((k, self._copy(v)) for k, v in vars(obj).items())
            for name in _slots(type(obj)):
                if hasattr(obj, name):
                    object.__setattr__(out, name, self._copy(getattr(obj, name)))
        else:
            return obj  # immutable, or not ours to copy (functions, dispatchers, communicators)
        self._memo[key] = out
        self._pairs.append((obj, out))
        self._keep.append(obj)
        return out

    def restore(self) -> None:
        """Put every saved object back as it was at ``save`` (the objects, not new ones)."""
        back = {id(c): o for o, c in self._pairs}

        def original(c):
            return back.get(id(c), c)

        for obj, saved in self._pairs:
            if isinstance(obj, np.ndarray):
                obj[...] = saved
            elif isinstance(obj, list):
                obj[:] = [original(x) for x in saved]
            elif isinstance(obj, dict):
                obj.clear()
                obj.update((k, original(v)) for k, v in saved.items())
            elif isinstance(obj, set):
                obj.clear()
                obj.update(original(x) for x in saved)
            elif isinstance(obj, (tuple, frozenset)):
                continue  # immutable containers: their mutable members are restored themselves
            else:
                if hasattr(obj, "__dict__"):
                    obj.__dict__.clear()
                    obj.__dict__.update((k, original(v)) for k, v in vars(saved).items())
                for name in _slots(type(obj)):
                    if hasattr(saved, name):
                        object.__setattr__(obj, name, original(getattr(saved, name)))


# ----------------------------------------------------------------------------- the same graph in a file
class _Pickler(pickle.Pickler):
    """Pickles the state graph; what is shared or not ours to pickle goes by reference."""

    def __init__(self, file, shared: dict):
        super().__init__(file, protocol=pickle.HIGHEST_PROTOCOL)
        self.shared = {id(obj): name for name, obj in shared.items()}
        self._alive = list(shared.values())

    def persistent_id(self, obj):
        name = self.shared.get(id(obj))
        if name is not None:
            return ("shared", name)
        module = type(obj).__module__ or ""
        if module.startswith("numba"):
            func = getattr(obj, "py_func", None)
            if func is not None:
                return ("numba", func.__module__, func.__qualname__)
        if module.startswith("mpi4py"):
            return ("mpi",)
        return None


class _Unpickler(pickle.Unpickler):
    def __init__(self, file, shared: dict, comm):
        super().__init__(file)
        self.shared, self.comm = shared, comm

    def persistent_load(self, pid):
        if pid[0] == "shared":
            return self.shared[pid[1]]
        if pid[0] == "numba":
            obj = importlib.import_module(pid[1])
            for part in pid[2].split("."):
                obj = getattr(obj, part)
            return obj
        if pid[0] == "mpi":
            return self.comm
        raise pickle.UnpicklingError(f"unknown reference {pid!r} in a particle checkpoint")


def dumps(roots, shared: dict) -> bytes:
    """The graph below ``roots`` as bytes (for a checkpoint file); ``shared`` objects by name."""
    buf = io.BytesIO()
    _Pickler(buf, shared).dump(roots)
    return buf.getvalue()


def loads(data: bytes, shared: dict, comm=None):
    """The roots ``dumps`` wrote, the shared objects and communicator taken from this run."""
    return _Unpickler(io.BytesIO(data), shared, comm).load()
