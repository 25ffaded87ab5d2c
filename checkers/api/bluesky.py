"""export_scenario and replay_bluesky: a trace (or a configuration) as a BlueSky scenario, and flown in BlueSky.

Both take the same input (a trace, or ``n`` and ``index`` for a configuration) and the same
placement (``spacing``, ``step_seconds``, ``pz``), resolved and refused once here
(:func:`_scenario_input`).  BlueSky itself is optional and imported only by
:func:`replay_bluesky` (:mod:`checkers.bluesky.replay`); the export needs none of it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from models.errors import OptionError

from checkers.api._common import CommandReport, _html_table, _refusing_unknown_options, _whole

__all__ = ["ScenarioReport", "ReplayReport", "export_scenario", "replay_bluesky"]

#: The options that pick a configuration instead of a trace (with their defaults).
_CONFIGURATION_DEFAULTS: dict[str, Any] = {"n": None, "index": None, "lattice": "hex:2", "resolver": "implicit",
                                           "rules": None, "fuel": 20, "min_len": 4}


class _Input:
    """A resolved input: the parsed trace, its placement, its flights and how to name it."""

    def __init__(self, trace: Any, placement: Any, source: str) -> None:
        from resolvers.registry import resolver_names

        from checkers.bluesky.scenario import flights_of

        self.trace = trace
        self.placement = placement
        self.source = source
        self.lattice = trace.lattice
        doc = trace.document
        # A stay is a hold (a hover) in a perfect-world trace of a resolver that holds (SPEC §11):
        # a hold option of the rules or the round, or a plug-in, which may answer "hold" (§12).
        hovers = doc.get("disturbance") is None and (
            (doc.get("rules") or {}).get("hold", "never") != "never" or bool((doc.get("resolver_options") or {}).get("holds"))
            or doc.get("resolver") not in resolver_names())
        self.flights = flights_of(trace.lattice, doc["steps"], trace.scenario.destinations, hovers=hovers)

    @property
    def end_time(self) -> float:
        return float(max(f.end for f in self.flights) * self.placement.step_seconds)

    def lines(self) -> list[tuple[float, str]]:
        from checkers.bluesky.scenario import scenario_lines

        return list(scenario_lines(self.lattice, self.flights, self.placement))

    def header(self) -> list[str]:
        from checkers.bluesky.scenario import ACTYPE, ALTITUDE_FT, cas_from_tas

        pl, doc = self.placement, self.trace.document
        v = doc.get("violation")
        cas = cas_from_tas(pl.speed, ALTITUDE_FT * 0.3048)
        return [
            f"aam-verify scenario of {self.source}",
            f"lattice {doc['lattice']} ({self.lattice.size} vertices), resolver {doc['resolver']}, "
            f"{len(self.flights)} aircraft, outcome {doc.get('outcome')}"
            + (f" ({v['kind']} at t={v['t']}, aircraft {v.get('aircraft')})" if v else ""),
            f"spacing {pl.spacing:g} m, step {pl.step_seconds:g} s: ground speed {pl.speed:.3f} m/s "
            f"(CAS {cas:.3f} m/s at {ALTITUDE_FT:g} ft ISA, no wind), {ACTYPE}",
            f"tangent plane at {pl.reference[0]:.4f} N {pl.reference[1]:.4f} E (vertex (0, 0)); x east, y north",
            f"protected zone radius {pl.pz:g} m, look-ahead one step, resolution off",
            "aircraft k is ACk (k = the trace's aircraft number)",
        ]


def _input_files(trace: Any, options: dict[str, Any]) -> dict[str, Any]:
    """The files the input reads, by the option naming them (an output must be none of them)."""
    return {"TRACE": trace if isinstance(trace, (str, Path)) else None, "{rules}": options.get("rules"),
            "{lattice}": options.get("lattice") if isinstance(options.get("lattice"), (str, Path)) else None}


def _scenario_input(trace: Any, *, spacing: Any, step_seconds: Any, pz: Any, **given: Any) -> _Input:
    """The trace (or configuration) and placement asked for; one-line errors for bad input.

    ``given``: the configuration options (``n``, ``index``, ``lattice``, ``resolver``,
    ``rules``, ``fuel``, ``min_len``), ``None`` where not given.
    """
    from checkers.bluesky.scenario import Placement
    from checkers.traces.format import load_trace, parse_trace

    placement = Placement(spacing, step_seconds, pz)  # OptionError when out of range
    chosen = sorted(k for k, v in given.items() if v is not None)
    if trace is not None:
        if chosen:
            raise OptionError(f"give a TRACE or {{n}}/{{index}}, not both ({{{chosen[0]}}})")
        if isinstance(trace, dict):
            return _Input(parse_trace(trace), placement, "trace")
        if not isinstance(trace, (str, Path)):
            raise OptionError(f"the trace is a path or a trace document (dict), not {type(trace).__name__}")
        return _Input(load_trace(trace), placement, str(trace))
    if given.get("n") is None or given.get("index") is None:
        raise OptionError("give a TRACE file, or {n} N {index} I for a configuration")
    from models.traffic import ConfigurationSpace
    from resolvers.registry import make_resolver
    from resolvers.rules import load_rules

    from checkers.api._common import _lattice
    from checkers.traces.writer import counterexample_document

    o = {k: _CONFIGURATION_DEFAULTS[k] if given.get(k) is None else given[k] for k in _CONFIGURATION_DEFAULTS}
    n = _whole(o["n"], "n", 1)
    index = _whole(o["index"], "index", 0)
    fuel = _whole(o["fuel"], "fuel", 1)
    min_len = _whole(o["min_len"], "min_len", 1)
    lattice = _lattice(o["lattice"])
    space = ConfigurationSpace(lattice, n, min_len=min_len)
    if not index < len(space):
        raise OptionError(f"{{index:{index}}} is outside the {len(space):,} configurations (0..{len(space) - 1:,})")
    name = str(o["resolver"])
    options: dict[str, Any] = {"rules": load_rules(o["rules"])} if o["rules"] is not None else {}
    if name == "strategic":
        options["fuel"] = fuel
    resolver = make_resolver(name, **options)
    doc = counterexample_document(lattice=lattice, configuration=space.unrank(index), resolver=resolver,
                                  resolver_name=name, fuel=fuel, min_len=min_len)
    return _Input(parse_trace(doc, source=f"configuration {index}"), placement,
                  f"configuration {index} of N={n} on {lattice.spec} ({name})")


# -- export_scenario --------------------------------------------------------------------------
@dataclass(frozen=True)
class ScenarioReport(CommandReport):
    """A BlueSky scenario (``export-scenario``): its text and what it flies.

    ``scenario`` is the ``.scn`` text (what ``IC FILE`` loads); ``output`` the file it was written
    to (``None``: not written); ``aircraft`` and ``flight_seconds`` the figures the command
    prints; ``spacing_m``, ``step_seconds``, ``pz_m`` the placement.
    """

    source: str
    format: str
    output: str | None
    aircraft: int
    flight_seconds: float
    spacing_m: float
    step_seconds: float
    pz_m: float
    scenario: str

    def to_dict(self) -> dict[str, Any]:
        """``export-scenario --json``: the figures, and the scenario itself when it was not written to a file."""
        return {"source": self.source, "format": self.format, "output": self.output, "aircraft": self.aircraft,
                "flight_seconds": self.flight_seconds, "spacing_m": self.spacing_m, "step_seconds": self.step_seconds,
                "pz_m": self.pz_m, "scenario": None if self.output is not None else self.scenario}

    def _repr_html_(self) -> str:  # the figures, not the scenario's text
        rows: list[tuple[str, object]] = [(k, v) for k, v in self.to_dict().items() if k != "scenario"]
        return _html_table(rows, caption=f"export_scenario: {self.source}")

    def summary(self) -> str:
        """The line the command prints on stderr after writing the file."""
        return f"wrote {self.output} ({self.aircraft} aircraft, {self.flight_seconds:g} s of flight)"


@_refusing_unknown_options
def export_scenario(trace: Any = None, *, n: int | None = None, index: int | None = None, lattice: Any = None,
                    resolver: str | None = None, rules: Any = None, fuel: int | None = None, min_len: int | None = None,
                    spacing: float = 1000.0, step_seconds: float = 60.0, pz: float = 200.0, format: str = "bluesky",
                    output: str | Path | None = None) -> ScenarioReport:
    """A trace (or a configuration) as a BlueSky scenario: ``export-scenario``.

    Parameters
    ----------
    trace : str, Path or dict, optional
        An ``aam-trace/1`` file or document.  Without it, ``n`` and ``index`` pick a
        configuration, flown with ``resolver`` / ``rules`` / ``fuel``.
    n, index : int, optional
        The configuration (canonical index, SPEC §2) of N aircraft; not with ``trace``.
    lattice, resolver, rules, fuel, min_len : optional
        With ``n``/``index``: the lattice (default ``"hex:2"``), the resolver (default
        ``"implicit"``), a rules file, the fuel (20) and the minimum plan length (4).
    spacing, step_seconds, pz : float
        The placement: edge length (m), one step's duration (s), the protected-zone radius
        (m, below ``spacing``).
    format : str
        ``"bluesky"`` (the only one).
    output : str or Path, optional
        Write the scenario here, whole or not at all (a failing call changes no file).

    Returns
    -------
    ScenarioReport
        ``to_dict()`` is the command's ``--json``.

    Raises
    ------
    OptionError
        Bad placement, a trace and a configuration together, an index out of range, an
        output that cannot be written or is one of the inputs.
    TraceError
        A trace that does not parse, or one BlueSky cannot fly (a delay).

    Examples
    --------
    >>> from checkers import export_scenario
    >>> report = export_scenario(n=2, index=0, lattice="para:2x2", min_len=1, spacing=500, pz=100)
    >>> report.aircraft, report.scenario.count(">CRE ")
    (2, 2)
    """
    from checkers.atomic import check_distinct, check_output_file, write_text
    from checkers.bluesky.scenario import write_scenario_text

    if format != "bluesky":
        raise OptionError(f"{{format}} {format!r}: the only scenario format is 'bluesky'")
    given = {"n": n, "index": index, "lattice": lattice, "resolver": resolver, "rules": rules, "fuel": fuel,
             "min_len": min_len}
    if output is not None:
        check_output_file(output, option="{output}")
        check_distinct(outputs={"{output}": output}, inputs=_input_files(trace, given))
    scenario = _scenario_input(trace, spacing=spacing, step_seconds=step_seconds, pz=pz, **given)
    text = write_scenario_text(scenario.lines(), header=scenario.header())
    if output is not None:
        write_text(output, text, option="{output}")  # whole or not at all
    pl = scenario.placement
    return ScenarioReport(source=scenario.source, format=format, output=None if output is None else str(output),
                          aircraft=len(scenario.flights), flight_seconds=scenario.end_time, spacing_m=pl.spacing,
                          step_seconds=pl.step_seconds, pz_m=pl.pz, scenario=text)


# -- replay_bluesky ---------------------------------------------------------------------------
def _compare(scenario: _Input, replay: Any) -> list[dict[str, Any]]:
    """One row per pair airborne together: our closed-form distance against BlueSky's."""
    from checkers.bluesky.scenario import lattice_distances

    ours = lattice_distances(scenario.lattice, scenario.flights)
    spacing = scenario.placement.spacing
    rows = []
    for pair in sorted(set(ours) | set(replay.pairs)):
        lat = ours.get(pair)
        seen = replay.pairs.get(pair)
        rows.append({
            "aircraft": list(pair),
            "ours_edges": None if lat is None else lat[0],
            "ours_m": None if lat is None else lat[0] * spacing,
            "ours_step": None if lat is None else lat[1],
            **({} if seen is None else seen.as_dict()),
        })
    return rows


def _span(span: Any) -> str:
    return "-" if not span else f"{span[0]:.1f}-{span[1]:.1f} s"


@dataclass(frozen=True)
class ReplayReport(CommandReport):
    """A trace flown in BlueSky (``replay-bluesky``): the pairs BlueSky saw in conflict and in
    loss of separation, per pair our closest approach beside BlueSky's.

    ``verdict`` is ``"loss_of_separation"`` (the command exits 1) or ``"no_loss_of_separation"`` (0).
    """

    source: str
    aircraft: int
    spacing_m: float
    step_seconds: float
    pz_m: float
    dt: float
    trace_violation: dict[str, Any] | None
    bluesky_los_pairs: tuple[tuple[int, int], ...]
    bluesky_conflict_pairs: tuple[tuple[int, int], ...]
    pairs: tuple[dict[str, Any], ...]

    @property
    def verdict(self) -> str:
        return "loss_of_separation" if self.bluesky_los_pairs else "no_loss_of_separation"

    def to_dict(self) -> dict[str, Any]:
        """``replay-bluesky --json``."""
        return {
            "source": self.source,
            "spacing_m": self.spacing_m, "step_seconds": self.step_seconds, "pz_m": self.pz_m, "dt": self.dt,
            "trace_violation": self.trace_violation,
            "bluesky_los_pairs": [list(p) for p in self.bluesky_los_pairs],
            "bluesky_conflict_pairs": [list(p) for p in self.bluesky_conflict_pairs],
            "pairs": [dict(r) for r in self.pairs],
            "verdict": self.verdict,
        }

    def text(self) -> str:
        """What ``replay-bluesky`` prints: one line per pair, then the verdict."""
        v = self.trace_violation
        lines = [f"replay-bluesky: {self.source}: {self.aircraft} aircraft, spacing {self.spacing_m:g} m, "
                 f"step {self.step_seconds:g} s, protected zone {self.pz_m:g} m, BlueSky dt {self.dt:g} s",
                 ("  trace: " + (f"{v['kind']} at t={v['t']} between aircraft {v.get('aircraft')}"
                                 + (f" ({v['conflict']})" if v.get("conflict") else "") if v else "no violation")),
                 f"  {'pair':<7} {'ours (edges)':>12} {'ours (m)':>9} {'BlueSky (m)':>11} {'at':>8}  "
                 f"{'conflict':<15} {'loss of separation':<18}"]
        for r in self.pairs:
            ours = "-" if r["ours_edges"] is None else f"{r['ours_edges']:.4f}"
            ours_m = "-" if r["ours_m"] is None else f"{r['ours_m']:.1f}"
            bs = r.get("min_distance_m")
            bs_t = r.get("min_distance_time_s")
            lines.append(f"  {r['aircraft'][0]}-{r['aircraft'][1]:<5} {ours:>12} {ours_m:>9} "
                         f"{'-' if bs is None else f'{bs:.1f}':>11} {'-' if bs_t is None else f'{bs_t:.1f} s':>8}  "
                         f"{_span(r.get('conflict_s')):<15} {_span(r.get('los_s')):<18}")
        lines.append("LOSS OF SEPARATION in BlueSky: " + ", ".join(f"{a}-{b}" for a, b in self.bluesky_los_pairs)
                     if self.bluesky_los_pairs else "NO LOSS OF SEPARATION in BlueSky")
        return "\n".join(lines)


@_refusing_unknown_options
def replay_bluesky(trace: Any = None, *, n: int | None = None, index: int | None = None, lattice: Any = None,
                   resolver: str | None = None, rules: Any = None, fuel: int | None = None, min_len: int | None = None,
                   spacing: float = 1000.0, step_seconds: float = 60.0, pz: float = 200.0, dt: float = 0.5,
                   verbose: bool = False) -> ReplayReport:
    """Fly a trace (or a configuration) in BlueSky, headless, and report its conflicts: ``replay-bluesky``.

    Parameters
    ----------
    trace, n, index, lattice, resolver, rules, fuel, min_len, spacing, step_seconds, pz
        The input and its placement, as :func:`export_scenario` takes them.
    dt : float
        BlueSky's simulation time step in seconds (> 0).
    verbose : bool
        Let BlueSky's own messages through to stderr.

    Returns
    -------
    ReplayReport
        ``to_dict()`` is the command's ``--json``; ``verdict`` says whether BlueSky saw a
        loss of separation.

    Raises
    ------
    OptionError
        Bad input or placement (checked first), a non-positive ``dt``, then BlueSky not
        installed (``pip install 'aam-verify[bluesky]'``).
    TraceError
        A trace that does not parse, or one BlueSky cannot fly.

    Examples
    --------
    >>> from checkers import replay_bluesky
    >>> report = replay_bluesky(n=3, index=0, pz=200)  # doctest: +SKIP
    >>> report.verdict  # doctest: +SKIP
    'no_loss_of_separation'
    """
    from checkers.bluesky.replay import replay, unavailable
    from checkers.vocabulary import check_seconds

    check_seconds(dt, option="{dt}")
    scenario = _scenario_input(trace, spacing=spacing, step_seconds=step_seconds, pz=pz, n=n, index=index, lattice=lattice,
                               resolver=resolver, rules=rules, fuel=fuel, min_len=min_len)  # bad input first
    why = unavailable()  # then whether BlueSky is here
    if why is not None:
        raise OptionError(why)
    result = replay(scenario.lines(), n=len(scenario.flights), end_time=scenario.end_time, dt=dt,
                    reference=scenario.placement.reference, verbose=verbose)
    v = scenario.trace.document.get("violation")
    pl = scenario.placement
    return ReplayReport(
        source=scenario.source, aircraft=len(scenario.flights), spacing_m=pl.spacing, step_seconds=pl.step_seconds,
        pz_m=pl.pz, dt=dt,
        trace_violation=None if v is None else {k: v.get(k) for k in ("kind", "t", "aircraft", "conflict")},
        bluesky_los_pairs=tuple(result.los_pairs), bluesky_conflict_pairs=tuple(result.conflict_pairs),
        pairs=tuple(_compare(scenario, result)))
