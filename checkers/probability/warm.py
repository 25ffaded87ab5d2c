"""The probability kernel compiled once per process, with Ctrl-C held while numba works.

Its functions (:mod:`checkers.probability._compiled`) used to compile on their first call,
wherever that fell: inside a worker thread, or under a signal that landed in numba's
compiler and left the function broken for the rest of the process (issue 27).
:func:`ensure_probability_compiled` makes the first calls on a one-vertex-pair problem up
front, announced as the kernel's are (:func:`checkers.explore.kernel.compile_announced`).

May import: models, resolvers, checkers.explore.kernel, checkers.probability.chain.
"""

from __future__ import annotations

import threading

import numpy as np

__all__ = ["ensure_probability_compiled"]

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
        from checkers.explore.kernel import compile_announced, ensure_compiled
        from checkers.probability import _compiled
        from checkers.probability.chain import _rules_tuple, branch_weights, kernel_arguments
        from models.lattice import hex_lattice
        from models.traffic import ConfigurationSpace
        from resolvers.registry import make_resolver

        seconds = ensure_compiled(announce=announce)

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

        seconds += compile_announced("probability kernel", ("explore", "solve", "block"), warm, announce=announce,
                                     module=_compiled)
        _ready = True
        return seconds
