"""Engines behind one interface (:mod:`.base`): one module per engine, one registry.

May import: ``models``, ``resolvers``, ``proofs``, :mod:`checkers.results`,
:mod:`checkers.progress`, :mod:`checkers.explore`, :mod:`checkers.campaigns` (the engines
that run campaigns), :mod:`checkers.traces` (building trace documents).  Not: report,
testing, cli.
"""

from checkers.explore.engines.base import (  # noqa: F401
    BUILTIN,
    ENGINES,
    HOLDS,
    UNKNOWN,
    VIOLATION,
    Engine,
    EngineChoice,
    ReadyTrace,
    Recorder,
    Report,
    Request,
    choose,
    engine_named,
    engine_options,
    load_builtin,
    register,
)

__all__ = ["BUILTIN", "ENGINES", "HOLDS", "UNKNOWN", "VIOLATION", "Engine", "EngineChoice", "ReadyTrace", "Recorder",
           "Report", "Request", "choose", "engine_named", "engine_options", "load_builtin", "register"]
