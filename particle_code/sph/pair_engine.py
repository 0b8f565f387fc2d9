"""The SPH pair engine: the pair terms of the effects of a phase, summed in one pass.

An SPH effect whose work is a sum over neighbour pairs does not loop itself.  It
declares its **pair law**, a small inlined numba function of the pair's
precomputed quantities::

    law(i, j, dx, dy, dz, r2, r, W, F, args) -> c            (one component)
                                             -> (cx, cy, cz)  (a vector; a 2D pass drops cz)
                                             -> 9 values      (a tensor t_ab, row-major; 2D keeps a, b < 2)

with x_ij = (dx, dy, dz) = x_i - x_j (m, minimum image), r2 = |x_ij|^2, r = |x_ij|,
W = W(r, h) (1/m^dim) and F = (1/r) dW/dr (1/m^(dim+2), so grad_i W_ij = x_ij F),
and ``args`` the tuple of arrays and constants the law reads (the two particle
sets' fields, the effect's coefficients).  Each step the effect hands the engine
``PairTerm`` s (its law, the destination field it adds into, its args) for each
source set it sums over (``"fluid"``: the fluid -> fluid list, ``"walls"``: fluid ->
wall particles).  ``run_pair_effects`` gathers the terms of every effect of the
phase and evaluates them in **one pass** per source set: each pair's separation,
distance and kernel are computed once, each law adds its contribution to a
register, and each destination field is written once per particle

    out[i] += sum_j sum_terms law(i, j, ...)

so a default WCSPH step makes 2 passes over the fluid-fluid list (density,
forces) instead of 5.

The fused loop of a composition is generated as Python source
(``pass_source``), written once into ``<NUMBA_CACHE_DIR>/generated/`` under a
name hashed from the composition and the source of the modules it calls, and
compiled with ``cache=True``: a new process finds a composition it has seen in
numba's on-disk cache (a numba function passed as an argument would be
recompiled in every process, ``kernels.py``).  Editing a law changes the hash,
so a stale loop is never loaded.

The ``Step`` (``scene.effects``) groups the effects of a phase that share this
runner and calls it once for the group, timed as one entry named by its members
(``"continuity_density+delta_sph"``); with ``[output] effect_timing =
"per_effect"`` (or an energy budget, which needs each effect's own rates) each
effect runs its own pass and is timed alone.
"""
from __future__ import annotations

import hashlib
import importlib.util
import inspect
import os
import sys
from dataclasses import dataclass
from pathlib import Path

from numba import njit

from scene.effects import Effect

from .neighbour_search import context
from .pairs import kernel_args

# Bump when the template below changes (part of the generated file's hash).
TEMPLATE_VERSION = 2

SCALAR, VECTOR, TENSOR = 1, 3, 9


@dataclass(frozen=True)
class Law:
    """A registered pair law: its numba function, how many components it returns, what it reads."""

    function: object
    module: str
    name: str
    components: int          # SCALAR, VECTOR or TENSOR
    uses_w: bool             # reads W (the kernel value)
    uses_f: bool             # reads F ((1/r) dW/dr)


LAWS: dict[int, Law] = {}


def pair_law(components: int, uses: str = "F"):
    """Decorator: compile ``fn`` as an inlined pair law returning ``components`` values (1, 3 or 9).

    ``uses`` names the kernel quantities the law reads ("W", "F" or "WF"); a pass
    evaluates only those its laws read."""
    if components not in (SCALAR, VECTOR, TENSOR):
        raise ValueError(f"a pair law returns 1, 3 or 9 components, not {components}")

    def wrap(fn):
        compiled = njit(cache=True, inline="always", fastmath=True)(fn)
        LAWS[id(compiled)] = Law(compiled, fn.__module__, fn.__name__, components, "W" in uses, "F" in uses)
        return compiled

    return wrap


@dataclass
class PairTerm:
    """One effect's contribution for one source set: ``law`` summed into the fluid field ``output``."""

    law: object
    output: str
    args: tuple


def run_pair_effects(effects, state, t, dt) -> None:
    """Evaluate the pair terms of ``effects`` in one pass per source set (fluid, walls)."""
    ctx = context(state)
    by_source: dict[str, list[PairTerm]] = {}
    for e in effects:
        for source, terms in e.pair_terms(state, ctx).items():
            by_source.setdefault(source, []).extend(terms)
    f = state.fluid
    x = f["position"]
    for source, terms in by_source.items():
        if source == "fluid":
            xs, pl = x, ctx.ff
        elif source == "walls":
            xs, pl = ctx.boundary.pset["position"], ctx.fb
        else:
            raise ValueError(f"unknown pair source set {source!r}")
        sum_pairs(ctx, x, xs, pl, terms, f)


def sum_pairs(ctx, x, xs, pair_list, terms: list[PairTerm], outputs) -> None:
    """outputs[t.output][i] += sum_j t.law(i, j, ...) over the ``pair_list`` from points ``x`` to ``xs``,
    all ``terms`` in one pass; ``outputs`` maps the terms' output names to arrays (a ParticleSet does)."""
    if not terms:
        return
    names = list(dict.fromkeys(t.output for t in terms))
    laws = tuple((_law(t.law), names.index(t.output)) for t in terms)
    code, ws, fs, ih = kernel_args(ctx.fl)
    periodic = tuple(bool(p > 0.0) for p in ctx.period)
    fused_pass(laws, len(names), x.shape[1], periodic)(code, ws, fs, ih, x, xs, ctx.period, pair_list.start,
                                                       pair_list.pairs, *[t.args for t in terms],
                                                       *[outputs[n] for n in names])


class PairEffect(Effect):
    """An effect whose work is a sum of pair terms, run by the pair engine (alone or fused)."""

    fused_runner = staticmethod(run_pair_effects)

    def pair_terms(self, state, ctx) -> dict[str, list[PairTerm]]:
        """The terms of this step by source set ("fluid", "walls")."""
        raise NotImplementedError(f"effect {self.name!r} declares no pair terms")

    def run(self, state, t, dt):
        run_pair_effects([self], state, t, dt)


# The loaded passes of this process, by composition.
_PASSES: dict[tuple, object] = {}


def _law(fn) -> Law:
    law = LAWS.get(id(fn))
    if law is None:
        raise TypeError(f"{fn!r} is not a pair law (decorate it with pair_engine.pair_law)")
    return law


def fused_pass(laws: tuple, n_outputs: int, dim: int = 3, periodic: tuple = (False, False, False)):
    """The compiled one-pass loop of ``laws`` ((Law, output index) pairs) in ``dim`` dimensions with the
    ``periodic`` axes, generated on first use."""
    key = (tuple((law.module, law.name, out) for law, out in laws), dim, periodic)
    kernel = _PASSES.get(key)
    if kernel is None:
        source = pass_source(laws, n_outputs, dim, periodic)
        digest = hashlib.sha256((source + _dependency_text(laws)).encode()).hexdigest()[:20]
        module = _load(f"particle_code_pairs_{digest}", source)
        kernel = _PASSES[key] = module.pair_pass
    return kernel


def pass_source(laws: tuple, n_outputs: int, dim: int = 3, periodic: tuple = (False, False, False)) -> str:
    """Python source of the fused pass over one pair list for ``laws``.

    Specialised on the dimension and the periodic axes: a minimum-image test per
    axis and pair, even one that is never true, cost 40 % of a continuity pass
    (measured: 51 against 30 ms for 8.3e6 pairs, one thread), since it kept the
    loop from being vectorised."""
    comps = [None] * n_outputs
    for law, out in laws:
        if comps[out] not in (None, law.components):
            raise ValueError(f"law {law.name} returns {law.components} components into an output of {comps[out]}")
        comps[out] = law.components
    uses_w = any(law.uses_w for law, _ in laws)
    uses_f = any(law.uses_f for law, _ in laws)
    names = ", ".join(f"{law.module}.{law.name}" for law, _ in laws)
    axes = "xyz"[:dim]
    lines = [f'"""Generated by particle_code.sph.pair_engine (template {TEMPLATE_VERSION}): one pass for',
             f'{names}; {dim}D, periodic axes: {"".join(a for a, p in zip(axes, periodic) if p) or "none"}.',
             'Do not edit: a changed law gets a new file."""',
             "import numpy as np",
             "from numba import njit, prange",
             "from particle_code.sph.kernels import shape_fac, shape_w"]
    lines += [f"from {law.module} import {law.name} as law{n}" for n, (law, _) in enumerate(laws)]
    args = ", ".join(f"a{n}" for n in range(len(laws)))
    outs = ", ".join(f"o{m}" for m in range(n_outputs))
    lines += ["", "", "@njit(cache=True, parallel=True, fastmath=True)",
              f"def pair_pass(code, wscale, fscale, inv_h, x, xs, per, start, pairs, {args}, {outs}):",
              "    for i in prange(x.shape[0]):"]
    lines += [f"        x{a}i = x[i, {k}]" for k, a in enumerate(axes)]
    for m, c in enumerate(comps):
        lines += [f"        {reg} = 0.0" for reg, _ in _registers(m, c, axes)]
    lines += ["        for k in range(start[i], start[i + 1]):",
              "            j = pairs[k]"]
    for k, a in enumerate("xyz"):
        if k >= dim:
            lines += [f"            d{a} = 0.0"]
            continue
        lines += [f"            d{a} = x{a}i - xs[j, {k}]"]
        if periodic[k]:
            lines += [f"            d{a} -= per[{k}] * np.rint(d{a} / per[{k}])"]
    lines += [f"            r2 = {' + '.join(f'd{a} * d{a}' for a in axes)}",
              "            r = r2 ** 0.5",
              "            q = r * inv_h",
              f"            W = {'wscale * shape_w(code, q)' if uses_w else '0.0'}",
              f"            F = {'fscale * shape_fac(code, q)' if uses_f else '0.0'}"]
    call = "(i, j, dx, dy, dz, r2, r, W, F, a{n})"
    for n, (law, out) in enumerate(laws):
        if law.components == SCALAR:
            lines += [f"            s{out} += law{n}" + call.format(n=n)]
            continue
        names = ["c" + a for a in "xyz"] if law.components == VECTOR else ["c" + a + b for a in "xyz" for b in "xyz"]
        lines += [f"            {', '.join(names)} = law{n}" + call.format(n=n)]
        lines += [f"            {reg} += c{reg[len(f's{out}'):]}" for reg, _ in _registers(out, law.components, axes)]
    for m, c in enumerate(comps):
        lines += [f"        o{m}[i{index}] += {reg}" for reg, index in _registers(m, c, axes)]
    return "\n".join(lines) + "\n"


def _registers(m: int, components: int, axes: str) -> list[tuple[str, str]]:
    """(register name, array index suffix) of output ``m``'s components kept in ``axes``."""
    if components == SCALAR:
        return [(f"s{m}", "")]
    if components == VECTOR:
        return [(f"s{m}{a}", f", {k}") for k, a in enumerate(axes)]
    return [(f"s{m}{a}{b}", f", {k}, {l}") for k, a in enumerate(axes) for l, b in enumerate(axes)]


# Modules whose functions the laws and passes inline besides the laws' own.
HELPERS = ("particle_code.sph.kernels", "particle_code.sph.pairs")


def _dependency_text(laws) -> str:
    """Source of every module a pass inlines: its laws' and the ``HELPERS``."""
    names = sorted({law.module for law, _ in laws} | set(HELPERS))
    return "".join(inspect.getsource(sys.modules[n]) for n in names)


def generated_dir() -> Path:
    """Where generated passes live: next to numba's cache, so that both are kept or wiped together."""
    root = os.environ.get("NUMBA_CACHE_DIR") or Path.home() / ".cache" / "particle_code"
    return Path(root) / "generated"


def _load(name: str, source: str):
    module = sys.modules.get(name)
    if module is not None:
        return module
    path = generated_dir() / f"{name}.py"
    if not path.exists():
        # written once and never rewritten: numba keys its cache on the file's time stamp.
        # A temporary file linked into place is atomic across processes (MPI ranks).
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(source)
        try:
            os.link(tmp, path)
        except FileExistsError:
            pass
        finally:
            tmp.unlink()
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module
