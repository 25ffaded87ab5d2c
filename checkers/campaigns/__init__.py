"""Campaigns: many configurations, cut into chunks, run in-process, on a local pool or on Dask.

``jobs``       :class:`Job` (everything a worker needs, picklable) and :func:`run_chunk`
``executors``  in-process, local process pool, Dask; :func:`run_campaign` (canonical order)
``store``      the SQLite store: chunks committed as they finish, resumable
``oracle``     the strategic optimum of every configuration (the optimality oracle)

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
