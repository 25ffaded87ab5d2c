"""Campaigns: many configurations, cut into chunks, run in-process, on a local pool or on Dask.

``jobs``       :class:`Job` (everything a worker needs, picklable) and :func:`run_chunk`
``executors``  in-process, local process pool, Dask; :func:`run_campaign` (canonical order)
``store``      the SQLite store: chunks committed as they finish, resumable
``oracle``     the strategic optimum of every configuration (the optimality oracle)

A :class:`Job` names a *chunk engine* (``Job.engine``): the function one chunk runs over its
configurations, yielding one result each, registered in
:data:`checkers.explore.chunks.CHUNK_ENGINES` (``simulate``, ``explicit``, ``kernel``; add one
with :func:`~checkers.explore.chunks.register_chunk_engine`).  Chunk engines are not the
engines of :data:`checkers.engines.ENGINES` (what ``check-safety --engine`` and
:func:`checkers.check_safety` choose among): an engine may run as a campaign whose chunks
run its chunk engine (the ``simulate``, ``explicit`` and ``kernel`` engines with a store or
a scheduler), or never touch campaigns (``summary``, ``smt``, ``spin``).

May import: ``models``, ``resolvers``, :mod:`checkers.results`, :mod:`checkers.progress`,
:mod:`checkers.explore`.  Not: report, testing, cli.
"""

from checkers.campaigns.executors import (  # noqa: F401  (the public names of the campaign layer)
    DaskExecutor,
    Executor,
    InlineExecutor,
    LocalExecutor,
    default_chunk_size,
    local_cores,
    make_executor,
    run_campaign,
)
from checkers.campaigns.jobs import Job, run_chunk  # noqa: F401
from checkers.campaigns.store import ResultStore  # noqa: F401

__all__ = ["Job", "run_chunk", "Executor", "InlineExecutor", "LocalExecutor", "DaskExecutor", "make_executor",
           "local_cores", "default_chunk_size", "run_campaign", "ResultStore"]
