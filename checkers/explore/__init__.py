"""Exploring configurations: the explicit-state explorers, the compiled kernel, SPIN, the engines.

``explorer``         generic memoised explorer over any :class:`models.system.TransitionSystem`,
                     shortest counterexamples (BFS), :class:`Stats`
``vector_explorer``  the same semantics on packed integer states, every scenario stepped
                     together with NumPy (a resolver's batch decision)
``scenarios``        configurations (and every priority order of them) explored with the
                     vectorised explorer where it applies, else the generic one
``vector_summary``   summary-only runs on the vectorised explorer: no Python object per
                     configuration
``kernel``           the implicit and collaborative resolvers compiled with numba, in
                     constant memory (package)
``spin``             the implicit rules as a Promela model checked by SPIN (package)
``chunks``           the *chunk engines*: what one campaign chunk runs per configuration
                     (``simulate``, ``explicit``, ``kernel``; :data:`~checkers.explore.chunks.CHUNK_ENGINES`);
                     not the engines of the command line, which are:
``engines``          the :class:`~checkers.engines.Engine` interface, one module per
                     engine (kernel, summary, explicit, simulate, smt, spin) and the registry
                     (:data:`~checkers.engines.ENGINES`) that ``engine="auto"`` walks

May import: ``models``, ``resolvers``, ``proofs``, :mod:`checkers.results`, :mod:`checkers.progress`.
Not: report, testing, cli (and only ``engines`` may use campaigns).
"""
