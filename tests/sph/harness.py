"""Running SPH cases in tests: through the lead's driver when the whole program
is importable, else with a minimal local loop (validation of only the core and
[fluid] sections, scene.effects.compose, the same Step.advance)."""
from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
CASES = ROOT / "cases"


def _driver_available() -> bool:
    try:
        from particle_code.program import Simulation  # noqa: F401
        import particle_code.schema  # noqa: F401
        import particle_code.dem.probes  # noqa: F401
        from scene.case import full_schema
        full_schema()
        return True
    except Exception:
        return False


class _State:
    def __init__(self, case):
        from particle_code.fields import ACCUMULATORS
        self._acc = ACCUMULATORS
        self.case = case
        self.dim = case["case"]["dimension"]
        self.t = 0.0
        self.steps = 0
        self.fluid = None
        self.grains = None
        self.walls = None
        self.gravity = np.zeros(self.dim)

    def particle_sets(self):
        return [s for s in (self.fluid, self.grains) if s is not None]

    def zero_accumulators(self):
        for pset in self.particle_sets():
            for name in self._acc:
                if name in pset:
                    pset[name].fill(0.0)


class LocalSimulation:
    """Enough of particle_code.program.Simulation for the SPH tests."""

    def __init__(self, case):
        from scene.effects import compose
        from particle_code.sph.setup import create_fluid
        from particle_code.sph.probes import PROBE_KINDS

        self.case = case
        self.state = s = _State(case)
        s.fluid = create_fluid(case)
        self.step = compose(case, "particle")
        for kind, fields in self.step.fields().items():
            if kind == "fluid":
                s.fluid.allocate(fields)
        self.step.setup(s)
        self.probes = [(p["name"], PROBE_KINDS[p["kind"]](p, case)) for p in case["probes"]]

    def time_step(self):
        fixed = self.case["time"]["dt"]
        return fixed if fixed is not None else self.case["time"]["cfl"] * self.step.max_time_step(self.state)

    def advance(self, dt=None):
        dt = self.time_step() if dt is None else dt
        self.step.advance(self.state, self.state.t, dt)
        self.state.t += dt
        self.state.steps += 1
        return dt

    def sample_probes(self):
        return {n: p.sample(self.state, self.state.t) for n, p in self.probes}


def load(path, overrides=()):
    """The checked case dict (full load_case when the program is complete)."""
    if _driver_available():
        from scene.case import load_case
        return load_case(path, list(overrides))
    from scene import effects
    from scene.case import CORE_SCHEMA, apply_override, parse
    from scene.schema import Dynamic, SectionList, Text, _Context, validate_table
    from particle_code.sph import schema as sph

    path = Path(path)
    data = parse(path)
    for a in overrides:
        apply_override(data, a, str(path))
    data.pop("walls", None)
    ctx = _Context(file=str(path), base_dir=path.resolve().parent, dimension=data["case"].get("dimension", 3))
    schema = dict(CORE_SCHEMA)
    schema.update(sph.SECTIONS)
    schema["probes"] = SectionList(default=[], kind_key="kind", variants=sph.PROBES, fields={"name": Text()})
    schema["effects"] = Dynamic(default={}, lookup=effects.effect_schema, names=effects.effect_names)
    case = validate_table(data, schema, ctx)
    case["case"]["name"] = case["case"]["name"] or path.stem
    case["_file"], case["_dir"] = str(path), str(ctx.base_dir)
    effects.check_dependencies(case, str(path))
    sph.check_case(case, str(path))
    return case


def simulation(path, overrides=()):
    case = load(path, overrides)
    if _driver_available():
        from particle_code.program import Simulation
        return Simulation(case)
    return LocalSimulation(case)


def run_until(sim, t_end, every=None, callback=None):
    """Advance to t_end (s); call callback(sim) every ``every`` seconds."""
    next_t = 0.0
    while sim.state.t < t_end * (1 - 1e-12):
        if callback is not None and every is not None and sim.state.t >= next_t:
            callback(sim)
            next_t += every
        dt = sim.time_step()
        sim.advance(min(dt, t_end - sim.state.t) if t_end - sim.state.t > 1e-9 * dt else dt)
    return sim
