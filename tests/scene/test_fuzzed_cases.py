"""Fuzzed case files: every mutant of a shipped case either runs a few steps or is refused by key.

Hypothesis mutates shipped cases -- a key dropped, an entry of a list duplicated, a value
retyped (text, bool, list, table), a number perturbed (sign, zero, x1e-3, x1e3) or made NaN /
inf, a vector made one too long or too short -- and each mutant must either be refused as a
``CaseError`` (exit 2) whose key is a dotted path of the case, or set up and run three steps,
where only the run's own failure reports (``SimulationFailed``, ``LeakError``: exit 1 with a
message) may end it.  Any other exception is a traceback the user would see: the test fails.
In process, as ``scripts/run`` would (load, check, set up, step), to afford many examples;
derandomized, so every run of the suite tries the same mutants.
"""
from __future__ import annotations

import copy
import math

import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from particle_code.program import Simulation, SimulationFailed
from particle_code.watch import LeakError
from scene.case import load_case, parse
from scene.schema import CaseError
from tests.conftest import CASES

FUZZED = ("dam_break_2d", "sph_ww_hydrostatic_box", "dem_sphere_wall_impact", "dem_granular_collapse",
          "sph_couette")
BASES = {name: parse(CASES / f"{name}.toml") for name in FUZZED}


def _leaves(node, path=()):
    """Every path to a value in the parsed case (tables and lists included)."""
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for k, v in items:
        yield path + (k,)
        yield from _leaves(v, path + (k,))


def _at(data, path):
    for k in path[:-1]:
        data = data[k]
    return data


def _mutate(data, path, how):
    parent, key = _at(data, path), path[-1]
    value = parent[key]
    if how == "drop":
        del parent[key]
    elif how == "duplicate":
        if isinstance(parent, list):
            parent.insert(key, copy.deepcopy(value))
        else:
            parent[key] = [value, value]
    elif how.startswith("retype:"):
        parent[key] = {"text": "fuzz", "bool": True, "list": [1, 2], "table": {"a": 1}, "int": 3}[how[7:]]
    elif how.startswith("scale:") and isinstance(value, (int, float)) and not isinstance(value, bool):
        parent[key] = value * float(how[6:])
    elif how.startswith("number:"):
        parent[key] = float(how[7:])
    elif how == "longer" and isinstance(value, list):
        parent[key] = value + [value[-1] if value else 0.0]
    elif how == "shorter" and isinstance(value, list):
        parent[key] = value[:-1]


MUTATIONS = st.sampled_from(["drop", "duplicate", "retype:text", "retype:bool", "retype:list", "retype:table",
                             "retype:int", "scale:-1", "scale:0", "scale:1e-3", "scale:1e3", "number:nan",
                             "number:inf", "number:-inf", "longer", "shorter"])


@st.composite
def mutants(draw):
    name = draw(st.sampled_from(FUZZED))
    data = copy.deepcopy(BASES[name])
    for _ in range(draw(st.integers(1, 2))):
        paths = list(_leaves(data))
        if not paths:
            break
        _mutate(data, draw(st.sampled_from(paths)), draw(MUTATIONS))
    return name, data


def _toml(data) -> str:
    def clean(v):  # TOML has no null; NaN and inf it has
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items() if x is not None}
        if isinstance(v, list):
            return [clean(x) for x in v if x is not None]
        return v
    return tomli_w.dumps(clean(data))


FUZZ = dict(deadline=None, derandomize=True, database=None,
            suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@settings(max_examples=100, **FUZZ)
@given(mutants())
def test_a_mutant_runs_or_is_refused_by_key(tmp_path_factory, mutant):
    _runs_or_is_refused(tmp_path_factory, mutant)


@pytest.mark.slow
@settings(max_examples=3000, **FUZZ)
@given(mutants())
def test_many_mutants_run_or_are_refused_by_key(tmp_path_factory, mutant):
    _runs_or_is_refused(tmp_path_factory, mutant)


def _runs_or_is_refused(tmp_path_factory, mutant):
    name, data = mutant
    path = tmp_path_factory.mktemp("fuzz") / f"{name}.toml"
    path.write_text(_toml(data))
    try:
        case = load_case(path, ["time.max_steps=3"])
        sim = Simulation(case)
    except CaseError as err:
        assert err.key or "not valid TOML" in err.message, f"{name}: refused without a key: {err}"
        root = err.key.split(".")[0].split("[")[0]
        assert not err.key or root in data or root in BASES[name] or root in ("case", "time", "output", "watch",
                                                                               "effects"), err
        return
    try:
        sim.run()
    except (SimulationFailed, LeakError) as err:  # the run's own report: exit 1 with a message
        assert str(err)
    assert sim.state.steps <= 3 and math.isfinite(sim.state.t)


def test_the_mutations_change_the_case():
    """(A mutation that left every case as it was would make the test above pass for nothing.)"""
    data = copy.deepcopy(BASES["dam_break_2d"])
    _mutate(data, ("fluid", "spacing"), "scale:1e-3")
    assert data["fluid"]["spacing"] == pytest.approx(BASES["dam_break_2d"]["fluid"]["spacing"] * 1e-3)
    _mutate(data, ("fluid", "regions", 0), "duplicate")
    assert len(data["fluid"]["regions"]) == 2
