"""The property-based testing kit users import, in the spirit of ``hypothesis.extra``.

``strategies``  hypothesis strategies: lattices, flight plans, configurations, scenarios,
                states, reachable states, rule tables, conflicts
``properties``  assertions that fail with a readable message and a replayable trace

Needs hypothesis (a core dependency of the toolkit).  May import: ``models``, ``resolvers``,
:mod:`checkers.results`, :mod:`checkers.traces`, :mod:`checkers.explore`.  Not: campaigns, report, cli.
"""
