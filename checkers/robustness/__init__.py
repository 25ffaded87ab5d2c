"""Robustness to disturbances (SPEC §10): the branching worst-case search and its stream.

``search``  :class:`~checkers.robustness.search.RobustSearch`: explicit-state search over
            ``(t, state, delays left)`` with real branching, memoised and shared between
            configurations (canonical states); :func:`~checkers.robustness.search.scenario_witnesses`
            for resolvers without canonical states (plan-following strategic), one
            configuration at a time.  Both equal :mod:`models.disturbance` (the reference).
``vector``  the same search vectorised with NumPy for resolvers with a batch decision
            (the implicit rules), pinned to ``search``.
``engine``  :func:`~checkers.robustness.engine.robust_stream`: per configuration the
            undisturbed result and its :class:`~models.disturbance.RobustResult`, chunk by
            chunk; the ``--results`` keys and the readable lines of the figures.

The ``explicit`` engine runs it (:mod:`checkers.engines._robust`); the figures are
totalled by :class:`checkers.results.RobustTally`.

May import: ``models``, ``resolvers`` (through a resolver object), :mod:`checkers.results`,
:mod:`checkers.explore` (the vectorised step's separation rule, the undisturbed explorer).
Not: the engines, campaigns, report, cli.
"""

from checkers.robustness.search import (  # noqa: F401
    RobustSearch,
    SearchStats,
    refuses_resolver,
    robust_results,
    scenario_witnesses,
)

__all__ = ["RobustSearch", "SearchStats", "refuses_resolver", "robust_results", "scenario_witnesses"]
