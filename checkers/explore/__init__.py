"""Engines: the explicit-state explorer and everything that checks configurations.

``explorer``       generic memoised explorer over any :class:`models.system.TransitionSystem`,
                   shortest counterexamples (BFS), :class:`Stats`
``fast_explorer``  the same semantics on packed integer states, batched with NumPy
``explicit``       picks the fast or the generic path per configuration set; all priority orders
``fast_summary``   summary-only runs: no Python object per configuration
``chunks``         per-configuration functions a campaign chunk runs (``simulate``, ``explicit``);
                   not the engines of the command line, which are:
``engines``        the :class:`Engine` interface, one module per engine (summary, explicit,
                   simulate, smt), the registry that ``--engine auto`` walks

May import: ``models``, ``resolvers``, ``proofs``, :mod:`checkers.results`, :mod:`checkers.progress`.
Not: report, testing, cli (and only ``engines`` may use campaigns).
"""
