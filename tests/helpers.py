"""Small builders for hand-worked scenarios (not strategies: those are checkers.strategies)."""

from __future__ import annotations

import ast
import functools
from pathlib import Path

from hypothesis import event

from models.lattice import DIRECTION_NAMES, Lattice
from models.state import Scenario, State
from models.traffic import Configuration

__all__ = ["scenario_at", "D", "Hits", "interrupt_exact_engine_after", "every_outcome", "package_trees", "ROOT",
           "PACKAGES", "reference_witnesses"]

#: The checkout's root (the folder of ``pyproject.toml``).
ROOT = Path(__file__).resolve().parent.parent
#: The four packages, in the order of their layers.
PACKAGES = ("models", "resolvers", "proofs", "checkers")

#: Direction index by compass name, to keep hand-worked tests readable.
D = {name: i for i, name in enumerate(DIRECTION_NAMES)}


def scenario_at(lattice: Lattice, aircraft) -> tuple[Scenario, State]:
    """``aircraft``: list of ``(position, heading name, destination)`` in priority order.

    The configuration's origins are the given positions, so the state is a valid t=0-like
    state with hand-chosen headings.
    """
    conf = Configuration.from_coords(lattice, [(p, d) for p, _, d in aircraft])
    scenario = Scenario.of(lattice, conf)
    state = State(
        positions=tuple(lattice.vertex(*p) for p, _, _ in aircraft),
        headings=tuple(D[h] for _, h, _ in aircraft),
    )
    return scenario, state


class Hits:
    """Counts, across all the examples of a hypothesis test, the checks that really ran.

    A property whose assertions sit in a loop over a possibly empty list (or behind an
    ``if``) passes vacuously when no example reaches them.  Decorate the test with
    :meth:`require` (outermost, above ``@settings``/``@given``) and call the object where
    the real check happens; the test then fails unless it was called ``minimum`` times.
    Each call is also a hypothesis ``event`` (shown by ``pytest --hypothesis-show-statistics``).
    """

    def __init__(self, minimum: int, what: str) -> None:
        self.minimum = minimum
        self.what = what
        self.count = 0

    def __call__(self, what: str | None = None) -> None:
        self.count += 1
        event(what or self.what)

    def require(self, test):
        @functools.wraps(test)
        def run(*args, **kwargs):
            self.count = 0
            test(*args, **kwargs)
            assert self.count >= self.minimum, (
                f"{test.__name__}: the check ({self.what}) ran only {self.count} times, "
                f"need {self.minimum}: the property was barely exercised")

        return run


def interrupt_exact_engine_after(monkeypatch, k: int) -> None:
    """Make the exact probability engine raise ``KeyboardInterrupt`` after its ``k``-th
    configuration (as a Ctrl-C between two records would), without any signal."""
    from checkers.probability import exact

    original = exact.ExactEngine.results

    def interrupted(self, request):
        for i, r in enumerate(original(self, request)):
            if i == k:
                raise KeyboardInterrupt
            yield r

    monkeypatch.setattr(exact.ExactEngine, "results", interrupted)


def every_outcome(space, resolver, *, fuel: int = 20, resample: int = 300, seed: int = 3) -> dict[str, int]:
    """The outcome counts of every configuration of ``space``, from the compiled explorer
    (what ``check-safety`` runs), with the plain simulator flying again its first
    violations of each kind and a seeded sample of ``resample``: the same outcome each.

    The compiled explorer equals the simulator on drawn rule tables, lattices and both
    kernel resolvers (tests/test_kernel.py); the simulator over a whole N = 3 space costs
    seconds of CPU per resolver, the explorer milliseconds.
    """
    from checkers.explore import kernel
    from checkers.results import run_configuration

    summary = kernel.summarise(space, resolver, fuel=fuel, workers=1)
    tally = summary.tally
    assert summary.complete and summary.overflow == 0 and tally.configurations == len(space)
    again = sorted({*space.sample_indices(min(resample, len(space)), seed=seed),
                    *(i for firsts in summary.violations.values() for i in firsts)})
    compiled = [r.outcome for r in kernel.results(space, resolver, fuel=fuel, indices=again)]
    simulated = [run_configuration(space.lattice, space.unrank(i), resolver, fuel=fuel).outcome for i in again]
    assert compiled == simulated and len(again) >= min(resample, len(space))
    return dict(tally.outcomes)


@functools.cache
def package_trees() -> dict[Path, ast.Module]:
    """Every source file of the four packages (by path, in :data:`PACKAGES` order, sorted
    within each), parsed once per process when a test first asks.

    Not at import: every xdist worker imports every test module to collect it, and two
    modules parsing the 165 files there cost each worker about 1 s of CPU.
    """
    return {path: ast.parse(path.read_text(), filename=str(path))
            for package in PACKAGES for path in sorted((ROOT / package).rglob("*.py"))}


def reference_witnesses(scenario, policy, *, fuel: int, budget: int):
    """:func:`models.disturbance.canonical_witnesses`, the definition, with a state-only
    ``policy`` deciding each state once.

    The definition re-flies every schedule from ``t = 0``, so its runs pass through the same
    states again and again.  For the implicit and collaborative resolvers the moves are a
    function of the state (SPEC §5), so a cache of them changes no schedule and no run (30 %
    of the reference's time at N = 2, K = 2).  Only for such policies: one that keeps a
    history (dynamic priorities) must go to ``canonical_witnesses`` itself.  A
    :class:`~models.disturbance.PlanFollowing` policy (which also reads progress) is left as is.
    """
    from models.disturbance import PlanFollowing, canonical_witnesses

    if not isinstance(policy, PlanFollowing):
        policy = functools.lru_cache(maxsize=None)(policy)
    return canonical_witnesses(scenario, policy, fuel=fuel, budget=budget)
