"""Exploring, checking, proving and reporting: everything that runs configurations and says what happened.

The Python API (:mod:`checkers.api`), for notebooks and scripts::

    from checkers import check_safety, check_trace
    report = check_safety(n=4)                 # SafetyReport: verdict, outcomes, first_violation, ...
    check_trace(report.traces(limit=1)[0])     # TraceCheck(valid=True, ...)

``check_safety``, ``check_trace``, ``prove_step`` and ``prove_safety`` are the commands
``check-safety``, ``check-trace``, ``prove-step`` and ``prove-safety`` as functions (the
commands are thin layers over them).  They are imported on first use, so importing a
submodule of :mod:`checkers` costs nothing more.

One subpackage per concern; dependencies point down this list, never up:

``checkers.results``    one configuration's outcome (:class:`ConfigResult`) and the SPEC §8 tally
``checkers.progress``   the one rule for progress bars on stderr
``checkers.traces``     the ``aam-trace/1`` format: write, load, replay, draw, explain, the HTML viewer
``checkers.explore``    the explicit-state explorers (generic and vectorised), the vectorised
                        summary, the compiled kernel (numba), SPIN, the chunk engines, and the
                        engines behind one interface with the registry ``engine="auto"`` walks
``checkers.campaigns``  jobs, executors (in-process, local pool, Dask), the SQLite store, the
                        MIP optimality oracle
``checkers.design``     design-rules / diff-rules: searching and comparing rule tables
``checkers.report``     compare-resolvers' campaigns, the paper's claims, figures, equity
``checkers.testing``    the hypothesis kit users import: strategies and properties
``checkers.api``        the Python API above
``checkers.cli``        one module per command; the only modules that know argparse and exit codes

Everything here may import :mod:`models`, :mod:`resolvers` and :mod:`proofs`; nothing in
those packages imports :mod:`checkers`.
"""

from __future__ import annotations

from typing import Any

from checkers._version import __version__  # noqa: F401 - the one definition: checkers/_version.py

__all__ = ["check_safety", "check_trace", "prove_step", "prove_safety", "SafetyReport", "SafetyOptions", "TraceCheck",
           "StepReport", "SafetyProof", "VERDICTS",
           "export_model", "ExportReport", "export_scenario", "ScenarioReport", "replay_bluesky", "ReplayReport",
           "show_trace", "ShowTraceReport"]
__all__ += ["check_probability", "ProbabilityReport"]  # check-probability (issue 32)
__all__ += ["compare_resolvers", "design_rules", "diff_rules", "ComparisonReport", "DesignReport", "DiffReport"]
__all__ += ["prove_pairwise", "prove_live", "prove_margin", "PairwiseProof", "LivenessProof", "MarginProof"]  # the proofs (issue 32)


def __getattr__(name: str) -> Any:
    # PEP 562: the API (and the engines behind it) load when first asked for, not with
    # every `import checkers.results`.
    if name in __all__:
        from checkers import api

        return getattr(api, name)
    raise AttributeError(f"module 'checkers' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
