"""Decision records of a run: why the resolver made each move (the optional ``"decisions"`` key).

:func:`run_decisions` asks the resolver, at every state of a run, *why* it makes its
moves (the resolver's ``decision_recorder``, see :mod:`resolvers.implicit`,
:mod:`resolvers.collaborative`, :mod:`resolvers.strategic`).  Kept apart from
:mod:`checkers.traces.explain` (the words) so that :mod:`checkers.traces.format` can
record decisions without importing the explanation, and the explanation can read the
format without a cycle.

May import: ``models``, ``resolvers``.
"""

from __future__ import annotations

from models.disturbance import DisturbedRun, PlanFollowing, decide
from models.dynamics import Run
from models.state import HOLD

__all__ = ["run_decisions"]


# -- recording ----------------------------------------------------------------------
def _generic_recorder(resolver, scenario):
    """Moves only, for a resolver without a ``decision_recorder``."""
    policy = resolver.policy(scenario)
    coords = scenario.lattice.coords

    def record(state) -> dict:
        moves = policy(state)
        return {
            "round": None,
            "aircraft": [
                None if p is None else {"at": list(coords[p]), "heading": h, "move": d}
                for p, h, d in zip(state.positions, state.headings, moves)
            ],
        }

    return record


def _following_recorder(policy, scenario, run):
    """Moves only, for a plan-following policy in a disturbed run: the plan's move of each
    aircraft at its progress (its undelayed steps so far, read from the run's delays)."""
    coords = scenario.lattice.coords
    progress = [[0] * scenario.n]
    for t in range(run.end_t):
        progress.append([c + (run.states[t].positions[k] is not None and k not in run.delayed[t])
                         for k, c in enumerate(progress[-1])])

    def record(t: int) -> dict:
        state = run.states[t]
        moves = decide(policy, state, tuple(progress[t]))
        return {"round": None, "aircraft": [None if p is None else {"at": list(coords[p]), "heading": h, "move": d}
                                            for p, h, d in zip(state.positions, state.headings, moves)]}

    return record


def run_decisions(run: Run | DisturbedRun, resolver) -> list[dict]:
    """The ``"decisions"`` of ``run``: one entry per step ``t → t+1``, ``t = 0 … end − 1``.

    Each entry is ``{"t", "round", "aircraft"}`` as the resolver records it; every
    recorded ``move`` is checked against the heading the run actually flew
    (``RuntimeError`` if a record disagrees: the record would explain another run).
    In a disturbed run (SPEC §10) the records are what was *decided*: a delayed aircraft
    is checked to have stayed on its vertex instead, and a non-compliant one is not
    checked against its record (it flew its nominal move).  Under lost rounds (SPEC §13) a
    step's record is the decision with those aircraft unequipped, and its entry lists them
    under ``"lost"``.
    Complexity: one resolver decision per step.
    """
    scenario = run.scenario
    disturbed = isinstance(run, DisturbedRun)
    following = None
    if disturbed and hasattr(resolver, "disturbed_policy"):
        policy = resolver.disturbed_policy(scenario)
        following = policy if isinstance(policy, PlanFollowing) else None
    maker = getattr(resolver, "decision_recorder", None)
    if following is not None:  # a plan followed by progress (SPEC §10): its moves, read as flown
        record = _following_recorder(following, scenario, run)
    else:
        record = maker(scenario) if maker is not None else _generic_recorder(resolver, scenario)
    lost_at: dict[int, frozenset[int]] = {}
    for t, i in getattr(run, "lost", ()):  # SPEC §13: who lost the round of each step
        lost_at[t] = lost_at.get(t, frozenset()) | {i}
    out = []
    for t in range(run.end_t):
        if t in lost_at:
            rec = record(run.states[t], lost_at[t])
        else:
            rec = record(run.states[t]) if following is None else record(t)
        flown = run.arrival_headings[t + 1]
        late = run.delayed[t] if disturbed else frozenset()
        for k, a in enumerate(rec["aircraft"]):
            if (a is None) != (run.states[t].positions[k] is None):
                raise RuntimeError(f"decision record at t={t} for aircraft {k} disagrees with the run")
            if a is None or (disturbed and k == run.noncompliant):
                continue
            stayed = run.arrivals[t + 1][k] == run.states[t].positions[k]
            # A hold (SPEC §11) is flown as a delay: it stays, its heading kept.
            if not (stayed if k in late or a["move"] == HOLD else a["move"] == flown[k]):
                raise RuntimeError(f"decision record at t={t} for aircraft {k} disagrees with the run")
        out.append({"t": t, "round": rec["round"], "aircraft": rec["aircraft"],
                    **({"lost": sorted(lost_at[t])} if t in lost_at else {})})
    return out
