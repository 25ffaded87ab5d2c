"""Holds (SPEC §11) in the compiled engines, against the Python resolver and the reference runs.

The kernel flies both implicit hold options (``fallback`` and ``give_way``): its runs equal
:func:`checkers.results.run_configuration` (one :func:`models.dynamics.simulate`) configuration
by configuration on seeded samples at N = 3 and 4, and its exact N = 3 figures equal the plain
Python loop's (exhaustive comparison: ``--run-slow``).  The disturbance kernel's witnesses and
the compiled probability chain agree with their references on holds too.
"""

from __future__ import annotations

import pytest

pytest.importorskip("numba")

from models.disturbance import Delays, canonical_witnesses  # noqa: E402
from models.lattice import hex_lattice  # noqa: E402
from models.state import HOLD, Scenario  # noqa: E402
from models.traffic import ConfigurationSpace  # noqa: E402
from resolvers.implicit import ImplicitResolver  # noqa: E402
from resolvers.rules import DEFAULT_RULES  # noqa: E402

from checkers.explore import kernel  # noqa: E402
from checkers.explore.kernel.disturbance import robust_results  # noqa: E402
from checkers.probability.chain import compiled_chain, reference_chain  # noqa: E402
from checkers.results import run_configuration  # noqa: E402

HEX2 = hex_lattice(2)
N3 = ConfigurationSpace(HEX2, 3)
N4 = ConfigurationSpace(HEX2, 4)
OPTIONS = ("fallback", "give_way")


def _resolver(hold: str) -> ImplicitResolver:
    return ImplicitResolver(rules=DEFAULT_RULES.with_(hold=hold, name=f"hold-{hold}"))


def _key(r):
    return (r.outcome, r.subkind, r.flown, r.los)


def _compare(space, resolver, indices) -> list:
    got = list(kernel.results(space, resolver, fuel=20, indices=indices, workers=1))
    assert [g.index for g in got] == list(indices)
    keys = []
    for g in got:
        ref = run_configuration(space.lattice, space.unrank(g.index), resolver, fuel=20)
        assert _key(g) == _key(ref), f"configuration {g.index}"
        keys.append(_key(ref))
    return keys


def _holds_flown(space, resolver, indices) -> int:
    """How many of the runs of ``indices`` hold at least once (so a sample exercises holds)."""
    from models.dynamics import simulate

    count = 0
    for i in indices:
        sc = Scenario.of(space.lattice, space.unrank(i))
        policy = resolver.policy(sc)
        run = simulate(sc, policy, fuel=20, margins=False)
        count += any(HOLD in (policy(s) or ()) for s in run.states[:-1] if not s.all_landed)
    return count


@pytest.mark.parametrize("hold", OPTIONS)
def test_kernel_agrees_with_python_on_a_seeded_n3_sample(hold):
    resolver = _resolver(hold)
    indices = N3.sample_indices(400, seed=11)
    keys = _compare(N3, resolver, indices)
    assert len(keys) == 400
    if hold == "give_way":
        assert _holds_flown(N3, resolver, indices) > 100


@pytest.mark.parametrize("hold", OPTIONS)
def test_kernel_agrees_with_python_on_a_seeded_n4_sample(hold):
    resolver = _resolver(hold)
    indices = N4.sample_indices(300, seed=4)
    keys = _compare(N4, resolver, indices)
    assert len(keys) == 300
    if hold == "give_way":  # fallback holds are rare: test_fallback_holds_are_flown_by_the_kernel
        assert _holds_flown(N4, resolver, indices) > 50


#: The N = 4 configurations (hex:2, fuel 20) whose runs differ between hold = "fallback" and
#: the paper's rules (outcome, flown or first LoS), found by the kernel over all 122,415.
N4_FALLBACK_DIFFERS = (
    7961, 8198, 19386, 19399, 19426, 19645, 19658, 20286, 20296, 21028, 23728, 30693, 33393, 34790, 34915, 44597,
    48465, 48478, 48499, 48714, 49039, 49254, 53320, 53367, 53368, 53369, 53370, 53371, 55215, 55262, 55263, 55264,
    55265, 55266, 59495, 59620, 67016, 67017, 67018, 67019, 67024, 72362, 72367, 72493, 72498, 78821, 83641, 88461,
    91116, 91117, 91118, 91119, 91124, 96769, 97006, 102255, 102307, 106695, 106700, 107615, 107744, 107752, 107760,
    107768, 107810, 107825, 107840, 107855, 115203,
)


def test_fallback_holds_are_flown_by_the_kernel():
    # A fallback hold is rare (every re-choice blocked): at N = 4 it changes 69 runs.  Each
    # differs from the paper's rules in Python too, and the kernel flies each as Python does.
    resolver, plain = _resolver("fallback"), ImplicitResolver()
    for i in N4_FALLBACK_DIFFERS:
        conf = N4.unrank(i)
        assert _key(run_configuration(HEX2, conf, resolver, fuel=20)) != _key(run_configuration(HEX2, conf, plain, fuel=20))
    assert len(_compare(N4, resolver, N4_FALLBACK_DIFFERS)) == 69
    assert _holds_flown(N4, resolver, N4_FALLBACK_DIFFERS) == 69
    # and nowhere else: the kernel's runs of every other configuration equal the paper's.
    same = [i for i in range(0, len(N4), 1000) if i not in N4_FALLBACK_DIFFERS]
    a = list(kernel.results(N4, resolver, fuel=20, indices=same, workers=1))
    b = list(kernel.results(N4, plain, fuel=20, indices=same, workers=1))
    assert len(same) > 100 and [_key(x) for x in a] == [_key(y) for y in b]


# Exact N = 3 figures (hex:2, fuel 20, all 13,840 configurations), measured with the plain
# Python loop of tests/test_holds.py::_figures (the slow test below re-derives them).
N3_FIGURES = {
    "never": ({"safe": 13840}, 1.0777),
    "fallback": ({"safe": 13840}, 1.0777),
    "give_way": ({"safe": 13322, "loss_of_separation": 6, "livelock": 512}, 1.2657),
}


def _kernel_figures(space, resolver) -> tuple[dict, float]:
    s = kernel.summarise(space, resolver, fuel=20, workers=1)
    counts = {"safe": s.tally.outcomes["safe"], "loss_of_separation": s.tally.outcomes["loss_of_separation"],
              "livelock": s.tally.outcomes["livelock"], "late": s.tally.outcomes["late"]}
    return {k: v for k, v in counts.items() if v}, round(s.tally.inefficiency, 4)


@pytest.mark.parametrize("hold", ("never", *OPTIONS))
def test_kernel_exact_n3_figures(hold):
    counts, ineff = _kernel_figures(N3, _resolver(hold))
    assert (counts, ineff) == N3_FIGURES[hold]
    assert sum(counts.values()) == len(N3) == 13840


@pytest.mark.slow
@pytest.mark.parametrize("hold", OPTIONS)
def test_kernel_and_python_agree_on_every_n3_configuration(hold):
    from tests.test_holds import _figures

    counts, ineff, checked = _figures(_resolver(hold).rules, N3)
    assert checked == 13840 and (counts, round(ineff, 4)) == N3_FIGURES[hold]
    assert _kernel_figures(N3, _resolver(hold)) == N3_FIGURES[hold]


@pytest.mark.parametrize("hold", OPTIONS)
def test_disturbance_kernel_witnesses_equal_the_reference(hold):
    resolver = _resolver(hold)
    indices = N3.sample_indices(60, seed=5)
    got = list(robust_results(N3, resolver, fuel=20, disturbance=Delays(1), indices=indices, workers=1))
    for g in got:
        sc = Scenario.of(HEX2, N3.unrank(g.index))
        assert g.witnesses == canonical_witnesses(sc, resolver.policy(sc), fuel=20, budget=1), g.index
    assert len(got) == 60


@pytest.mark.parametrize("hold", OPTIONS)
def test_compiled_probability_chain_equals_the_reference_with_holds(hold):
    resolver = _resolver(hold)
    fields = ("t", "positions", "headings", "moves", "first", "child", "mask")
    checked = holding = 0
    n2 = ConfigurationSpace(HEX2, 2)  # the reference chain is plain Python: N = 2 keeps it quick
    for index in n2.sample_indices(40, seed=9):
        sc = Scenario.of(HEX2, n2.unrank(index))
        ref = reference_chain(sc, resolver.policy(sc), fuel=20)
        fast = compiled_chain(sc, resolver, fuel=20)
        for f in fields:
            assert getattr(ref, f).tolist() == getattr(fast, f).tolist(), (index, f)
        holding += int((ref.moves == HOLD).any())
        checked += 1
    assert checked == 40 and (hold == "fallback" or holding > 5)


# Any lattice, any hold table, through the chunk engine: tests/test_kernel.py
# (test_any_lattice_any_rules_agree_through_the_chunk_engine, holds=True).


def test_the_kit_draws_every_hold_option_and_only_never_without_holds():
    # What 200 draws show, not what Hypothesis's shrinker picks first (find() returned the
    # minimal example, a heuristic of the library).
    from hypothesis import given, settings

    from checkers.testing.strategies import rule_tables

    def drawn(holds: bool) -> set[str]:
        seen: set[str] = set()

        @settings(max_examples=200, database=None, derandomize=True)
        @given(rules=rule_tables(holds=holds))
        def draw(rules):
            seen.add(rules.hold)

        draw()
        return seen

    seen = {holds: drawn(holds) for holds in (True, False)}
    assert set(OPTIONS) <= seen[True] <= {"never", *OPTIONS} and seen[False] == {"never"}, seen
