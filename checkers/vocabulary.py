"""The option vocabulary: the names of options, the verdicts, and the checks every door shares.

The library (:mod:`checkers.api`, the engines) and the command line (:mod:`checkers.cli`)
both import this module, so a verdict or an option name is spelled in one place.  It sits
at the bottom of :mod:`checkers` and imports nothing of the toolkit but :mod:`models.errors`.

Reasons and errors name options in braces (``{records}``, ``{sample:K}``): the names of
:data:`OPTION_NAMES`, which are the keyword names of :func:`checkers.check_safety`.  The
caller spells them (:func:`spell`): the API by their names, a command by its flags.
"""

from __future__ import annotations

import math
from typing import Mapping

from models.errors import OptionError, declare_option_names, name_options

__all__ = ["HOLDS", "VIOLATION", "UNKNOWN", "INTERRUPTED", "VERDICTS", "OPTION_NAMES", "DISTURBANCE_OPTIONS",
           "spell", "check_seconds"]

#: The three verdicts of an engine's report (``check-safety --json``'s ``verdict``).
HOLDS, VIOLATION, UNKNOWN = "holds", "violation", "unknown"
#: A run stopped by Ctrl-C (or SIGTERM) before it covered every configuration.
INTERRUPTED = "interrupted"
#: The verdicts of a :class:`~checkers.api.SafetyReport` (those of ``check-safety --json``).
VERDICTS = (HOLDS, VIOLATION, UNKNOWN, INTERRUPTED)

#: The option that asks for each disturbance kind (``Disturbance.as_dict()["kind"]``), for refusals.
DISTURBANCE_OPTIONS = {"delay": "{delays}", "noncompliant": "{noncompliant}", "lost": "{lost_messages}",
                       "equipage": "{equipped} mixed"}


#: The options a reason may name in braces (the keyword names of :func:`checkers.check_safety`
#: and the fields of :class:`Request`); any other braces in a reason are left as they are.
OPTION_NAMES = frozenset({
    "records", "store", "scheduler", "workers", "sample", "seed", "engine", "depth", "smt_search", "fuel", "min_len",
    "max_violations", "max_traces", "traces", "results", "oracle", "solver", "time_limit", "resolver", "rules",
    "lattice", "n", "all_priorities", "indices", "progress", "margins", "min_distance", "delays", "noncompliant",
    "holds",  # SPEC §11
    # mixed equipage and lost coordination (SPEC §13)
    "equipped", "lost_messages", "p_lost",
    # statistical model checking (check-safety --smc)
    "smc", "confidence", "epsilon", "max_p_los", "indifference", "relative_error", "max_samples",
    # the proofs' options (prove_step, prove_safety)
    "timeout", "trace_out", "smt2", "history", "horizon", "max_counterexamples", "search_depth",
    "search_configurations", "max_depth", "max_ctis", "unbounded", "method", "certificate", "pdr_timeout",
    # export_model, export_scenario, replay_bluesky, show_trace
    "format", "output", "index", "p_delay", "parametric", "spacing", "step_seconds", "pz", "dt", "explain", "html",
    "animate", "max",
    # check-probability (checkers.api.probability)
    "p_delay", "parametric", "target", "at", "likeliest", "trace", "exact", "max_p", "runs",
    # design-rules, diff-rules and compare-resolvers (checkers.api.design, checkers.api.compare)
    "out", "output", "space", "keep", "proof_timeout", "generic_max_n", "robustness", "mixing", "robustness_sample",
    "limit", "show_space", "quiet", "a", "b", "examples", "slow_sample", "mip_sample", "variants", "large_n",
    "large_sample", "fuel_curve", "fuel_sample", "p_delay", "p_sample", "plugin", "mixed", "holds_sample", "holds_p",
    "note",
    # prove_live and prove_margin (checkers.api.proofs)
    "max_bound", "z3",
})


declare_option_names(OPTION_NAMES)  # an error's message spells these words in braces, and only these


def spell(reason: str, spelling: Mapping[str, str] | None = None) -> str:
    """``reason`` with each option it names in braces (``{records}``, ``{sample:K}``) spelled out.

    Reasons name options, not command-line flags: ``spelling`` maps an option to the words
    for it (a command maps ``records`` to ``--results, --oracle``); an option it does not
    list, and every option without ``spelling``, is its own name.  ``{sample:K}`` reads
    ``sample=K`` by name, ``<spelling> K`` with a spelling.  :math:`O(\\text{len(reason)})`.
    """

    return name_options(reason, spelling, names=OPTION_NAMES)



def check_seconds(value: float, *, option: str) -> float:
    """``value`` if it is a finite number of seconds > 0; else :class:`OptionError` naming ``option``.

    (For options parsed as ``float``: ``nan``, ``inf`` and ``-1`` parse, and a solver then
    fails deep inside with a traceback.)
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise OptionError(f"{option} must be > 0 and finite, got {value!r}")
    return value
