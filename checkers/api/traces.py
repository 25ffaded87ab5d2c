"""check_trace and show_trace: replay a trace file against the model and say whether it is what it claims;
look at it (a table, its explanation, the viewer, a picture)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from models.errors import OptionError

from checkers.api._common import CommandReport, _html_table, _refusing_unknown_options, _whole

__all__ = ["TraceCheck", "check_trace", "ShowTraceReport", "show_trace"]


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

    Parameters
    ----------
    trace : str, Path or dict
        A trace file, or a trace document.

    Returns
    -------
    TraceCheck
        ``valid``, the ``verdict`` (``reproduces`` or why not), the steps flown and the violation.

    Raises
    ------
    TraceError
        The file or document is not an ``aam-trace/1`` trace (exit 2 of ``check-trace``).

    Examples
    --------
    >>> check = check_trace("docs/traces/loss_of_separation-n4-00007961.json")
    >>> check.valid, check.verdict, check.violation["kind"]
    (True, 'reproduces', 'loss_of_separation')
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


# -- show_trace -------------------------------------------------------------------------------
#: The pictures ``show_trace`` writes: the option, and the file-name endings it takes.
_PICTURES = (("output", (".png", ".svg")), ("animate", (".gif", ".html")), ("html", (".html", ".htm")))


@dataclass(frozen=True)
class ShowTraceReport(CommandReport):
    """What ``show-trace`` shows of a trace: the table (when nothing else was asked for), the
    explanation (``explain``), and the files written (``html``, ``output``, ``animate``).

    With ``results`` it is the page listing a results file's counterexamples (``html``), and
    ``counterexamples`` says how many it lists.
    """

    trace: str | None
    table: str | None
    explanation: str | None
    html: str | None
    output: str | None
    animate: str | None
    results: str | None = None
    counterexamples: int | None = None

    def to_dict(self) -> dict[str, Any]:
        """``show-trace --json``."""
        return {"trace": self.trace, "table": self.table, "explanation": self.explanation, "html": self.html,
                "output": self.output, "animate": self.animate, "results": self.results,
                "counterexamples": self.counterexamples}

    def lines(self) -> list[str]:
        """What the command prints, in its order: the explanation, the files written, or the table."""
        shown = [self.explanation] if self.explanation is not None else []
        if self.table is not None:
            shown.append(self.table)
        return shown + [f"show-trace: wrote {path}" for path in (self.html, self.output, self.animate) if path is not None]


def _results_page(results: str | Path, *, lattice: str, resolver: str, rules: Any, fuel: int, max: int) -> tuple[str, int]:
    """The page of a ``check-safety --results`` file's counterexamples, re-simulated with these
    options, and how many it lists (at most ``max``)."""
    import json

    from models.dynamics import SAFE, simulate
    from models.lattice import parse_lattice
    from models.state import Scenario
    from models.traffic import Configuration, FlightPlan
    from resolvers.registry import make_resolver
    from resolvers.rules import load_rules

    from checkers.traces import html
    from checkers.traces.format import parse_trace, run_to_trace

    lat = parse_lattice(lattice)
    table = load_rules(rules)
    plays = make_resolver(resolver, **({"rules": table} if resolver == "implicit" else {}))
    if hasattr(plays, "fuel"):
        plays = make_resolver(resolver, **{**plays.options(), "fuel": fuel})
    rows: list[dict[str, Any]] = []
    pages: dict[int, str] = {}
    try:
        lines = Path(results).read_text().splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise OptionError(f"cannot read {{results}} file {results}: {getattr(exc, 'strerror', exc)}") from None
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
            if rec["outcome"] == SAFE:
                continue
            plans = tuple(FlightPlan(lat.vertex(*a["origin"]), lat.vertex(*a["destination"])) for a in rec["aircraft"])
            prios = [a.get("priority", k) for k, a in enumerate(rec["aircraft"])]
        except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
            raise OptionError(f"{results}:{number}: not a check-safety --results record ({exc})") from None
        if len(rows) >= max:
            continue
        try:
            scenario = Scenario.of(lat, Configuration(plans, rec.get("index")), prios)
        except (TypeError, ValueError) as exc:  # priorities not a permutation, a bad index
            raise OptionError(f"{results}:{number}: not a check-safety --results record ({exc})") from None
        run = simulate(scenario, plays.policy(scenario), fuel=fuel)
        if run.outcome != rec["outcome"]:
            raise OptionError(f"{results}:{number}: configuration {rec.get('index')} is {run.outcome} with these "
                              f"options, the file says {rec['outcome']} (give the run's {{lattice}}/{{resolver}}/{{rules}}/"
                              "{fuel})")
        doc = run_to_trace(run, resolver=resolver, rules=plays.describe(), options=plays.options(), decisions=plays)
        rows.append(rec)
        pages[rec["index"]] = html.viewer_page(parse_trace(json.loads(json.dumps(doc))))
    title = f"{results}: {len(rows)} counterexamples ({resolver}, {lattice}, fuel {fuel})"
    return html.results_page(rows, pages, title=title), len(rows)


@_refusing_unknown_options
def show_trace(trace: Any = None, *, explain: bool = False, html: str | Path | None = None,
               results: str | Path | None = None, lattice: str = "hex:2", resolver: str = "implicit", rules: Any = None,
               fuel: int = 20, max: int = 50, output: str | Path | None = None,
               animate: str | Path | None = None) -> ShowTraceReport:
    """Look at a counterexample trace: ``show-trace``.

    Parameters
    ----------
    trace : str, Path or dict, optional
        An ``aam-trace/1`` file or document (not with ``results``).
    explain : bool
        The causal chain in words (:attr:`ShowTraceReport.explanation`).
    html : str or Path, optional
        Write the interactive viewer here (one self-contained page, ``.html``).
    results : str or Path, optional
        With ``html`` and no trace: a page listing the counterexamples of a
        ``check-safety --results`` file, re-simulated with ``lattice``, ``resolver``,
        ``rules`` and ``fuel`` (at most ``max`` of them).
    output : str or Path, optional
        Draw the lattice with every path (``.png`` or ``.svg``).
    animate : str or Path, optional
        One frame per step (``.gif``, or ``.html`` with a slider over PNG frames).

    Returns
    -------
    ShowTraceReport
        ``to_dict()`` is the command's ``--json``; ``table`` is set when nothing else was
        asked for.  Every file is written whole or not at all, and only once all of them
        are complete (a failing call changes no file).

    Raises
    ------
    OptionError
        A file name with the wrong ending, an output that cannot be written or is an
        input, ``results`` with a trace or without ``html``, a results file that does not
        match the options.
    TraceError
        A trace that does not parse, or whose decisions do not replay.

    Examples
    --------
    >>> from checkers import show_trace
    >>> report = show_trace("docs/traces/loss_of_separation-n4-00007961.json")  # doctest: +SKIP
    >>> report.table.splitlines()[-1]  # doctest: +SKIP
    'LOSS OF SEPARATION at t=4 between aircraft 1 and 3 (swap conflict, ...)'
    """
    import contextlib

    from checkers.atomic import atomic_path, check_distinct, check_output_file, write_text

    given = {"output": output, "animate": animate, "html": html}
    for option, kinds in _PICTURES:
        path = given[option]
        if path is not None and not str(path).lower().endswith(kinds):
            raise OptionError(f"{path}: the file name must end in {' or '.join(kinds)}")
        if path is not None:  # before anything is read or drawn: /proc/x.png, a missing directory
            check_output_file(path, option="{" + option + "}")
    named = trace if isinstance(trace, (str, Path)) else None
    check_distinct(outputs={"{" + o + "}": path for o, path in given.items()},
                   inputs={"the trace": named, "{results}": results, "{rules}": rules, "{lattice}": lattice})
    if results is not None:
        if html is None or trace is not None or explain or output or animate:
            raise OptionError("{results} goes with {html} OUT.html only (no trace file)")
        for value, name in ((fuel, "fuel"), (max, "max")):
            _whole(value, name, 1)
        page, count = _results_page(results, lattice=lattice, resolver=resolver, rules=rules, fuel=fuel, max=max)
        write_text(html, page, option="{html}")
        return ShowTraceReport(trace=None, table=None, explanation=None, html=str(html), output=None, animate=None,
                               results=str(results), counterexamples=count)
    if trace is None:
        raise OptionError("a trace FILE is needed (or {html} OUT.html {results} R.jsonl)")
    from checkers.traces import draw
    from checkers.traces.format import load_trace, parse_trace

    if isinstance(trace, dict):
        parsed = parse_trace(trace)
    elif named is not None:
        parsed = load_trace(trace)
    else:
        raise OptionError(f"show_trace takes a trace document (dict) or a path, not {type(trace).__name__}")
    doc = parsed.document
    explanation: str | None = None
    if explain:
        from checkers.traces.explain import explain as explained

        explanation = explained(parsed)
    viewer: str | None = None
    if html is not None:
        from checkers.traces.html import viewer_page

        viewer = viewer_page(parsed)
    with contextlib.ExitStack() as staged:  # every picture drawn before any file is renamed into place
        if output is not None:
            draw.draw_trace(doc, staged.enter_context(atomic_path(output, option="{output}")))
        if animate is not None:
            make = draw.animate_gif if str(animate).lower().endswith(".gif") else draw.html_slider
            make(doc, staged.enter_context(atomic_path(animate, option="{animate}")))
        if viewer is not None and html is not None:
            write_text(html, viewer, option="{html}")
    nothing_else = not (explain or html or output or animate)
    return ShowTraceReport(trace=str(trace) if named is not None else "trace",
                           table=draw.text_table(doc) if nothing_else else None, explanation=explanation,
                           html=None if html is None else str(html), output=None if output is None else str(output),
                           animate=None if animate is None else str(animate))
