"""P_LoS(c) and P_FE(c) as exact polynomials in the delay probability p (``check-probability --parametric``).

Every run ends within ``F`` steps, so each probability is a finite sum over delay
histories of ``p^K (1-p)^L``: a polynomial in ``p`` with integer coefficients, of degree
at most ``N·F``.  It is computed on the chain every engine reads, by the backward
induction of the ``exact`` engine with polynomial values:

* compiled path (the resolvers the kernel decides): the state graph of
  :func:`checkers.probability._compiled.explore_graph` and
  :func:`~checkers.probability._compiled.solve_graph_poly`, the coefficients modulo
  2^64 and primes just below 2^64, put together by the Chinese remainder theorem.  How
  many moduli: enough that their product exceeds twice a proven bound on the sum of
  the coefficients' absolute values (:func:`~checkers.probability._compiled.coefficient_bound`);
* plain path (any resolver, and the reference the compiled path is tested against):
  :func:`chain_polynomials`, Python integers over a :class:`~checkers.probability.chain.Chain`.

A polynomial is a tuple of Python ints, the coefficients of ``p^0, p^1, …``, trailing
zeros trimmed; the zero polynomial is ``(0,)`` (:func:`checkers.probability.polynomial.trim`).
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from fractions import Fraction
from typing import Iterator

import numpy as np

from models.state import Scenario

from checkers.probability.base import ConfigProbability, ProbabilityRequest
from checkers.probability.chain import (
    FUEL,
    LOS,
    Chain,
    compiled_refusal,
    exact_sweep,
    kernel_arguments,
    reference_chain,
)
from checkers.probability.polynomial import Poly, trim

__all__ = ["MODULI", "chain_polynomials", "graph_polynomials", "parametric_results", "moduli_for", "LikeliestSchedule",
           "likeliest_schedule", "configuration_chain"]

#: 0 stands for 2^64 (uint64 arithmetic wraps); then the largest primes below 2^64.
MODULI = (0, 2**64 - 59, 2**64 - 83, 2**64 - 95, 2**64 - 179, 2**64 - 189)


def moduli_for(bound: float) -> int:
    """How many of :data:`MODULI` a coefficient of absolute value at most ``bound`` needs.

    Their product must exceed ``2·bound + 1`` (the residues then name one integer in
    ``(-M/2, M/2]``).  ``bound`` is a float from :func:`~._compiled.coefficient_bound`, a
    sum of positive terms (no cancellation): its relative rounding error is below
    ``E·F·2^-53``, far inside the margin ``2^-20`` added here.
    Raises :class:`ValueError` if even all of them are too few.
    """
    need = 2 * bound * (1 + 2.0**-20) + 2
    product = 1
    for r, m in enumerate(MODULI, start=1):
        product *= m or 2**64
        if product > need:
            return r
    raise ValueError(f"coefficients up to {bound:.3g} need more than {len(MODULI)} 64-bit moduli")


def _crt(residues: np.ndarray, r: int) -> Poly:
    """The signed integers with the residues ``residues[0..r-1, j]`` modulo ``MODULI[:r]``, trimmed."""
    mods = [m or 2**64 for m in MODULI[:r]]
    total = math.prod(mods)
    # Garner: x = x_0 + m_0 (x_1' + m_1 (…)), each x_i' from the residues and inverses.
    inverses = [[pow(mods[j], -1, mods[i]) if j < i else 0 for j in range(r)] for i in range(r)]
    out = []
    rows = [residues[i].tolist() for i in range(r)]
    for j in range(residues.shape[1]):
        digits = []
        for i in range(r):
            v = int(rows[i][j])
            for k in range(i):
                v = (v - digits[k]) * inverses[i][k] % mods[i]
            digits.append(v)
        x, scale = 0, 1
        for i in range(r):
            x += digits[i] * scale
            scale *= mods[i]
        out.append(x - total if 2 * x > total else x)
    return trim(out)


def graph_polynomials(index: int, n: int, tables, rules: tuple, fuel: int) -> tuple[Poly, Poly, int, int]:
    """``(P_LoS, P_FE, states, branches)`` of configuration ``index`` on the compiled path.

    ``tables`` / ``rules``: the kernel's tables and :func:`~.chain._rules_tuple` of
    :func:`~.chain.kernel_arguments`.  ``states`` and ``branches``: of the state graph.
    """
    from checkers.probability import _compiled

    tb = tables
    S, E, key, first, moves, child, mask = _compiled.graph_of(index, n, tb.ways, tb.gstart, tb.glen, tb.plan_o,
                                                              tb.plan_d, *rules[1:])
    pop = _compiled.popcounts(n)
    bl, bf = _compiled.coefficient_bound(fuel, S, first, child, mask, pop)
    rl, rf = moduli_for(bl), moduli_for(bf)
    r = max(rl, rf)
    moduli = np.asarray([np.uint64(m) for m in MODULI[:r]], dtype=np.uint64)
    D = n * fuel + 1
    los = np.zeros((r, D), np.uint64)
    fe = np.zeros((r, D), np.uint64)
    _compiled.solve_graph_poly(fuel, n, S, first, child, mask, pop, moduli, np.asarray([rl, rf], np.int64), los, fe)
    return _crt(los, rl), _crt(fe, rf), int(S), int(E)


def chain_polynomials(chain: Chain) -> tuple[Poly, Poly]:
    """``(P_LoS, P_FE)`` of ``chain`` in Python integers: the plain backward induction.

    The reference for :func:`graph_polynomials` and the path of the resolvers the kernel
    does not compile.  Per state the branches are added up by their number ``k`` of
    delayed aircraft, then ``Σ_k p^k (1-p)^(m-k) A_k``.  Complexity
    :math:`O(E·N·F)` big-integer additions.
    """
    n = chain.scenario.n
    pop = [bin(x).count("1") for x in range(1 << n)]
    first, child, mask = chain.first.tolist(), chain.child.tolist(), chain.mask.tolist()
    los: list[list[int]] = [[] for _ in range(chain.states)]
    fe: list[list[int]] = [[] for _ in range(chain.states)]
    for s in range(chain.states - 1, -1, -1):
        lo, hi = first[s], first[s + 1]
        m = (hi - lo).bit_length() - 1
        acc_l: list[list[int]] = [[0] for _ in range(m + 1)]
        acc_f: list[list[int]] = [[0] for _ in range(m + 1)]
        for e in range(lo, hi):
            k, c = pop[mask[e]], child[e]
            if c >= 0:
                _add_into(acc_l[k], los[c])
                _add_into(acc_f[k], fe[c])
            elif c == LOS:
                acc_l[k][0] += 1
            elif c == FUEL:
                acc_f[k][0] += 1
        los[s] = _bernstein_sum(acc_l)
        fe[s] = _bernstein_sum(acc_f)
    return trim(los[0]), trim(fe[0])


def _add_into(acc: list[int], other: list[int]) -> None:
    if len(other) > len(acc):
        acc.extend([0] * (len(other) - len(acc)))
    for j, x in enumerate(other):
        acc[j] += x


def _bernstein_sum(acc: list[list[int]]) -> list[int]:
    """``Σ_k p^k (1-p)^(m-k) acc[k]`` (``m = len(acc) - 1``), by ``R ← R·(1-p) + p^k acc[k]``."""
    out = list(acc[0])
    for k in range(1, len(acc)):
        out.append(0)
        for j in range(len(out) - 1, 0, -1):
            out[j] -= out[j - 1]
        shifted = [0] * k + acc[k]
        _add_into(out, shifted)
    return out


def parametric_results(request: ProbabilityRequest) -> Iterator[ConfigProbability]:
    """One record per index of ``request.indices`` with ``los_polynomial`` / ``fe_polynomial``.

    The compiled path runs on ``request.workers`` threads (the native code releases the
    GIL); the plain path in this thread.
    """
    why = compiled_refusal(request.resolver, request.lattice, request.n)
    if why is not None:
        for index in request.indices:
            scenario = Scenario.of(request.lattice, request.space.unrank(index))
            chain = reference_chain(scenario, request.resolver.disturbed_policy(scenario), fuel=request.fuel)
            los, fe = chain_polynomials(chain)
            yield _record(index, los, fe, chain.states, chain.branches)
        return
    from checkers.probability.chain import _rules_tuple, ensure_probability_compiled

    ensure_probability_compiled()  # the chain's kernel (and its stale-cache check), not the nominal flight
    args = kernel_arguments(request.space, request.resolver, request.fuel)
    rules = _rules_tuple(args)

    def work(index: int):
        return graph_polynomials(index, request.n, args["tables"], rules, request.fuel)

    indices = list(request.indices)
    workers = max(1, request.workers or 1)
    if workers == 1:
        for index in indices:
            yield _record(index, *work(index))
        return
    with ThreadPoolExecutor(max_workers=workers) as pool:
        window = 64 * workers
        futures = [pool.submit(work, i) for i in indices[:window]]
        nxt = len(futures)
        try:
            for j, index in enumerate(indices):
                out = futures[j].result()
                futures[j] = None
                if nxt < len(indices):
                    futures.append(pool.submit(work, indices[nxt]))
                    nxt += 1
                yield _record(index, *out)
        finally:
            for f in futures:
                if f is not None:
                    f.cancel()


def configuration_chain(request: ProbabilityRequest, index: int) -> Chain:
    """The chain of configuration ``index`` (compiled where the kernel decides the resolver)."""
    from checkers.probability.chain import compiled_chain

    scenario = Scenario.of(request.lattice, request.space.unrank(index))
    if compiled_refusal(request.resolver, request.lattice, request.n) is None:
        return compiled_chain(scenario, request.resolver, fuel=request.fuel)
    return reference_chain(scenario, request.resolver.disturbed_policy(scenario), fuel=request.fuel)


def _record(index: int, los: Poly, fe: Poly, states: int, branches: int) -> ConfigProbability:
    return ConfigProbability(index=index, p_los=(), p_fe=(), los_polynomial=los, fe_polynomial=fe, states=states,
                             branches=branches)


@dataclass(frozen=True)
class LikeliestSchedule:
    """The most probable delay history of one configuration that ends in ``kind``, at ``p``.

    ``schedule``: its delays ``(t, aircraft)`` sorted (``models.disturbance.fly`` replays
    it); ``probability``: the exact probability of that history, ``p^K (1-p)^L``;
    ``None`` fields when no history ends that way.
    """

    schedule: tuple[tuple[int, int], ...] | None
    probability: Fraction


def likeliest_schedule(chain: Chain, p: Fraction, *, kind: int = LOS) -> LikeliestSchedule:
    """The Viterbi pass over ``chain``: the most probable history ending in ``kind`` (:data:`LOS` or :data:`FUEL`).

    The backward induction of :func:`~.chain.solve_exact` with a maximum instead of a sum
    (integer numerators over ``b^(N(F-t))`` for ``p = a/b``: every comparison exact); ties
    go to the first branch in the chain's order (fewest delays first within a state, by
    :func:`models.disturbance.delay_sets`).  Then forward from the initial state along
    the chosen branches.  Complexity :math:`O(E)` big-integer products.
    """
    b, n, F, pop, weight, first, child, mask, tt = exact_sweep(chain, p)
    best = [0] * chain.states
    arg = [-1] * chain.states
    for s in range(chain.states - 1, -1, -1):
        lo, hi = first[s], first[s + 1]
        m = (hi - lo).bit_length() - 1
        end = b ** (n * (F - tt[s] - 1))
        top, where = 0, -1
        for e in range(lo, hi):
            c = child[e]
            value = best[c] if c >= 0 else (end if c == kind else 0)
            v = weight[m][pop[mask[e]]] * value
            if v > top:
                top, where = v, e
        best[s], arg[s] = top, where
    if best[0] == 0:
        return LikeliestSchedule(None, Fraction(0))
    schedule, s = [], 0
    while True:
        e = arg[s]
        schedule += [(tt[s], k) for k in chain.delayed(s, e)]
        if child[e] < 0:
            break
        s = child[e]
    return LikeliestSchedule(tuple(sorted(schedule)), Fraction(best[0], b ** (n * F)))
