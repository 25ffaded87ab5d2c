"""The implicit rules as a Promela model, checked by SPIN; SPIN's trails as our traces.

``promela``  the generator: lattice, navigation table, :class:`~resolvers.rules.RightOfWay`
             and the configurations written out as one readable Promela model
``runner``   ``spin -a``, ``gcc``, ``pan``: the two checks (safety, non-progress cycles)
             and SPIN's own figures parsed from its report
``trail``    ``spin -t`` replay output → configuration index → re-simulated run checked
             against the trail, step by step → ``aam-trace/1`` document

May import: ``models``, ``resolvers``, :mod:`checkers.traces`.  Not: campaigns, report,
testing, cli.
"""
