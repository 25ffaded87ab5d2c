"""The Python API: check, replay and prove from a notebook or a script, as the commands do.

>>> from checkers import check_safety
>>> report = check_safety(n=3)
>>> report.verdict, report.outcomes["safe"]
('holds', 13840)

Every command of the toolkit is a thin layer over a function here: ``check-safety`` over
:func:`check_safety`, ``check-trace`` over :func:`check_trace`, ``prove-step`` over
:func:`prove_step`, ``prove-safety`` over :func:`prove_safety`.  Options are keyword-only
and named as the command's long options with underscores (``--min-len`` is ``min_len``,
``--max-traces`` is ``max_traces``); an option is refused exactly as the command refuses
it (``seed`` without ``sample``, ``depth`` with an engine that has no depth), raising the
toolkit's own errors (:mod:`models.errors`: :class:`~models.errors.OptionError`,
:class:`~models.errors.ConfigurationError`, :class:`~models.errors.ResolverError`, ...),
never ``SystemExit``.  Messages name the options as the API spells them (``sample``),
the commands as they spell them (``--sample``).

The options of a check are one frozen dataclass, :class:`SafetyOptions`, resolved once
(:func:`resolve_safety`, into a :class:`SafetyRequest`: lattice, rules, resolver,
disturbance, equipage, the engine) for the function and the command alike: a new option
is one field and, if it can be refused, one line in the validation.

``export-model``, ``export-scenario``, ``replay-bluesky`` and ``show-trace`` are
:func:`export_model`, :func:`export_scenario`, :func:`replay_bluesky` and :func:`show_trace`:
each report's ``to_dict()`` is the command's ``--json``, and the files a command writes are
written by the call (whole or not at all).
"""

from __future__ import annotations

from checkers.api._common import CommandReport
from checkers.api.bluesky import ReplayReport, ScenarioReport, export_scenario, replay_bluesky
from checkers.api.compare import ComparisonReport, compare_resolvers, comparison_status
from checkers.api.design import DesignReport, DiffReport, design_rules, diff_rules
from checkers.api.export import ExportReport, export_model
from checkers.api.probability import ParametricReport, ProbabilityReport, check_probability, probability_polynomials
from checkers.api.proofs import (
    LivenessProof,
    MarginProof,
    PairwiseProof,
    SafetyProof,
    StepReport,
    check_proof_outputs,
    proof_lattice,
    prove_live,
    prove_margin,
    prove_pairwise,
    prove_safety,
    prove_step,
    write_smt2,
)
from checkers.api.safety import (
    VARYING_KEYS,
    SafetyOptions,
    SafetyReport,
    SafetyRequest,
    check_safety,
    disturbance_from,
    record_json,
    resolve_safety,
    run_safety,
    run_safety_series,
    safety_options,
)
from checkers.api.traces import ShowTraceReport, TraceCheck, check_trace, show_trace
from checkers.probability.polynomial import derivative as polynomial_derivative
from checkers.probability.polynomial import enclosure as polynomial_bounds
from checkers.probability.polynomial import evaluate as polynomial_value
from checkers.probability.polynomial import p_star as largest_tolerable_p
from checkers.vocabulary import HOLDS, INTERRUPTED, UNKNOWN, VERDICTS, VIOLATION

__all__ = [
    "CommandReport",
    "check_safety",
    "check_trace",
    "prove_step",
    "prove_safety",
    "SafetyOptions",
    "SafetyReport",
    "TraceCheck",
    "StepReport",
    "SafetyProof",
    "safety_options",
    "run_safety",
    "resolve_safety",
    "run_safety_series",
    "SafetyRequest",
    "check_proof_outputs",
    "proof_lattice",
    "write_smt2",
    "record_json",
    "disturbance_from",
    "HOLDS",
    "VIOLATION",
    "UNKNOWN",
    "INTERRUPTED",
    "VERDICTS",
    "VARYING_KEYS",
    "ParametricReport",
    "probability_polynomials",
    "polynomial_value",
    "polynomial_derivative",
    "polynomial_bounds",
    "largest_tolerable_p",
    "export_model",
    "ExportReport",
    "export_scenario",
    "ScenarioReport",
    "replay_bluesky",
    "ReplayReport",
    "show_trace",
    "ShowTraceReport",
    "check_probability",
    "ProbabilityReport",
    "design_rules",
    "diff_rules",
    "DesignReport",
    "DiffReport",
    "compare_resolvers",
    "comparison_status",
    "ComparisonReport",
    "prove_pairwise",
    "prove_live",
    "prove_margin",
    "PairwiseProof",
    "LivenessProof",
    "MarginProof",
]
