"""Traces carry the resolver's constructor options, so a planner's trace replays as flown."""

import pytest

from models.dynamics import FUEL_EMERGENCY, simulate
from models.errors import TraceError
from models.lattice import parse_lattice
from models.state import Scenario
from models.traffic import Configuration
from resolvers.registry import make_resolver

from checkers.traces.format import parse_trace, replay, run_to_trace

HEX2 = parse_lattice("hex:2")


def strategic_trace(fuel: int) -> dict:
    resolver = make_resolver("strategic", fuel=fuel)
    sc = Scenario.of(HEX2, Configuration.from_coords(HEX2, [((-2, 0), (2, 0))]))
    run = simulate(sc, resolver.policy(sc), fuel=fuel)
    assert run.outcome == FUEL_EMERGENCY  # 4 edges cannot be flown on 3 units of fuel
    return run_to_trace(run, resolver="strategic", rules=resolver.describe(), options=resolver.options())


def test_strategic_trace_records_and_replays_its_fuel():
    doc = strategic_trace(3)
    assert doc["resolver_options"] == {"fuel": 3, "solver": "cbc", "time_limit": 60.0}
    assert replay(parse_trace(doc)) == []


def test_bad_resolver_options_are_a_trace_error():
    doc = strategic_trace(3)
    doc["resolver_options"] = {"solver": "gurobi"}
    with pytest.raises(TraceError, match="gurobi"):
        replay(parse_trace(doc))
    doc["resolver_options"] = ["fuel", 3]
    with pytest.raises(TraceError, match="resolver_options"):
        replay(parse_trace(doc))


def test_implicit_traces_have_no_options_key():
    resolver = make_resolver("implicit")
    assert resolver.options() == {}
    sc = Scenario.of(HEX2, Configuration.from_coords(HEX2, [((-2, 0), (2, 0))]))
    run = simulate(sc, resolver.policy(sc), fuel=20)
    assert "resolver_options" not in run_to_trace(run, resolver="implicit", rules=resolver.describe(),
                                                  options=resolver.options())
