"""One configuration's Markov chain under random delays (SPEC §10), and its probabilities.

The chain is :func:`models.disturbance.successors` unrolled from ``t = 0``: a state is a
pair ``(t, collective state)`` (states reached along different delay histories are merged
on it), a branch is a delay set of the state's airborne aircraft, with probability
``p^k (1-p)^(m-k)`` for ``k`` of ``m`` delayed, and three absorbing outcomes end the
branches: loss of separation, all landed, fuel emergency (``t + 1 = F`` with someone
airborne).  It is acyclic (``t`` grows), of depth at most ``F``.

Two builders give the same :class:`Chain`, state for state and branch for branch (a test
pins them together): :func:`reference_chain`, plain Python over ``successors`` for any
resolver, and the compiled :func:`compiled_chain` for the resolvers the numba kernel
decides (implicit with lookahead 1, collaborative).  Every engine reads the chain: the
``exact`` engine's backward induction (:func:`solve_floats`, :func:`solve_exact`), the
``storm`` engine's sparse matrix, the PRISM export.  The state numbering: layer by layer
in ``t``, within a layer ascending in the packed key of :func:`pack` (aircraft ``k`` in
bits ``k·b …``: ``p·6 + h + 1``, 0 once landed).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from fractions import Fraction
from typing import Sequence

import numpy as np

from models.disturbance import Coordinated, PlanFollowing, decide, lost_successors, successors
from models.dynamics import FUEL_EMERGENCY, LOSS_OF_SEPARATION, SAFE
from models.state import Scenario, State, initial_state

__all__ = ["Chain", "LOS", "SAFE_END", "FUEL", "reference_chain", "request_policy", "compiled_chain", "compiled_refusal",
           "ensure_probability_compiled", "solve_block", "exact_sweep", "key_bits", "pack", "solve_floats", "solve_exact", "branch_weights"]

#: Absorbing children of a branch; a state of the chain is an index >= 0.
LOS, SAFE_END, FUEL = -1, -2, -3
_OUTCOME_CODE = {LOSS_OF_SEPARATION: LOS, SAFE: SAFE_END, FUEL_EMERGENCY: FUEL}


def key_bits(vertices: int) -> int:
    """Bits of one aircraft's slot in a packed key (``p·6 + h + 1 ≤ 6V``)."""
    return (6 * vertices).bit_length()


def pack(state: State, bits: int) -> int:
    """The packed key of ``state`` (a Python int: no width limit here)."""
    key = 0
    for k, (p, h) in enumerate(zip(state.positions, state.headings)):
        if p is not None:
            key |= (p * 6 + h + 1) << (bits * k)
    return key


@dataclass(frozen=True, eq=False)
class Chain:
    """The DTMC of one configuration.

    ``t[s]``, ``positions[s, k]``, ``headings[s, k]`` (-1 once landed) and ``moves[s, k]``
    (the decided move, -1 once landed) per state ``s``; state 0 is the initial state.
    The branches of ``s`` are ``first[s] .. first[s+1]-1``: ``mask[e]`` (bit ``b``: the
    ``b``-th airborne aircraft of ``s`` is delayed) and ``child[e]``, a state or
    :data:`LOS` / :data:`SAFE_END` / :data:`FUEL`.
    """

    scenario: Scenario
    fuel: int
    t: np.ndarray
    positions: np.ndarray
    headings: np.ndarray
    moves: np.ndarray
    first: np.ndarray
    child: np.ndarray
    mask: np.ndarray
    #: ``progress[s, k]``: aircraft ``k``'s undelayed steps so far, for a plan-following
    #: policy (part of its state: states are merged on (t, state, progress)); else ``None``.
    progress: np.ndarray | None = None
    #: SPEC §13: the equipped aircraft when the branches are lost rounds (mask bit ``b``: the
    #: ``b``-th airborne *equipped* aircraft loses its round); ``None`` for delays.
    equipped: tuple[int, ...] | None = None

    @property
    def states(self) -> int:
        return int(self.t.shape[0])

    @property
    def branches(self) -> int:
        return int(self.child.shape[0])

    def airborne(self, s: int) -> tuple[int, ...]:
        return tuple(int(k) for k in np.flatnonzero(self.positions[s] >= 0))

    def delayed(self, s: int, e: int) -> tuple[int, ...]:
        """The aircraft delayed (or, with ``equipped``, that lose their round) on branch ``e`` of state ``s``."""
        air = self.airborne(s)
        if self.equipped is not None:
            air = tuple(a for a in air if a in self.equipped)
        return tuple(a for b, a in enumerate(air) if int(self.mask[e]) >> b & 1)


def request_policy(request, scenario: Scenario):
    """The policy a probability request flies: under lost rounds (``request.lost``, SPEC §13)
    the fleet's :class:`~models.disturbance.Coordinated` policy, else the one flown under delays."""
    if request.lost:
        return request.resolver.coordinated(scenario)
    return request.resolver.disturbed_policy(scenario)


def reference_chain(scenario: Scenario, policy, *, fuel: int) -> Chain:
    """The chain built with :func:`models.disturbance.successors` (plain Python, any resolver).

    ``policy`` is a state-only :data:`~models.dynamics.Policy` or a
    :class:`~models.disturbance.PlanFollowing` (the strategic resolver's
    ``disturbed_policy``), whose states also carry each aircraft's progress.
    Complexity: one policy call per state and ``2^m`` reference steps per state.
    """
    bits = key_bits(scenario.lattice.size)
    n = scenario.n
    planned = isinstance(policy, PlanFollowing)
    # A Coordinated policy (SPEC §13) branches on who loses the round: mask bit b is then the
    # b-th airborne *equipped* aircraft, and the weights are read the same way (k of m).
    lost = isinstance(policy, Coordinated)
    branching = lost_successors if lost else successors
    layer = [(initial_state(scenario), (0,) * n)]
    t_of, pos, head, mv, first, child, mask, prog = [], [], [], [], [], [], [], []
    base = 0
    for t in range(fuel):
        if not layer:
            break
        nxt: dict = {}
        pending = []
        for state, progress in layer:
            branches = branching(scenario, policy, state, t, fuel=fuel, progress=progress)
            moves = policy.moves(state, frozenset()) if lost else decide(policy, state, progress)
            prog.append(progress)
            t_of.append(t)
            pos.append([-1 if p is None else p for p in state.positions])
            head.append([-1 if h is None else h for h in state.headings])
            mv.append([-1 if d is None else d for d in moves])
            first.append(len(child))
            for msk, b in enumerate(branches):
                mask.append(msk)
                if b.outcome is not None:
                    child.append(_OUTCOME_CODE[b.outcome])
                else:
                    key = (pack(b.step.state, bits), b.progress if planned else ())
                    nxt[key] = (b.step.state, b.progress)
                    child.append(None)
                    pending.append((len(child) - 1, key))
        keys = sorted(nxt)
        base += len(layer)
        index = {key: base + i for i, key in enumerate(keys)}
        for e, key in pending:
            child[e] = index[key]
        layer = [nxt[key] for key in keys]
    first.append(len(child))
    shape = (len(t_of), n)
    return Chain(scenario=scenario, fuel=fuel, t=np.asarray(t_of, dtype=np.int32),
                 positions=np.asarray(pos, dtype=np.int64).reshape(shape),
                 headings=np.asarray(head, dtype=np.int64).reshape(shape),
                 moves=np.asarray(mv, dtype=np.int8).reshape(shape), first=np.asarray(first, dtype=np.int64),
                 child=np.asarray(child, dtype=np.int64), mask=np.asarray(mask, dtype=np.int16),
                 progress=np.asarray(prog, dtype=np.int64).reshape(shape) if planned else None,
                 equipped=tuple(sorted(policy.equipped)) if lost else None)


# -- compiled -----------------------------------------------------------------------
def compiled_refusal(resolver, lattice, n: int) -> str | None:
    """Why the compiled builder cannot take ``resolver`` on ``lattice`` with ``n`` aircraft."""
    from checkers.explore import kernel

    why = kernel.unavailable() or kernel.refuses(resolver=resolver, lattice=lattice, n=n)
    if why is not None:
        return why
    if getattr(resolver, "name", None) == "mixed":  # the kernel's mode 3; the compiled chain has no mixed step
        return "the compiled chain does not fly a mixed fleet (SPEC §13): the reference chain does"
    rules = getattr(resolver, "rules", None)
    if getattr(rules, "lookahead", 1) == 2:  # the kernel flies look-ahead 2; the compiled chain does not (yet)
        return "the compiled chain decides with lookahead 1 only (the rules ask for lookahead 2)"
    if n * key_bits(lattice.size) > 62:
        return f"{n} aircraft on {lattice.size} vertices do not fit the compiled chain's 62-bit state key"
    if n > 14:
        return f"{n} aircraft: 2^{n} delay sets per state"
    return None


def kernel_arguments(space, resolver, fuel: int) -> dict:
    """The compiled builder's tables for ``space`` under ``resolver`` (the kernel's own tables)."""
    from checkers.explore.kernel import _tables

    tables = _tables(space, resolver)
    by_rank = np.empty(tables.n, dtype=np.int64)
    by_rank[tables.prio] = np.arange(tables.n)
    return dict(tables=tables, fuel=fuel, by_rank=by_rank, bits=key_bits(tables.V))


def _rules_tuple(a: dict) -> tuple:
    tb = a["tables"]
    return (a["fuel"], tb.mode, tb.prio, a["by_rank"], tb.V, tb.nbrs, tb.nav, tb.init, tb.gw, tb.turn, tb.rech,
            tb.fb, tb.copt, tb.ccnt, a["bits"])


def solve_block(indices: np.ndarray, arguments: dict, weights: np.ndarray, los: np.ndarray, fe: np.ndarray,
                states: np.ndarray, branches: np.ndarray, stop: np.ndarray | None = None) -> None:
    """The probabilities of the configurations ``indices`` (canonical, int64), in native code.

    Parameters
    ----------
    indices
        Canonical indices into the space of ``arguments`` (:func:`kernel_arguments`).
    arguments
        The compiled rules of one space, resolver and fuel (:func:`kernel_arguments`).
    weights
        :func:`branch_weights` of the delay probabilities.
    los, fe
        ``(len(indices), P)`` float outputs: P(loss of separation), P(fuel emergency) per probability.
    states, branches
        ``len(indices)`` int64 outputs: the size of each configuration's state graph.
    stop
        A one-element ``uint8`` array another thread sets on Ctrl-C: the block returns early
        (its outputs incomplete), so the caller checks ``stop[0]``.

    Returns
    -------
    None
        The outputs are written in place (the GIL is released meanwhile).
    """
    from checkers.probability import _compiled

    tb = arguments["tables"]
    _compiled.block(indices, tb.n, tb.ways, tb.gstart, tb.glen, tb.plan_o, tb.plan_d, *_rules_tuple(arguments),
                    weights, los, fe, states, branches, stop)


def compiled_chain(scenario: Scenario, resolver, *, fuel: int, arguments: dict | None = None) -> Chain:
    """The chain of ``scenario`` built in native code (see :func:`compiled_refusal`)."""
    from checkers.probability import _compiled

    ensure_probability_compiled()
    if arguments is None:
        from checkers.explore.kernel import _tables

        tables = _tables(None, resolver, lattice=scenario.lattice, n=scenario.n, priorities=scenario.priorities)
        by_rank = np.empty(tables.n, dtype=np.int64)
        by_rank[tables.prio] = np.arange(tables.n)
        arguments = dict(tables=tables, fuel=fuel, by_rank=by_rank, bits=key_bits(tables.V))
    n = scenario.n
    orig = np.asarray(scenario.origins, dtype=np.int64)
    dest = np.asarray(scenario.destinations, dtype=np.int64)
    S, E, key, t_of, first, moves, child, mask = _compiled.explore(n, orig, dest, *_rules_tuple(arguments))
    bits = arguments["bits"]
    slots = (key[:, None] >> (bits * np.arange(n, dtype=np.int64))[None, :]) & ((1 << bits) - 1)
    alive = slots > 0
    positions = np.where(alive, (slots - 1) // 6, -1)
    headings = np.where(alive, (slots - 1) % 6, -1)
    return Chain(scenario=scenario, fuel=fuel, t=t_of.copy(), positions=positions, headings=headings,
                 moves=moves.copy(), first=first.copy(), child=child.copy(), mask=mask.copy())


# -- probabilities ------------------------------------------------------------------
def branch_weights(ps: Sequence[float], n: int) -> np.ndarray:
    """``w[i, m, k] = p_i^k (1-p_i)^(m-k)`` (floats; ``0^0 = 1``), ``m, k ≤ n``."""
    w = np.zeros((len(ps), n + 1, n + 1))
    for i, p in enumerate(ps):
        p = float(p)
        for m in range(n + 1):
            for k in range(m + 1):
                w[i, m, k] = p**k * (1.0 - p) ** (m - k)
    return w


def solve_floats(chain: Chain, ps: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """``(P_LoS, P_FE)`` from the initial state, one entry per ``p`` (backward induction)."""
    from checkers.probability import _compiled

    n = chain.scenario.n
    p_los = np.empty((chain.states, len(ps)))
    p_fe = np.empty((chain.states, len(ps)))
    _compiled.solve(chain.states, chain.first, chain.child, chain.mask, branch_weights(ps, n),
                    _compiled.popcounts(n), p_los, p_fe)
    return p_los[0].copy(), p_fe[0].copy()


def exact_sweep(chain: Chain, p: Fraction) -> tuple:
    """What a backward sweep in integer numerators over ``b^(N·(F-t))`` needs, for ``p = a/b``:
    ``(b, N, F, popcount by mask, weight[m][k], first, child, mask, t)`` as Python lists
    (:func:`solve_exact`, and the Viterbi pass of :mod:`checkers.probability.parametric`)."""
    p = Fraction(p)
    a, b = p.numerator, p.denominator
    n, F = chain.scenario.n, chain.fuel
    pop = [bin(x).count("1") for x in range(1 << n)]
    weight = [[a**k * (b - a) ** (m - k) * b ** (n - m) for k in range(m + 1)] for m in range(n + 1)]
    return (b, n, F, pop, weight, chain.first.tolist(), chain.child.tolist(), chain.mask.tolist(),
            chain.t.tolist())


def solve_exact(chain: Chain, p: Fraction) -> tuple[Fraction, Fraction]:
    """``(P_LoS, P_FE)`` as exact rationals for a rational ``p = a/b``.

    Every value at time ``t`` has denominator dividing ``D_t = b^(N·(F-t))``, so the sweep
    keeps integer numerators over ``D_t``: a branch of ``k`` of ``m`` delayed from time
    ``t`` weighs ``a^k (b-a)^(m-k) b^(N-m)`` over ``b^N``.  One reduction at the end; no
    gcd per operation.  Complexity :math:`O(E)` big-integer products.
    """
    b, n, F, pop, weight, first, child, mask, tt = exact_sweep(chain, p)
    los = [0] * chain.states
    fe = [0] * chain.states
    for s in range(chain.states - 1, -1, -1):
        lo, hi = first[s], first[s + 1]
        m = (hi - lo).bit_length() - 1
        end = b ** (n * (F - tt[s] - 1))  # D_{t+1}: the numerator of probability 1 one step on
        x = y = 0
        for e in range(lo, hi):
            w = weight[m][pop[mask[e]]]
            c = child[e]
            if c >= 0:
                x += w * los[c]
                y += w * fe[c]
            elif c == LOS:
                x += w * end
            elif c == FUEL:
                y += w * end
        los[s], fe[s] = x, y
    d0 = b ** (n * F)
    return Fraction(los[0], d0), Fraction(fe[0], d0)


# -- compiled once per process ------------------------------------------------------
# The probability kernel's functions used to compile on their first call, wherever that
# fell: inside a worker thread, or under a signal that landed in numba's compiler and left
# the function broken for the rest of the process (issue 27).
_LOCK = threading.Lock()
_ready = False


def ensure_probability_compiled(*, announce: bool = True) -> float:
    """Compile (or load from numba's cache) the probability kernel once; seconds spent.

    Complexity: a few seconds the first time on a machine (numba's cache), then a load.
    """
    global _ready
    with _LOCK:
        if _ready:
            return 0.0
        from models.lattice import hex_lattice
        from models.traffic import ConfigurationSpace
        from resolvers.registry import make_resolver

        from checkers.explore.kernel import compile_announced
        from checkers.probability import _compiled

        # Not the nominal kernel's ensure_compiled: the chain shares only the decision
        # (inlined) with it, and a first check-probability would compile the whole nominal
        # flight for nothing (17 s on 2 cores).

        def warm() -> None:  # the calls compiled_chain, solve_floats and ExactEngine make
            space = ConfigurationSpace(hex_lattice(1), 2, min_len=1)
            args = kernel_arguments(space, make_resolver("implicit"), 3)
            rules = _rules_tuple(args)
            weights = branch_weights([0.1], 2)
            S, _, _, _, first, _, child, mask = _compiled.explore(2, np.array([0, 1]), np.array([1, 0]), *rules)
            _compiled.solve(S, first, child, mask, weights, _compiled.popcounts(2), np.empty((S, 1)),
                            np.empty((S, 1)))
            tb = args["tables"]
            out = [np.empty((1, 1)), np.empty((1, 1)), np.empty(1, np.int64), np.empty(1, np.int64)]
            _compiled.block(np.zeros(1, np.int64), 2, tb.ways, tb.gstart, tb.glen, tb.plan_o, tb.plan_d, *rules,
                            weights, *out)

        seconds = compile_announced("probability kernel", ("explore", "solve", "block"), warm, announce=announce,
                                     module=_compiled)
        _ready = True
        return seconds
