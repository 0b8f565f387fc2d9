"""Registry of named physical effects and the step composed from them.

A case turns an effect on by naming it: ``[effects.artificial_viscosity]`` with its
parameters (``{}`` for the defaults).  Each effect is a class registered here
under that name; it declares

- ``program``: which program runs it (``"particle"`` or ``"structure"``);
- ``phase``: where in the step it runs (one of ``PHASES``, in that order);
- ``parameters``: its schema (``scene.schema`` parameters, with units);
- ``fields``: the per-particle fields it reads or writes, by particle set
  (``{"fluid": {"density": 1, "pressure": 1}}``; components may be ``"dim"``),
  so that a scene allocates exactly the fields its effects need;
- ``requires``: effects that must be on too; ``excludes``: alternatives to it;
- ``needs``: case sections that must be present (``"fluid"``, ``"granular"``...).

``compose`` turns the effect tables of a case into a ``Step``: the effect objects
in phase order.  One step (``Step.advance``) zeroes the accumulators, evaluates
the rate phases once (neighbours, density, pressure, forces), runs the
``"integrate"`` effects (one per particle set: each advances its own set with the
rates just computed) and then the ``"after_step"`` effects.  Every call is counted
and timed, so a run can report what each effect cost and an effect that is off
costs nothing.

Effects that one runner can evaluate together name it as ``fused_runner``
(the SPH pair engine sums the pair terms of a phase in one pass over the pair
list, ``particle_code.sph.pair_engine``).  The step calls it once per phase for
all its effects there, timed as one entry named ``"a+b"`` by its members; with
``fuse=False`` (``[output] effect_timing = "per_effect"``) or a meter installed
each effect runs alone and is timed alone.
"""
from __future__ import annotations

import time
from collections import defaultdict
from typing import ClassVar

from .parts import all_parts
from .schema import CaseError, Param

# Order of the phases of one step. Rate phases are evaluated once a step;
# "integrate" advances each particle set with them; "after_step" runs after the
# update (wall motion, shifting, constraints).
PHASES = (
    "neighbours",      # cell lists, wall-distance queries
    "density",         # density / volume, wall weights
    "pressure",        # equation of state or pressure solve
    "forces",          # additive accelerations, forces and torques into one accumulator
    "integrate",       # one per particle set: advances its positions and velocities
    "after_step",      # wall motion, shifting, constraints applied after the update
)
RATE_PHASES = ("neighbours", "density", "pressure", "forces")

EFFECTS: dict[str, type["Effect"]] = {}


class Effect:
    """One physical effect: a named, registered unit of the step."""

    name: ClassVar[str] = ""
    program: ClassVar[str] = "particle"
    phase: ClassVar[str] = "forces"
    parameters: ClassVar[dict[str, Param]] = {}
    fields: ClassVar[dict[str, dict[str, int | str]]] = {}
    requires: ClassVar[tuple[str, ...]] = ()
    excludes: ClassVar[tuple[str, ...]] = ()
    needs: ClassVar[tuple[str, ...]] = ()     # case sections; "a|b" for either of two
    # runner(effects, state, t, dt) that evaluates several effects of a phase at once
    fused_runner: ClassVar = None
    # place within the phase: effects run by (order, file order); 2 for the implicit viscosity (it
    # solves for the velocity the other forces lead to), 3 for one that gathers what the phase's
    # other effects have put down (the fluid's loads on wetted solids)
    order: ClassVar[int] = 0
    # True for an effect that solves one linear system over the whole fluid (it cannot run split among ranks)
    one_rank: ClassVar[bool] = False

    def __init__(self, params: dict, case: dict):
        self.params = params
        self.case = case

    def setup(self, state) -> None:
        """Called once after the fields are allocated, before the first step."""

    def run(self, state, t: float, dt: float) -> None:
        """The effect's work for one evaluation (accumulate, update fields)."""
        raise NotImplementedError(f"effect {self.name!r} has no run()")

    def max_time_step(self, state) -> float:
        """The stability limit this effect puts on the time step (s)."""
        return float("inf")

    def takes_over(self, effects: list["Effect"]) -> list["Effect"]:
        """Of the step's ``effects``, those this one sub-cycles (``fluid_solid.substeps``): the step
        leaves them out of its phases and its time-step limit and, where this effect stands, runs
        them ``substeps(state, dt)`` times in phase order over equal parts of the step, calling
        ``begin_substep(state)`` before each.  None by default."""
        return []

    def substeps(self, state, dt: float) -> int:
        """How many sub-steps the step of ``dt`` (s) takes (a sub-cycling effect; see ``takes_over``)."""
        return 1

    def begin_substep(self, state) -> None:
        """Before each sub-step of a sub-cycling effect (see ``takes_over``)."""


def register(cls: type[Effect]) -> type[Effect]:
    """Class decorator: add an effect to the registry under ``cls.name``."""
    if not cls.name or cls.name in EFFECTS and EFFECTS[cls.name] is not cls:
        raise ValueError(f"effect name {cls.name!r} is empty or taken")
    if cls.phase not in PHASES:
        raise ValueError(f"effect {cls.name!r}: unknown phase {cls.phase!r}")
    EFFECTS[cls.name] = cls
    return cls


def _load_catalogues() -> None:
    # The programs' effect modules register themselves on import; loading the parts
    # (scene.parts imports their catalogues) keeps the registry complete wherever a case is validated.
    all_parts()


def effect_schema(name: str) -> dict | None:
    _load_catalogues()
    cls = EFFECTS.get(name)
    return None if cls is None else cls.parameters


def effect_names() -> list[str]:
    _load_catalogues()
    return list(EFFECTS)


def one_rank_effects(case: dict) -> list[str]:
    """The effects of ``case`` that solve one linear system over the whole fluid (they run on one rank)."""
    _load_catalogues()
    return [name for name in case["effects"] if EFFECTS[name].one_rank]


def check_dependencies(case: dict, file: str | None) -> None:
    """Refuse effects whose partners or sections are missing, or that exclude each other."""
    _load_catalogues()
    on = case["effects"]
    for name in on:
        cls = EFFECTS[name]
        for other in cls.requires:
            if other not in on:
                raise CaseError(file, f"effects.{name}",
                                f"needs effect {other!r}, which is off; add [effects.{other}]")
        for other in cls.excludes:
            if other in on:
                raise CaseError(file, f"effects.{name}",
                                f"cannot be on together with effects.{other}; choose one")
        for need in cls.needs:
            sections = need.split("|")  # "walls|granular": either will do
            if not any(case.get(s) for s in sections):  # absent, or an empty list of [[walls]]
                raise CaseError(file, f"effects.{name}",
                                f"needs a {' or '.join(f'[{s}]' for s in sections)} section, which the case "
                                "does not have")


class Step:
    """The effects of one program in phase order, with per-effect call counts and times."""

    def __init__(self, effects: list[Effect], fuse: bool = True):
        self.effects = effects
        self.fuse = fuse
        # effects run by another inside its own cycle (``Effect.takes_over``), not by the step's phases
        self.cycles = {e.name: members for e in effects if (members := e.takes_over(effects))}
        self.subcycled = {t.name for members in self.cycles.values() for t in members}
        self.by_phase: dict[str, list[Effect]] = defaultdict(list)
        for e in effects:
            if e.name not in self.subcycled:
                self.by_phase[e.phase].append(e)
        # per phase: effects alone, and lists of the effects sharing a fused runner
        # (run where the first of them stands)
        self.plan: dict[str, list] = {phase: _groups(members) for phase, members in self.by_phase.items()}
        self.calls: dict[str, int] = {e.name: 0 for e in effects}
        # seconds by timing entry: an effect's name, or "a+b" for a fused group
        self.wall_time: dict[str, float] = {}
        self.entry_phase: dict[str, str] = {e.name: e.phase for e in effects}
        # An observer of what each effect adds (an energy budget): begin/end around every
        # effect, before/after_integrate around the integration; None costs nothing.
        self.meter = None

    @property
    def names(self) -> list[str]:
        return [e.name for e in self.effects]

    def fields(self) -> dict[str, dict[str, int | str]]:
        """Union of the fields the effects declare, by particle set."""
        out: dict[str, dict[str, int | str]] = defaultdict(dict)
        for e in self.effects:
            for pset, fields in e.fields.items():
                out[pset].update(fields)
        return dict(out)

    def setup(self, state) -> None:
        for e in self.effects:
            e.setup(state)

    def run_effect(self, e: Effect, state, t: float, dt: float) -> None:
        if self.meter is not None:
            self.meter.begin(e, state)
        start = time.perf_counter()
        e.run(state, t, dt)
        self.wall_time[e.name] = self.wall_time.get(e.name, 0.0) + time.perf_counter() - start
        self.calls[e.name] += 1
        if self.meter is not None:
            self.meter.end(e, state)

    def run_cycle(self, e: Effect, state, t: float, dt: float) -> None:
        """The effects ``e`` sub-cycles, ``e.substeps`` times over equal parts of [t, t + dt]."""
        n = e.substeps(state, dt)
        sub = dt / n
        for k in range(n):
            e.begin_substep(state)
            for member in self.cycles[e.name]:
                self.run_effect(member, state, t + k * sub, sub)
        self.calls[e.name] += 1

    def run_group(self, group: list[Effect], state, t: float, dt: float) -> None:
        start = time.perf_counter()
        type(group[0]).fused_runner(group, state, t, dt)
        key = "+".join(e.name for e in group)
        self.wall_time[key] = self.wall_time.get(key, 0.0) + time.perf_counter() - start
        self.entry_phase[key] = group[0].phase
        for e in group:
            self.calls[e.name] += 1

    def run_phases(self, state, t: float, dt: float, phases=RATE_PHASES) -> None:
        fused = self.fuse and self.meter is None
        for phase in phases:
            for item in self.plan.get(phase, ()):
                if not isinstance(item, list) and item.name in self.cycles:
                    self.run_cycle(item, state, t, dt)
                elif not isinstance(item, list):
                    self.run_effect(item, state, t, dt)
                elif fused:
                    self.run_group(item, state, t, dt)
                else:
                    for e in item:
                        self.run_effect(e, state, t, dt)

    def advance(self, state, t: float, dt: float, before_integrate=None) -> None:
        """One time step from t to t + dt: rates at t, integration, then after_step.

        ``before_integrate(state)``, if given, runs between the rates and the
        integration (the domain decomposition clears its ghosts' rates there).
        """
        state.zero_accumulators()
        self.run_phases(state, t, dt, RATE_PHASES)
        if before_integrate is not None:
            before_integrate(state)
        if self.meter is not None:
            self.meter.before_integrate(state)
        self.run_phases(state, t, dt, ("integrate",))
        if self.meter is not None:
            self.meter.after_integrate(state, dt)
        self.run_phases(state, t + dt, dt, ("after_step",))

    def max_time_step(self, state) -> float:
        return min((e.max_time_step(state) for e in self.limiting()), default=float("inf"))

    def limiting(self) -> list[Effect]:
        """The effects whose stability limits bound the step (not those another sub-cycles)."""
        return [e for e in self.effects if e.name not in self.subcycled]


def _groups(effects: list[Effect]) -> list:
    """``effects`` with those sharing a fused runner gathered into one list at the first one's place."""
    out: list = []
    by_runner: dict = {}
    for e in effects:
        runner = type(e).fused_runner
        if runner is None:
            out.append(e)
        elif runner in by_runner:
            by_runner[runner].append(e)
        else:
            by_runner[runner] = [e]
            out.append(by_runner[runner])
    return [item[0] if isinstance(item, list) and len(item) == 1 else item for item in out]


def compose(case: dict, program: str) -> Step:
    """Build the step of ``program`` from the effects the case names, in phase order."""
    _load_catalogues()
    chosen = [EFFECTS[n] for n in case["effects"] if EFFECTS[n].program in (program, "both")]
    chosen.sort(key=lambda cls: (PHASES.index(cls.phase), cls.order))  # stable: file order within
    fuse = case.get("output", {}).get("effect_timing", "fused") == "fused"
    return Step([cls(case["effects"][cls.name], case) for cls in chosen], fuse=fuse)
