"""The proofs as functions: prove_pairwise, prove_step, prove_safety, prove_live (Z3) and
prove_margin (exact arithmetic), their certificates and SMT-LIB files.

Each function is one ``prove-*`` command: options named as its long options, refused as
it refuses them (:mod:`models.errors`, options named in braces: ``str(error)`` reads
``timeout``, the command prints ``--timeout``), and a frozen report whose
:meth:`~checkers.api.CommandReport.to_dict` is the command's ``--json``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from models.errors import OptionError
from proofs.verdicts import COUNTEREXAMPLE, PROVED, REFUTED

from checkers import limits
from checkers.api._common import CommandReport, _html_table, _lattice, _refusing_unknown_options, _whole
from checkers.vocabulary import HOLDS, INTERRUPTED, UNKNOWN, VIOLATION, check_seconds

__all__ = ["PairwiseProof", "StepReport", "SafetyProof", "LivenessProof", "MarginProof", "prove_pairwise",
           "prove_step", "prove_safety", "prove_live", "prove_margin", "proof_lattice", "check_proof_outputs",
           "write_smt2", "write_certificate"]


# -- what the proofs share --------------------------------------------------------------------
def proof_lattice(lattice: Any, unbounded: bool = False) -> Any:
    """The lattice of a proof, or ``None`` for the unbounded plane.

    Parameters
    ----------
    lattice : str, Path, Lattice or None
        A spec (``"hex:2"``, ``"para:5x4"``), a JSON vertex file or a lattice; ``None`` is hex:2.
    unbounded : bool
        The unbounded plane instead (exclusive with ``lattice``).

    Returns
    -------
    Lattice or None
        ``None`` for the plane.

    Raises
    ------
    OptionError
        ``lattice`` given with ``unbounded``.
    LatticeError
        A spec or file that does not describe a lattice.

    Examples
    --------
    >>> proof_lattice(None).spec, proof_lattice(None, unbounded=True)
    ('hex:2', None)
    """
    if unbounded:
        if lattice is not None:
            raise OptionError("{lattice} and {unbounded} are exclusive: the plane has no lattice")
        return None
    return _lattice(lattice if lattice is not None else "hex:2")


def _proof_rules(rules: Any, *, encodable: bool = True) -> Any:
    """The rules (a file, a table or ``None``: the paper's), refused if the Z3 encoding does not
    model them (``encodable``; the pairwise proof refuses its own cases itself)."""
    from proofs.encoding import require_encodable
    from resolvers.rules import RightOfWay, load_rules

    loaded = rules if isinstance(rules, RightOfWay) else load_rules(None if rules is None else str(rules))
    if encodable:
        require_encodable(loaded)
    return loaded


def _verdict(status: str) -> str:
    """A proof's status as a verdict of :mod:`checkers.vocabulary` (what a command's exit status says)."""
    if status == PROVED:
        return HOLDS
    if status in (COUNTEREXAMPLE, REFUTED):
        return VIOLATION
    return INTERRUPTED if status == INTERRUPTED else UNKNOWN


@dataclass(frozen=True)
class _Proof(CommandReport):
    """What every Z3 proof report has: the solver's ``status``, ``n`` and the proof's own ``result``."""

    status: str
    n: int
    result: Any

    @property
    def proved(self) -> bool:
        """The status is ``proved`` (for :func:`prove_live` on a lattice, also see :attr:`verdict`)."""
        return self.status == PROVED

    @property
    def verdict(self) -> str:
        """``holds`` (proved), ``violation`` (a counterexample, refuted), ``unknown`` or
        ``interrupted``: :mod:`checkers.vocabulary`'s verdicts, which the commands' exit statuses say."""
        return _verdict(self.status)

    def _repr_html_(self) -> str:
        r = self.result
        rows: list[tuple[str, object]] = [("status", self.status), ("n", self.n)]
        if r is not None:
            rows += [(name, getattr(r, name)) for name in ("geometry", "method", "claim", "reason")
                     if getattr(r, name, None) is not None]
            rows.append(("solver seconds", f"{r.seconds:.2f}"))
        return _html_table(rows, caption=f"{type(self).__name__}: {self.status}")


def check_proof_outputs(*, timeout: Any, trace_out: Any, smt2: Any, rules: Any, lattice: Any,
                        certificate: Any = None) -> None:
    """The checks every proof makes before it runs: the time limit, every output writable, none an input.

    (``trace_out`` once overwrote the rules file: refused before the proof, not after it.)

    Parameters
    ----------
    timeout : float
        The solver's time limit per query, seconds: finite and > 0.
    trace_out, smt2, certificate : str, Path or None
        The trace file, the SMT-LIB directory and the certificate directory to be written.
    rules, lattice : Any
        The inputs (paths are compared with the outputs; tables and lattices are not files).

    Returns
    -------
    None
        Nothing: the outputs may be written.

    Raises
    ------
    OptionError
        A bad time limit, an output that cannot be written or that is an input.

    Examples
    --------
    >>> check_proof_outputs(timeout=60, trace_out=None, smt2=None, rules=None, lattice="hex:2")
    """
    from checkers.atomic import check_distinct, check_output_dir, check_output_file

    check_seconds(timeout, option="{timeout}")
    if trace_out is not None:
        check_output_file(trace_out, option="{trace_out}")
    if smt2 is not None:  # also refuses an existing file that is not a directory
        check_output_dir(smt2, option="{smt2}")
    if certificate is not None:
        check_output_dir(certificate, option="{certificate}")
    path_like = (str, Path)
    check_distinct(outputs={"{trace_out}": trace_out, "{smt2}": smt2, "{certificate}": certificate},
                   inputs={"{rules}": rules if isinstance(rules, path_like) else None,
                           "{lattice}": lattice if isinstance(lattice, path_like) else None})


def write_smt2(directory: Any, obligations: Any) -> list[str]:
    """Every obligation as an SMT-LIB 2 file in ``directory``.

    Parameters
    ----------
    directory : str, Path or None
        Where to write (created if missing); ``None`` writes nothing.
    obligations : sequence of proofs.smtlib.Obligation
        The proof's obligations.

    Returns
    -------
    list of str
        The paths written.

    Raises
    ------
    OptionError
        The directory cannot be written.

    Examples
    --------
    >>> write_smt2(None, [])
    []
    """
    from proofs.smtlib import write_obligations

    if directory is None:
        return []
    try:
        return [str(p) for p in write_obligations(directory, obligations)]
    except OSError as exc:
        raise OptionError(f"cannot write {{smt2}} directory {directory}: {exc.strerror}") from None


def write_certificate(directory: Any, result: Any) -> list[str]:
    """A proof's certificate into ``directory``: its obligations as ``.smt2`` files (each
    asserts a negation and must answer ``unsat``) and a ``README.txt`` (with PDR, also
    ``invariant.txt``).

    Parameters
    ----------
    directory : str, Path or None
        Where to write (created if missing); ``None`` writes nothing.
    result : proofs.safety.SafetyResult
        A proved result.

    Returns
    -------
    list of str
        The paths written.

    Raises
    ------
    OptionError
        The directory cannot be written.
    """
    from proofs.smtlib import write_obligations

    if directory is None:
        return []
    try:
        paths = [str(p) for p in write_obligations(directory, result.certificate)]
        notes = [f"Certificate of: {result.method}", f"{result.geometry}, N = {result.n}, rules {result.rules.name!r}",
                 "Each .smt2 file asserts the negation of one obligation and ends with (check-sat); every one",
                 "must answer unsat (e.g. cvc5 FILE or z3 FILE). Files:"]
        notes += [f"  {Path(p).name}: " + ob.claim.splitlines()[0] for p, ob in zip(paths, result.certificate)]
        if not result.certificate:
            notes.append("  (none: this proof rests on states blocked as proved unreachable by backward search)")
        readme = Path(directory) / "README.txt"
        readme.write_text("\n".join(notes) + "\n")
        paths.append(str(readme))
        if result.invariant is not None:
            inv = Path(directory) / "invariant.txt"
            inv.write_text(result.invariant.sexpr() + "\n")
            paths.append(str(inv))
        return paths
    except OSError as exc:
        raise OptionError(f"cannot write {{certificate}} directory {directory}: {exc.strerror}") from None


# -- prove-pairwise ---------------------------------------------------------------------------
@dataclass(frozen=True)
class PairwiseProof(_Proof):
    """The result of :func:`prove_pairwise`: ``status`` (``proved``, ``counterexample``,
    ``unknown`` or ``interrupted``), ``result`` (the :class:`proofs.pairwise.PairwiseResult`,
    ``None`` if interrupted), the trace written; :meth:`to_dict` is ``prove-pairwise --json``."""

    trace: str | None = None
    rules: Any = None  # the RightOfWay proved

    def to_dict(self) -> dict[str, Any]:
        if self.result is None:  # interrupted before every obligation was decided
            return {"status": self.status, "rules": self.rules.name, "trace": None}
        return {**self.result.to_json(), "trace": self.trace}


@_refusing_unknown_options
def prove_pairwise(*, lattice: Any = None, unbounded: bool = False, rules: Any = None, timeout: float = 120.0,
                   fuel: int = 20, trace_out: Any = None) -> PairwiseProof:
    """Prove with Z3 that the implicit rules keep any two aircraft separated: ``prove-pairwise``.

    Two obligations over every state of two airborne aircraft at distinct vertices (any
    positions, headings and destinations): ``separation`` (the next step has no vertex or
    swap conflict, both moves are edges) and ``give_way`` (in every conflict of nominal
    moves exactly one aircraft gives way).

    Parameters
    ----------
    lattice : str, Path, Lattice or None
        Where: a spec, a vertex file or a lattice; ``None`` is hex:2.
    unbounded : bool
        The unbounded plane instead (exclusive with ``lattice``).
    rules : str, Path, RightOfWay or None
        The right-of-way rules (a TOML or JSON file, or a table); ``None`` is the paper's.
    timeout : float
        The solver's time limit per query, seconds.
    fuel : int
        Fuel of the counterexample trace's run.
    trace_out : str, Path or None
        Write a counterexample as an ``aam-trace/1`` trace (``check-trace`` replays it).

    Returns
    -------
    PairwiseProof
        ``verdict`` is ``holds``, ``violation``, ``unknown`` (a solver gave up) or
        ``interrupted`` (Ctrl-C during the proof; ``result`` is then ``None``).

    Raises
    ------
    OptionError
        A bad option, an output that cannot be written or is an input, a lattice without two vertices.
    LatticeError, RulesError
        A lattice or rules that do not parse, or rules the encoding does not model.

    Examples
    --------
    >>> proof = prove_pairwise(lattice="para:2x2")  # doctest: +SKIP
    >>> proof.verdict, [o["status"] for o in proof.to_dict()["obligations"]]  # doctest: +SKIP
    ('holds', ['proved', 'proved'])
    """
    from proofs import pairwise

    from checkers.interrupts import is_interrupt
    from checkers.traces.format import run_to_trace, write_trace

    _whole(fuel, "fuel", 1)
    limits.flag(unbounded, name="unbounded")
    check_proof_outputs(timeout=timeout, trace_out=trace_out, smt2=None, rules=rules, lattice=lattice)
    lat = proof_lattice(lattice, unbounded)
    if lat is not None and lat.size < 2:
        # no state of two aircraft at distinct vertices exists: "proved" would be vacuous
        raise OptionError(f"{{lattice}} {lat.spec} has {lat.size} vertex: two aircraft need two distinct "
                          "vertices, so there is nothing to prove (hex:1 is the smallest hex lattice)")
    right_of_way = _proof_rules(rules, encodable=False)
    try:
        result = pairwise.prove_pairwise(lattice=lat, rules=right_of_way, timeout=timeout)
    except BaseException as exc:  # Z3's "interrupted from keyboard" included, and ctypes.ArgumentError once interrupted
        if not is_interrupt(exc):
            raise
        return PairwiseProof(INTERRUPTED, 2, None, rules=right_of_way)
    trace_path = None
    cex = next((o for o in result.obligations if o.counterexample is not None), None)
    if cex is not None and cex.counterexample is not None and trace_out:
        where = lat if lat is not None else pairwise.trace_lattice(cex.counterexample)
        run = pairwise.counterexample_run(cex.counterexample, lattice=where, rules=right_of_way, fuel=fuel)
        # start=True: the solver's state is named even when it is its plans' t = 0 state
        # (which state Z3 returns is its model's choice; see tests/test_proofs_pairwise.py)
        trace = run_to_trace(run, resolver="implicit", rules=right_of_way.to_dict(), decisions=True, start=True)
        trace["property"] = {"obligation": cex.name, "claim": cex.description, "geometry": result.geometry}
        write_trace(trace_out, trace)  # complete, or not at all (a temporary file renamed into place)
        trace_path = str(trace_out)
    return PairwiseProof(result.status, 2, result, trace_path, right_of_way)


# -- prove-step -------------------------------------------------------------------------------
@dataclass(frozen=True)
class StepReport(_Proof):
    """The result of :func:`prove_step`: ``status`` (``proved``, ``counterexample`` or
    ``unknown``), ``result`` (the :class:`proofs.step.StepResult`), the traces and SMT-LIB
    files written; :meth:`to_dict` is ``prove-step --json``."""

    traces: tuple[str, ...] = ()
    smt2: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        r = self.result
        return {
            "geometry": r.geometry, "n": self.n, "rules": r.rules.name, "status": r.status,
            "claim": r.claim, "solver_seconds": r.seconds, "reason": r.reason,
            "counterexamples": [
                {"state": c.state.to_json(), "seconds": c.seconds,
                 "reachability": c.reachability.to_json() if c.reachability else None}
                for c in r.counterexamples
            ],
            "reachable_found": r.reachable is not None, "exhausted": r.exhausted,
            "traces": list(self.traces), "smt2": list(self.smt2),
        }


@_refusing_unknown_options
def prove_step(n: int = 3, *, lattice: Any = None, unbounded: bool = False, rules: Any = None,
               timeout: float = 600.0, max_counterexamples: int = 20, history: int = 0, classify: bool = True,
               horizon: int = 6, min_len: int = 4, fuel: int = 20, trace_out: Any = None,
               smt2: Any = None) -> StepReport:
    """Prove with Z3 that from every state of ``n`` airborne aircraft the next step keeps
    separation: ``prove-step``.

    A counterexample state is classified (reachable from a configuration or not, by
    backward search); unreachable ones are blocked and the solver asked again, up to
    ``max_counterexamples``.

    Parameters
    ----------
    n : int
        Airborne aircraft, at least 2 (2 is the pairwise theorem).
    lattice, unbounded, rules, timeout : Any
        As :func:`prove_pairwise` (``timeout`` defaults to 600 s).
    max_counterexamples : int
        Unreachable counterexamples blocked and re-solved, at most.
    history : int
        Search only states with a ``history``-step past (finite lattices; 0: all states).
    classify : bool
        Classify counterexamples (``False`` is ``--no-classify``: report the first).
    horizon : int
        On the plane, the backward search's depth.
    min_len : int
        Minimum plan length of a configuration.
    fuel : int
        Fuel of the runs written.
    trace_out : str, Path or None
        Write the counterexample (the reachable one if found) as an ``aam-trace/1`` trace.
    smt2 : str, Path or None
        Write the obligation as an SMT-LIB 2 file into this directory.

    Returns
    -------
    StepReport

    Raises
    ------
    OptionError
        A bad option, an output that cannot be written or is an input.
    LatticeError, RulesError
        A lattice or rules that do not parse, or rules the encoding does not model.

    Examples
    --------
    >>> prove_step(2, lattice="para:2x2", min_len=1).verdict  # doctest: +SKIP
    'holds'
    """
    from models.dynamics import simulate
    from proofs.history import airborne_history
    from proofs.reach import REACHABLE, classify_state
    from proofs.states import embedding_lattice, scenario_of, state_of
    from proofs.step import prove_step as _prove_step
    from resolvers.implicit import ImplicitResolver

    from checkers.traces.format import run_to_trace, write_trace

    _whole(n, "n", 2)
    for name, value, minimum in (("max_counterexamples", max_counterexamples, 1), ("history", history, 0),
                                 ("horizon", horizon, 1), ("min_len", min_len, 1), ("fuel", fuel, 1)):
        _whole(value, name, minimum)
    for name, value in (("unbounded", unbounded), ("classify", classify)):
        limits.flag(value, name=name)
    check_proof_outputs(timeout=timeout, trace_out=trace_out, smt2=smt2, rules=rules, lattice=lattice)
    lat = proof_lattice(lattice, unbounded)
    if history and lat is None:
        raise OptionError("{history} needs a finite lattice (the initial headings are read from its table)")
    if trace_out is not None and Path(trace_out).is_dir():
        raise OptionError(f"{{trace_out}} {trace_out} is a directory")
    right_of_way = _proof_rules(rules)
    if lat is not None and n > lat.size:
        raise OptionError(f"{{n}} {n} is larger than lattice {lat.spec} ({lat.size} vertices)")
    facts = None
    if history:
        facts = lambda g, s: airborne_history(g, lat, right_of_way, s, history, min_len=min_len).term  # noqa: E731
    classifier = None
    if classify:
        classifier = lambda st: classify_state(lattice=lat, rules=right_of_way, state=st,  # noqa: E731
                                               min_len=min_len, fuel=fuel, horizon=horizon)
    result = _prove_step(lattice=lat, rules=right_of_way, n=n, timeout=timeout, facts=facts, classify=classifier,
                         max_counterexamples=max_counterexamples)
    files = write_smt2(smt2, [result.obligation] if result.obligation is not None else [])
    traces: list[str] = []
    if result.counterexamples and trace_out:
        chosen = result.reachable or result.counterexamples[0]
        where = lat if lat is not None else embedding_lattice(chosen.state)
        scenario = scenario_of(where, chosen.state)
        run = simulate(scenario, ImplicitResolver(rules=right_of_way).policy(scenario), fuel=fuel,
                       start=state_of(where, chosen.state))
        trace = run_to_trace(run, resolver="implicit", rules=right_of_way.to_dict(), decisions=True, start=True)
        trace["property"] = {"obligation": f"step-n{n}", "claim": result.claim, "geometry": result.geometry}
        traces.append(str(write_trace(trace_out, trace)))
        reach = chosen.reachability
        if reach is not None and reach.verdict == REACHABLE and reach.run is not None:
            path = Path(trace_out)
            full = run_to_trace(reach.run, resolver="implicit", rules=right_of_way.to_dict(), min_len=min_len,
                                decisions=True)
            traces.append(str(write_trace(path.with_name(path.stem + "-from-configuration" + path.suffix), full)))
    return StepReport(result.status, n, result, tuple(traces), tuple(files))


# -- prove-safety -----------------------------------------------------------------------------
@dataclass(frozen=True)
class SafetyProof(_Proof):
    """The result of :func:`prove_safety`: ``status`` (``proved``, ``refuted`` or
    ``unknown``), ``result`` (the :class:`proofs.safety.SafetyResult`), the trace and SMT-LIB
    files written; :meth:`to_dict` is ``prove-safety --json``."""

    trace: str | None = None
    smt2: tuple[str, ...] = ()
    certificate: tuple[str, ...] = ()  # the certificate's files written (--certificate)

    def to_dict(self) -> dict[str, Any]:
        r = self.result
        return {
            "geometry": r.geometry, "n": self.n, "rules": r.rules.name, "status": r.status,
            "method": r.method, "reason": r.reason, "solver_seconds": r.seconds,
            "queries": [{"name": q.name, "status": q.status, "seconds": q.seconds} for q in r.queries],
            "configuration": None if r.run is None else r.run.scenario.configuration.index,
            "cti": None if r.cti is None else r.cti.to_json(),
            "cti_reachability": None if r.cti_reachability is None else r.cti_reachability.to_json(),
            "blocked": r.blocked, "trace": self.trace, "smt2": list(self.smt2),
            "method_used": r.engine, "explanation": list(r.explanation), "certificate": list(self.certificate),
            "invariant": None if r.invariant_size is None else {"lemmas": r.invariant_size[0],
                                                                "sub_terms": r.invariant_size[1]},
            "delays": r.delays, "schedule": None if r.schedule is None else [list(d) for d in r.schedule],
        }


@_refusing_unknown_options
def prove_safety(n: int = 3, *, lattice: Any = None, unbounded: bool = False, rules: Any = None,
                 timeout: float = 600.0, search_depth: int = 4, search_configurations: int = 1_000_000,
                 max_depth: int = 1, max_ctis: int = 20, min_len: int = 4, fuel: int = 20, progress: bool = False,
                 trace_out: Any = None, smt2: Any = None, method: str = "auto", certificate: Any = None,
                 delays: int = 0, pdr_timeout: float = 60.0) -> SafetyProof:
    """Prove with Z3 that every run of ``n`` aircraft keeps separation for ever, or find a real
    counterexample: ``prove-safety``.

    Parameters
    ----------
    n : int
        Aircraft, at least 2.
    lattice, unbounded, rules, timeout : Any
        As :func:`prove_pairwise` (``timeout`` defaults to 600 s).
    search_depth, search_configurations, max_depth, max_ctis : int
        k-induction's bounded search depth, configurations flown, history depth and
        counterexamples to induction blocked per depth (``prove-safety --help``).
    min_len : int
        Minimum plan length.
    fuel : int
        The horizon of ``bmc`` and of ``delays``, and the fuel of the runs written.
    progress : bool
        Show the flight search's progress on stderr.
    trace_out, smt2 : str, Path or None
        Write a real counterexample as a trace; every obligation into an SMT-LIB directory.
    method : str
        ``auto``, ``kind``, ``pdr`` or ``bmc`` (:func:`proofs.safety.prove_safety`).
    certificate : str, Path or None
        A directory for a proof's certificate (``.smt2`` obligations, each expected ``unsat``).
    delays : int
        Under every schedule of at most this many delays (SPEC §10, BMC to the fuel horizon).
    pdr_timeout : float
        The seconds ``auto`` gives PDR before BMC.

    Returns
    -------
    SafetyProof

    Raises
    ------
    OptionError
        A bad option, a method that does not apply, an output that cannot be written or is an input.
    ConfigurationError, LatticeError, RulesError
        ``n`` too large for the lattice; a lattice or rules that do not parse or cannot be encoded.

    Examples
    --------
    >>> prove_safety(2, lattice="para:2x2", min_len=1).verdict  # doctest: +SKIP
    'holds'
    """
    from proofs.safety import prove_safety as _prove_safety

    from checkers.progress import progress as progress_bar
    from checkers.traces.format import run_to_trace, write_trace

    _whole(n, "n", 2)
    for name, value, minimum in (("search_depth", search_depth, 0), ("search_configurations", search_configurations, 0),
                                 ("max_depth", max_depth, 1), ("max_ctis", max_ctis, 0), ("min_len", min_len, 1),
                                 ("fuel", fuel, 1)):
        _whole(value, name, minimum)
    for name, value in (("unbounded", unbounded), ("progress", progress)):
        limits.flag(value, name=name)
    _whole(delays, "delays", 0)
    _proof_method(method, delays, unbounded)
    check_seconds(pdr_timeout, option="{pdr_timeout}")
    check_proof_outputs(timeout=timeout, trace_out=trace_out, smt2=smt2, rules=rules, lattice=lattice,
                        certificate=certificate)
    lat = proof_lattice(lattice, unbounded)
    if trace_out is not None and Path(trace_out).is_dir():
        raise OptionError(f"{{trace_out}} {trace_out} is a directory")
    right_of_way = _proof_rules(rules)
    if lat is not None:
        from models.traffic import ConfigurationSpace

        ConfigurationSpace(lat, n, min_len=min_len)  # N too large: one-line error
    bar = lambda items, total: progress_bar(items, total=total, enabled=progress, desc="configurations")  # noqa: E731
    if delays:
        from proofs.safety import prove_delays

        result = prove_delays(lattice=lat, rules=right_of_way, n=n, budget=delays, timeout=timeout,
                              min_len=min_len, fuel=fuel, progress=bar)
    else:
        result = _prove_safety(lattice=lat, rules=right_of_way, n=n, method=method, timeout=timeout,
                               search_depth=search_depth, max_depth=max_depth, max_ctis=max_ctis,
                               search_configurations=search_configurations, min_len=min_len, fuel=fuel,
                               pdr_timeout=pdr_timeout, progress=bar)
    files = write_smt2(smt2, list(result.obligations))
    certified = write_certificate(certificate, result) if result.status == PROVED else []
    trace = None
    if result.run is not None and trace_out:
        doc = run_to_trace(result.run, resolver="implicit", rules=right_of_way.to_dict(), min_len=min_len,
                           decisions=True)  # as every counterexample: show-trace --explain reads them
        doc["property"] = {"claim": f"every run of {n} aircraft keeps separation", "geometry": result.geometry}
        trace = str(write_trace(trace_out, doc))
    return SafetyProof(result.status, n, result, trace, tuple(files), tuple(certified))


def _proof_method(method: str, delays: Any, unbounded: bool) -> None:
    """Refuse a method that does not apply, with the reason (before any proof runs)."""
    from proofs.safety import METHODS

    if method not in METHODS:
        raise OptionError(f"{{method}}: unknown method {method!r} (choose from {', '.join(METHODS)})")
    if unbounded and method in ("pdr", "bmc"):
        raise OptionError(f"{{method}} {method} needs a finite lattice: its initial states are a lattice's "
                          "configurations and the plane has none (use kind or auto with {unbounded})")
    if delays and method in ("kind", "pdr"):
        raise OptionError(f"{{delays}} is decided by bounded model checking to the fuel horizon ({{method}} bmc "
                          f"or auto); the {method} encoding has no delays")
    if delays and unbounded:
        raise OptionError("{delays} needs a finite lattice (bounded model checking of its configurations)")


# -- prove-live -------------------------------------------------------------------------------
@dataclass(frozen=True)
class LivenessProof(_Proof):
    """The result of :func:`prove_live`: ``status`` (``proved``, ``counterexample`` or
    ``unknown``), ``result`` (the :class:`proofs.liveness.LivenessResult`), the SMT-LIB files
    and the trace written; :meth:`to_dict` is ``prove-live --json``.

    On a finite lattice with two aircraft the constant bound is part of the claim: proved
    without a bound is verdict ``unknown`` (exit 3 of the command)."""

    smt2: tuple[str, ...] = ()
    trace: str | None = None
    needs_bound: bool = False  # two aircraft on a finite lattice: "holds" also needs the bound B

    @property
    def verdict(self) -> str:
        if self.proved and self.needs_bound and self.result.bound is None:
            return UNKNOWN
        return _verdict(self.status)

    def to_dict(self) -> dict[str, Any]:
        r = self.result
        return {
            "geometry": r.geometry, "rules": r.rules.name, "status": r.status, "solver_seconds": r.seconds,
            "obligations": [{"name": o.name, "claim": o.claim, "status": o.status, "seconds": o.seconds,
                             "counterexample": o.counterexample.to_json() if o.counterexample else None}
                            for o in r.obligations],
            "bound": r.bound,
            "bound_queries": [{"bound": b, "status": v, "seconds": s} for b, v, s in r.bound_queries],
            "witness": None if r.bound_witness is None else r.bound_witness.scenario.configuration.index,
            "smt2": list(self.smt2), "n": self.n, "trace": self.trace,
        }


@_refusing_unknown_options
def prove_live(n: int = 2, *, lattice: Any = None, unbounded: bool = False, rules: Any = None,
               timeout: float = 600.0, smt2: Any = None, min_len: int = 4, max_bound: int = 8, fuel: int = 20,
               trace_out: Any = None) -> LivenessProof:
    """Prove with Z3 that every run lands everyone: ``prove-live``.

    Two aircraft: a ranking function (the sum of distances to destination strictly
    decreases every step, from every state), hence ``flown <= dist + the other's dist``;
    on a finite lattice also the tightest constant B with ``flown <= dist + B``.  Three or
    more (finite lattices): every run that keeps separation lands everyone by
    ``t = fuel``, by bounded model checking of every configuration; else the first
    configuration with a fuel emergency.

    Parameters
    ----------
    n : int
        Aircraft, at least 2 (3 or more on a finite lattice only).
    lattice, unbounded, rules, timeout : Any
        As :func:`prove_pairwise` (``timeout`` defaults to 600 s).
    smt2 : str, Path or None
        Write the obligations (for ``n >= 3`` the unrolling, the certificate) into this directory.
    min_len : int
        Minimum plan length.
    max_bound : int
        The largest B tried.
    fuel : int
        Fuel: the horizon for ``n >= 3``, and of the bound's witness run.
    trace_out : str, Path or None
        ``n >= 3``: write a fuel-emergency run as an ``aam-trace/1`` trace.

    Returns
    -------
    LivenessProof

    Raises
    ------
    OptionError
        A bad option, ``n >= 3`` on the plane, an output that cannot be written or is an input.
    ConfigurationError, LatticeError, RulesError
        ``n`` too large for the lattice; a lattice or rules that do not parse or cannot be encoded.

    Examples
    --------
    >>> proof = prove_live(lattice="para:2x2", min_len=1, max_bound=2)  # doctest: +SKIP
    >>> proof.verdict, proof.result.bound  # doctest: +SKIP
    ('holds', 1)
    """
    from models.traffic import ConfigurationSpace
    from proofs import liveness

    from checkers.traces.format import run_to_trace, write_trace

    _whole(n, "n", 2)
    for name, value, minimum in (("min_len", min_len, 1), ("max_bound", max_bound, 0), ("fuel", fuel, 1)):
        _whole(value, name, minimum)
    limits.flag(unbounded, name="unbounded")
    check_proof_outputs(timeout=timeout, trace_out=trace_out, smt2=smt2, rules=rules, lattice=lattice)
    lat = proof_lattice(lattice, unbounded)
    if n != 2 and lat is None:
        raise OptionError(f"{{n:{n}}} needs a finite lattice (bounded model checking of its configurations); "
                          "on the plane it covers two aircraft")
    right_of_way = _proof_rules(rules)
    if lat is not None:
        ConfigurationSpace(lat, n, min_len=min_len)  # N too large: one-line error
    if n == 2:
        result = liveness.prove_live(lattice=lat, rules=right_of_way, timeout=timeout, min_len=min_len,
                                     max_bound=max_bound, fuel=fuel)
    else:
        result = liveness.prove_landing(lattice=lat, rules=right_of_way, n=n, timeout=timeout, min_len=min_len,
                                        fuel=fuel)
    files = write_smt2(smt2, list(result.smt))
    trace = None
    witness: Any = result.bound_witness  # a Run (fuel emergency, n >= 3) or None
    if trace_out and witness is not None and n > 2:
        doc = run_to_trace(witness, resolver="implicit", rules=right_of_way.to_dict(), min_len=min_len,
                           decisions=True)
        trace = str(write_trace(trace_out, doc))
    return LivenessProof(result.status, n, result, tuple(files), trace, needs_bound=lat is not None and n == 2)


# -- prove-margin -----------------------------------------------------------------------------
@dataclass(frozen=True)
class MarginProof(CommandReport):
    """The result of :func:`prove_margin`: ``result`` (the :class:`proofs.margin.MarginProof`:
    the margin, its tight cases, the levels) and ``z3`` (whether Z3 re-checked every case);
    :meth:`to_dict` is ``prove-margin --json``."""

    result: Any
    z3: bool = False

    @property
    def proved(self) -> bool:
        """The margin is half an edge, every case checked."""
        return bool(self.result.proved)

    @property
    def verdict(self) -> str:
        """``holds`` if proved, else ``violation`` (a bug in the case analysis)."""
        return HOLDS if self.proved else VIOLATION

    def to_dict(self) -> dict[str, Any]:
        doc: dict[str, Any] = self.result.as_dict()
        return doc


@_refusing_unknown_options
def prove_margin(*, z3: bool = False) -> MarginProof:
    """Prove the continuous margin that lattice separation guarantees: ``prove-margin``.

    Every one-step geometry of two aircraft on the triangular lattice (relative positions
    within 3 edges, each aircraft flying one of its 6 edges or staying put) that keeps
    lattice separation, with its exact closest approach; a bound covers the rest.  Two
    aircraft that keep lattice separation stay at least half an edge apart.

    Parameters
    ----------
    z3 : bool
        Also check every case with Z3 over the reals (a few seconds).

    Returns
    -------
    MarginProof

    Raises
    ------
    OptionError
        ``z3`` that is not a bool.

    Examples
    --------
    >>> proof = prove_margin()
    >>> proof.verdict, proof.to_dict()["margin"], proof.to_dict()["cases_checked"]
    ('holds', 0.5, 1716)
    """
    from proofs.margin import prove

    limits.flag(z3, name="z3")
    return MarginProof(prove(z3=z3), z3)
