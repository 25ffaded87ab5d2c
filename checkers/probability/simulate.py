"""The ``simulate`` engine: Monte Carlo runs under random delays, seeded, with Wilson intervals.

Independent of the chain: each run flies the configuration from ``t = 0`` with
:func:`models.dynamics.step`, drawing in every step ``t < F`` a delay for each airborne
aircraft with probability ``p`` (the resolver's moves are asked from the state, as in a
perfect world; a state's moves are remembered, since a resolver is deterministic).  The
estimate of ``P_LoS(c)`` is the fraction of runs that lost separation, with a Wilson score
interval (:func:`~checkers.probability.base.wilson_interval`) at ``confidence``; the
scenario's interval pools every run (each configuration gets the same number of runs,
so the pooled binomial interval is conservative for the stratified mean).

Random numbers: ``random.Random(f"{seed}:{index}:{p}")`` per configuration and ``p``, so
a configuration's estimate does not depend on which others are in the request.
"""

from __future__ import annotations

import random
from fractions import Fraction
from typing import Iterator

from models.disturbance import Coordinated, PlanFollowing, decide
from models.dynamics import step
from models.state import Scenario, initial_state

from checkers.probability.base import (
    ConfigProbability,
    ProbabilityEngine,
    ProbabilityRequest,
    register,
    wilson_interval,
)
from checkers.probability.chain import request_policy

__all__ = ["SimulateEngine", "simulate_outcomes", "DEFAULT_RUNS"]

DEFAULT_RUNS = 1000


def simulate_outcomes(scenario: Scenario, policy, *, fuel: int, p: float, runs: int, rng: random.Random,
                      memo: dict | None = None) -> tuple[int, int]:
    """``(runs that lost separation, runs that ended in a fuel emergency)`` out of ``runs``.

    Complexity: ``O(runs · F · N^2)`` plus one policy call per distinct state.
    """
    memo = {} if memo is None else memo
    planned = isinstance(policy, PlanFollowing)
    lost = isinstance(policy, Coordinated)  # SPEC §13: p is the loss probability q of each equipped aircraft
    los = fe = 0
    start = initial_state(scenario)
    for _ in range(runs):
        state, t, progress = start, 0, [0] * scenario.n
        while True:
            if lost:
                gone = frozenset(k for k in state.airborne if k in policy.equipped and rng.random() < p)
                key = (state, gone)
                moves = memo.get(key)
                if moves is None:
                    moves = memo[key] = policy.moves(state, gone)
                late = frozenset()
            else:
                key = (state, tuple(progress)) if planned else state
                moves = memo.get(key)
                if moves is None:
                    moves = memo[key] = decide(policy, state, tuple(progress))
                late = frozenset(k for k in state.airborne if rng.random() < p)
            result = step(scenario, state, moves, t, delayed=late)
            for k in state.airborne:
                progress[k] += k not in late
            t += 1
            if result.losses:
                los += 1
                break
            state = result.state
            if state.all_landed:
                break
            if t >= fuel:
                fe += 1
                break
    return los, fe


class SimulateEngine(ProbabilityEngine):
    name = "simulate"
    description = "Monte Carlo: --runs seeded random runs per configuration, Wilson confidence intervals"
    options = frozenset({"runs", "seed", "confidence"})
    estimates = True

    def refuses(self, request: ProbabilityRequest) -> str | None:
        why = super().refuses(request)
        if why is None and request.parametric is not None:
            why = ("{parametric}: a simulation estimates P(LoS) at one p; it cannot give it as a function of p "
                   "(use {engine} exact or storm)")
        if why is None and request.exact:
            why = "{exact}: a simulation estimates, it gives no exact rationals (use {engine} exact or storm)"
        if why is None and request.workers not in (None, 1):
            why = "{workers}: the simulation runs in this process (use {runs} to trade time for precision)"
        return why

    def __init__(self) -> None:
        self._stats: dict = {}

    def stats(self) -> dict:
        return dict(self._stats)

    def results(self, request: ProbabilityRequest) -> Iterator[ConfigProbability]:
        runs = int(request.options.get("runs", DEFAULT_RUNS))
        seed = request.options.get("seed", 0)
        confidence = float(request.options.get("confidence", 0.95))
        self._stats = {"confidence": confidence, "runs_per_configuration": runs, "seed": seed}
        for index in request.indices:
            scenario = Scenario.of(request.lattice, request.space.unrank(index))
            policy = request_policy(request, scenario)
            memo: dict = {}
            los, fe, ilos, ife = [], [], [], []
            for p in request.p_delay:
                rng = random.Random(f"{seed}:{index}:{Fraction(p)}")
                a, b = simulate_outcomes(scenario, policy, fuel=request.fuel, p=float(p), runs=runs, rng=rng, memo=memo)
                los.append(a / runs)
                fe.append(b / runs)
                ilos.append(wilson_interval(a, runs, confidence))
                ife.append(wilson_interval(b, runs, confidence))
            yield ConfigProbability(index=index, p_los=tuple(los), p_fe=tuple(fe), interval_los=tuple(ilos),
                                    interval_fe=tuple(ife), runs=runs)


register(SimulateEngine())
