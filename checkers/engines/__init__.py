"""Engines behind one interface (:mod:`.base`): one module per engine, one registry.

``base``       :class:`Request` and :class:`Report` (plain data: numbers, no text), :class:`Engine`,
               :class:`Recorder`, the registry (:data:`ENGINES`, :func:`choose`, :data:`BUILTIN`),
               :func:`spell` (reasons name options in braces; whoever prints them spells them), :class:`ChunkInterrupts`
``kernel``     the compiled kernel (numba, :mod:`checkers.explore.kernel`): implicit and
               collaborative resolvers, constant memory, local threads or campaign chunks
``summary``    the vectorised explorer, tally only (no object per configuration)
``explicit``   the explicit-state explorer, records streamed (campaign chunks with a store);
               ``all_priorities``: every priority order of every configuration
``simulate``   the reference simulator through the campaign layer (workers, Dask, store)
``smt``        Z3 bounded model checking, verdict only, asked for by name
``spin``       the SPIN model checker on the rules in Promela (:mod:`checkers.explore.spin`),
               verdict only, asked for by name
``_campaign``  what ``explicit`` and ``simulate`` share to run as a campaign (not an engine)

A new engine: a module here defining one :class:`Engine` subclass and calling
:func:`register` on import, and its name in :data:`base.BUILTIN` (the order is auto's
preference).  ``engine="auto"`` skips an engine whose :meth:`Engine.unavailable`,
:meth:`Engine.refuses` or :meth:`Engine.declines` gives a reason, and the caller reports
the reasons with the result.  An engine returns numbers (:attr:`Report.stats`,
:attr:`Report.depth`) and renders them itself (:meth:`Engine.stats_lines`, and
:meth:`Engine.headline` for a verdict of its own), so ``check-safety`` prints an engine's
lines without knowing its keys.  The :class:`Request` is built once, from options checked
once (:func:`checkers.api.resolve_safety`), for the Python API and the command alike.

May import: ``models``, ``resolvers``, ``proofs``, :mod:`checkers.results`,
:mod:`checkers.progress`, :mod:`checkers.explore`, :mod:`checkers.campaigns` (the engines
that run campaigns), :mod:`checkers.traces` (building trace documents).  Not: report,
testing, cli.
"""

from checkers.engines.base import (  # noqa: F401
    BUILTIN,
    ENGINES,
    EXPLORER_MAX_CONFIGURATIONS,
    HOLDS,
    OPTION_NAMES,
    UNKNOWN,
    VIOLATION,
    ChunkInterrupts,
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
    spell,
)

__all__ = ["BUILTIN", "ENGINES", "EXPLORER_MAX_CONFIGURATIONS", "HOLDS", "OPTION_NAMES", "UNKNOWN", "VIOLATION",
           "ChunkInterrupts", "Engine", "EngineChoice", "ReadyTrace", "Recorder", "Report", "Request", "choose",
           "engine_named", "engine_options", "load_builtin", "register", "spell"]
