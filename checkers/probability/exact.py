"""The ``exact`` engine: backward induction over each configuration's chain (ours).

For the resolvers the numba kernel decides (implicit with lookahead 1, collaborative)
the chain is built and solved in native code, a block of configurations per call, with
no Python object per state (:func:`checkers.probability.chain.solve_block`); blocks run on
``workers`` threads (the compiled code releases the GIL).  Any other resolver goes
through the plain transition function (:func:`~checkers.probability.chain.reference_chain`),
one configuration at a time.  Floats by default; with ``request.exact`` each chain is
also solved in exact rational arithmetic (:func:`~checkers.probability.chain.solve_exact`).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from typing import Iterator

import numpy as np

from models.state import Scenario

from checkers.interrupts import on_stop_signal
from checkers.probability.base import ConfigProbability, ProbabilityEngine, ProbabilityRequest, register
from checkers.probability.chain import (
    branch_weights,
    compiled_chain,
    compiled_refusal,
    ensure_probability_compiled,
    kernel_arguments,
    reference_chain,
    request_policy,
    solve_block,
    solve_exact,
    solve_floats,
)

__all__ = ["ExactEngine"]

#: Configurations per native call (a progress step, the unit of work of a thread, and how
#: long a Ctrl-C waits: the native code does not see signals), by N: about a second each.
BLOCKS = {2: 512, 3: 256, 4: 32}


def block_size(n: int) -> int:
    return BLOCKS.get(n, 4 if n > 4 else 512)


class ExactEngine(ProbabilityEngine):
    name = "exact"
    description = ("ours: backward induction over the chain of (t, state), compiled for the implicit and "
                   "collaborative resolvers (floats; rationals with --exact)")

    def __init__(self) -> None:
        self._stats: dict = {}

    def unavailable(self) -> str | None:
        return None  # the plain path needs nothing; the compiled one numba (checked per request)

    def stats(self) -> dict:
        return dict(self._stats)

    def prepare(self, request: ProbabilityRequest) -> None:
        self._stats = {}  # an interrupt here must not report the previous run's figures
        if compiled_refusal(request.resolver, request.lattice, request.n) is None:
            ensure_probability_compiled()  # what the compiled paths (floats, exact, parametric) run

    def results(self, request: ProbabilityRequest) -> Iterator[ConfigProbability]:
        why = compiled_refusal(request.resolver, request.lattice, request.n)
        self._stats = {"path": "compiled" if why is None else "reference",
                       **({} if why is None else {"reference_because": why})}
        if request.parametric is not None:
            from checkers.probability.parametric import parametric_results

            self._stats["parametric"] = request.parametric
            yield from parametric_results(request)
        elif why is not None:
            yield from self._reference(request)
        elif request.exact:
            yield from self._compiled_exact(request)
        else:
            yield from self._compiled_blocks(request)

    # -- compiled, floats: blocks of configurations in native code --------------------
    def _compiled_blocks(self, request: ProbabilityRequest) -> Iterator[ConfigProbability]:
        ensure_probability_compiled()
        args = kernel_arguments(request.space, request.resolver, request.fuel)
        weights = branch_weights([float(p) for p in request.p_delay], request.n)
        P = len(request.p_delay)
        indices = np.asarray(list(request.indices), dtype=np.int64)

        stop = np.zeros(1, np.uint8)  # set by Ctrl-C (on_stop_signal): the compiled loop polls it

        def work(chunk: np.ndarray):
            los = np.empty((len(chunk), P))
            fe = np.empty((len(chunk), P))
            states = np.empty(len(chunk), np.int64)
            branches = np.empty(len(chunk), np.int64)
            solve_block(chunk, args, weights, los, fe, states, branches, stop)
            if stop[0]:  # the block returned early: its figures are incomplete
                raise KeyboardInterrupt("interrupted")
            return los, fe, states, branches

        with on_stop_signal(lambda: stop.__setitem__(0, 1)):
            yield from self._run_blocks(request, indices, work)

    def _run_blocks(self, request: ProbabilityRequest, indices: np.ndarray, work) -> Iterator[ConfigProbability]:
        """``work`` on blocks of ``indices``, in this thread or on ``request.workers`` threads, in order."""
        size = block_size(request.n)
        chunks = [indices[i:i + size] for i in range(0, len(indices), size)]
        workers = max(1, request.workers or 1)
        self._stats["threads"] = workers
        if workers == 1:
            done = map(work, chunks)
            yield from _records(chunks, done)
            return
        with ThreadPoolExecutor(max_workers=workers) as pool:
            futures = [pool.submit(work, c) for c in chunks[:2 * workers]]
            nxt = len(futures)
            try:
                for i, chunk in enumerate(chunks):
                    out = futures[i].result()
                    if nxt < len(chunks):
                        futures.append(pool.submit(work, chunks[nxt]))
                        nxt += 1
                    yield from _records([chunk], [out])
            finally:
                for f in futures:
                    f.cancel()

    # -- compiled chain, exact rationals ----------------------------------------------
    def _compiled_exact(self, request: ProbabilityRequest) -> Iterator[ConfigProbability]:
        args = kernel_arguments(request.space, request.resolver, request.fuel)
        for index in request.indices:
            scenario = Scenario.of(request.lattice, request.space.unrank(index))
            chain = compiled_chain(scenario, request.resolver, fuel=request.fuel, arguments=args)
            yield _solved(index, chain, request)

    def _reference(self, request: ProbabilityRequest) -> Iterator[ConfigProbability]:
        for index in request.indices:
            scenario = Scenario.of(request.lattice, request.space.unrank(index))
            chain = reference_chain(scenario, request_policy(request, scenario), fuel=request.fuel)
            yield _solved(index, chain, request)

    def refuses(self, request: ProbabilityRequest) -> str | None:
        why = super().refuses(request)
        if why is not None:
            return why
        if request.lost and request.parametric is not None:
            return "{parametric} with {p_lost}: the loss probability is not a parameter yet (give {p_lost} Q)"
        if request.parametric is not None and request.parametric != "delay":
            return f"{{parametric}} {request.parametric}: only the delay probability ({{parametric}} delay) is a parameter"
        if request.workers not in (None, 1) and request.parametric is None and (request.exact or compiled_refusal(request.resolver, request.lattice,
                                                                                   request.n) is not None):
            return ("{workers}: the exact engine runs rationals ({exact}) and resolvers the kernel does not compile "
                    "in this process only; the compiled float path takes {workers}")
        return None


def _records(chunks, outputs) -> Iterator[ConfigProbability]:
    for chunk, (los, fe, states, branches) in zip(chunks, outputs):
        for j, index in enumerate(chunk.tolist()):
            yield ConfigProbability(index=index, p_los=tuple(los[j].tolist()), p_fe=tuple(fe[j].tolist()),
                                    states=int(states[j]), branches=int(branches[j]))


def _solved(index: int, chain, request: ProbabilityRequest) -> ConfigProbability:
    los, fe = solve_floats(chain, [float(p) for p in request.p_delay])
    exact_los = exact_fe = None
    if request.exact:
        pairs = [solve_exact(chain, p) for p in request.p_delay]
        exact_los = tuple(a for a, _ in pairs)
        exact_fe = tuple(b for _, b in pairs)
    return ConfigProbability(index=index, p_los=tuple(los.tolist()), p_fe=tuple(fe.tolist()), exact_los=exact_los,
                             exact_fe=exact_fe, states=chain.states, branches=chain.branches)


register(ExactEngine())
