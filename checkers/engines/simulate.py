"""The ``simulate`` engine: the reference simulator, one run per configuration, through campaigns.

The engine every other one is pinned against.  Runs on local cores (``--workers``) or a
Dask cluster (``--scheduler``), resumes from a SQLite store (``--store``); takes any
resolver.  ``--engine auto`` falls back to it when no faster engine suits the request.
"""

from __future__ import annotations

from checkers.engines._campaign import exclusive_options, run_as_campaign
from checkers.engines.base import Engine, OnResult, Report, Request, register

__all__ = ["SimulateEngine"]


class SimulateEngine(Engine):
    name = "simulate"
    description = "reference simulator, one run per configuration (local cores, --scheduler, --store)"

    def refuses(self, request: Request) -> str | None:
        return exclusive_options(request)

    def run(self, request: Request, *, on_result: OnResult | None = None) -> Report:
        return run_as_campaign(request, "simulate", on_result)


register(SimulateEngine())
