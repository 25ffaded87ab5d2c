"""Statistical model checking: ``check-safety --smc`` (docs/smc.md).

:mod:`~checkers.smc.stats` (sample sizes, Clopper–Pearson, Wald's SPRT),
:mod:`~checkers.smc.sampler` (which configurations each chunk draws, and how one chunk is
flown), :mod:`~checkers.smc.run` (the three modes, in-process or on Dask, in chunk order),
:mod:`~checkers.smc.store` (``--store``: chunk figures committed, a rerun resumes).

May import: ``models``, ``resolvers`` and the packages of ``checkers`` listed above it in
docs/layout.md (the engines, the kernel, the campaign layer, robustness).
"""
