"""check_trace: replay a trace file against the model and say whether it is what it claims."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from models.errors import OptionError

from checkers.api._common import _html_table, _refusing_unknown_options


# -- check_trace ------------------------------------------------------------------------------
@dataclass(frozen=True)
class TraceCheck:
    """The replay of a trace: ``valid`` (it reproduces exactly), ``verdict``
    (``"reproduces"`` or ``"does not replay"``), ``reason`` (the first difference; for a
    reproduced invalid move the resolver's error; else ``None``), ``steps`` (states in the
    trace) and ``violation`` (its ``violation`` block)."""

    valid: bool
    verdict: str
    reason: str | None
    steps: int
    violation: dict[str, Any] | None
    source: str

    def __bool__(self) -> bool:
        return self.valid

    def _repr_html_(self) -> str:
        rows: list[tuple[str, object]] = [("verdict", self.verdict), ("steps", self.steps),
                                          ("violation", (self.violation or {}).get("kind", "none"))]
        return _html_table(rows + ([("reason", self.reason)] if self.reason else []), caption=f"check_trace: {self.verdict}")


@_refusing_unknown_options
def check_trace(trace: Any) -> TraceCheck:
    """Replay an ``aam-trace/1`` counterexample with its executable resolver: ``check-trace``.

    ``trace`` is a path or a trace document (a dict, as :meth:`SafetyReport.traces` gives).
    Raises :class:`~models.errors.TraceError` when it does not parse (exit 2 of the command);
    a trace that parses but does not replay is a :class:`TraceCheck` with ``valid=False``.
    Cost: one simulation, :math:`O(\\text{steps}·N^2)`.
    """
    from models.errors import InvalidMoveError

    from checkers.traces.format import load_trace, parse_trace, replay

    if isinstance(trace, dict):
        source, parsed = "trace", parse_trace(trace)
    elif isinstance(trace, (str, Path)):
        source, parsed = str(trace), load_trace(trace)
    else:
        raise OptionError(f"check_trace takes a trace document (dict) or a path, not {type(trace).__name__}")
    v = parsed.document.get("violation")
    steps = len(parsed.document["steps"])
    try:
        problems = replay(parsed)
    except InvalidMoveError as exc:  # the resolver's bug: reproduced if that is what the trace records
        if v is not None and v.get("kind") == "invalid_move":
            return TraceCheck(True, "reproduces", _one_line(exc), steps, v, source)
        problems = [f"the resolver made an invalid move: {_one_line(exc)}"]
    if problems:
        return TraceCheck(False, "does not replay", _one_line(problems[0]), steps, v, source)
    return TraceCheck(True, "reproduces", None, steps, v, source)


def _one_line(text: object) -> str:
    return " ".join(str(text).split())


