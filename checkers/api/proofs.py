"""The proofs as functions: prove_step and prove_safety (Z3), their certificates and SMT-LIB files."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from models.errors import OptionError

from checkers import limits
from checkers.api._common import _html_table, _lattice, _refusing_unknown_options, _whole
from checkers.vocabulary import spell


# -- proofs -----------------------------------------------------------------------------------
def proof_lattice(lattice: Any, unbounded: bool = False) -> Any:
    """The lattice of a proof (``None``: the unbounded plane); ``lattice=None`` is hex:2."""
    if unbounded:
        if lattice is not None:
            raise OptionError("lattice and unbounded are exclusive: the plane has no lattice")
        return None
    return _lattice(lattice if lattice is not None else "hex:2")


def _proof_rules(rules: Any) -> Any:
    from proofs.encoding import require_encodable
    from resolvers.rules import RightOfWay, load_rules

    loaded = rules if isinstance(rules, RightOfWay) else load_rules(None if rules is None else str(rules))
    require_encodable(loaded)
    return loaded


@dataclass(frozen=True)
class _Proof:
    """What every proof report has: the solver's ``status``, ``n`` and the proof's own ``result``."""

    status: str
    n: int
    result: Any

    @property
    def proved(self) -> bool:
        return self.status == "proved"

    def _repr_html_(self) -> str:
        r = self.result
        rows: list[tuple[str, object]] = [("status", self.status), ("n", self.n)]
        rows += [(name, getattr(r, name)) for name in ("geometry", "method", "claim", "reason")
                 if getattr(r, name, None) is not None]
        rows.append(("solver seconds", f"{r.seconds:.2f}"))
        return _html_table(rows, caption=f"{type(self).__name__}: {self.status}")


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
               horizon: int = 6, min_len: int = 4, fuel: int = 20, trace_out: Any = None, smt2: Any = None,
               spelling: Mapping[str, str] | None = None) -> StepReport:
    """Prove with Z3 that from every state of ``n`` airborne aircraft the next step keeps
    separation: ``prove-step`` as a function (options named as its long options;
    ``classify=False`` is ``--no-classify``).  ``lattice=None`` is hex:2; ``unbounded=True``
    the plane.  Raises the toolkit's errors for bad input.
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
    check_proof_outputs(timeout=timeout, trace_out=trace_out, smt2=smt2, rules=rules, lattice=lattice,
                        spelling=spelling)
    lat = proof_lattice(lattice, unbounded)
    if history and lat is None:
        raise OptionError(spell("{history} needs a finite lattice (the initial headings are read from its table)",
                                spelling))
    if trace_out is not None and Path(trace_out).is_dir():
        raise OptionError(spell(f"{{trace_out}} {trace_out} is a directory", spelling))
    right_of_way = _proof_rules(rules)
    if lat is not None and n > lat.size:
        raise OptionError(spell(f"{{n}} {n} is larger than lattice {lat.spec} ({lat.size} vertices)", spelling))
    facts = None
    if history:
        facts = lambda g, s: airborne_history(g, lat, right_of_way, s, history, min_len=min_len).term  # noqa: E731
    classifier = None
    if classify:
        classifier = lambda st: classify_state(lattice=lat, rules=right_of_way, state=st,  # noqa: E731
                                               min_len=min_len, fuel=fuel, horizon=horizon)
    result = _prove_step(lattice=lat, rules=right_of_way, n=n, timeout=timeout, facts=facts, classify=classifier,
                         max_counterexamples=max_counterexamples)
    files = write_smt2(smt2, [result.obligation] if result.obligation is not None else [], spelling)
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
                 delays: int = 0, pdr_timeout: float = 60.0,
                 spelling: Mapping[str, str] | None = None) -> SafetyProof:
    """Prove with Z3 that every run of ``n`` aircraft keeps separation for ever, or find a real
    counterexample: ``prove-safety`` as a function (options named as its long options).
    ``lattice=None`` is hex:2; ``unbounded=True`` the plane.  ``method``: ``auto``, ``kind``,
    ``pdr`` or ``bmc`` (:func:`proofs.safety.prove_safety`); ``certificate``: a directory for
    a proof's certificate (``.smt2`` obligations, each expected ``unsat``); ``delays=K``: under
    every schedule of at most K delays (SPEC §10, BMC to the fuel horizon); ``pdr_timeout``:
    the seconds ``auto`` gives PDR before BMC.  Raises the toolkit's errors for bad input.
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
    _proof_method(method, delays, unbounded, spelling)
    from checkers.vocabulary import check_seconds

    check_seconds(pdr_timeout, option=spell("{pdr_timeout}", spelling))
    check_proof_outputs(timeout=timeout, trace_out=trace_out, smt2=smt2, rules=rules, lattice=lattice,
                        spelling=spelling, certificate=certificate)
    lat = proof_lattice(lattice, unbounded)
    if trace_out is not None and Path(trace_out).is_dir():
        raise OptionError(spell(f"{{trace_out}} {trace_out} is a directory", spelling))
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
    files = write_smt2(smt2, list(result.obligations), spelling)
    certified = write_certificate(certificate, result, spelling) if result.status == "proved" else []
    trace = None
    if result.run is not None and trace_out:
        doc = run_to_trace(result.run, resolver="implicit", rules=right_of_way.to_dict(), min_len=min_len,
                           decisions=True)  # as every counterexample: show-trace --explain reads them
        doc["property"] = {"claim": f"every run of {n} aircraft keeps separation", "geometry": result.geometry}
        trace = str(write_trace(trace_out, doc))
    return SafetyProof(result.status, n, result, trace, tuple(files), tuple(certified))


def _proof_method(method: str, delays: Any, unbounded: bool, spelling: Mapping[str, str] | None) -> None:
    """Refuse a method that does not apply, with the reason (before any proof runs)."""
    from proofs.safety import METHODS

    if method not in METHODS:
        raise OptionError(spell(f"{{method}}: unknown method {method!r} (choose from {', '.join(METHODS)})", spelling))
    if unbounded and method in ("pdr", "bmc"):
        raise OptionError(spell(f"{{method}} {method} needs a finite lattice: its initial states are a lattice's "
                                "configurations and the plane has none (use kind or auto with {unbounded})",
                                spelling))
    if delays and method in ("kind", "pdr"):
        raise OptionError(spell(f"{{delays}} is decided by bounded model checking to the fuel horizon ({{method}} bmc "
                                f"or auto); the {method} encoding has no delays", spelling))
    if delays and unbounded:
        raise OptionError(spell("{delays} needs a finite lattice (bounded model checking of its configurations)",
                                spelling))


def write_certificate(directory: Any, result: Any, spelling: Mapping[str, str] | None = None) -> list[str]:
    """A proof's certificate into ``directory``: its obligations as ``.smt2`` files (each
    asserts a negation and must answer ``unsat``) and a ``README.txt`` (with PDR, also
    ``invariant.txt``); none if ``directory`` is ``None``.  The paths written."""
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
        raise OptionError(spell(f"cannot write {{certificate}} directory {directory}: {exc.strerror}", spelling)) from None


def check_proof_outputs(*, timeout: Any, trace_out: Any, smt2: Any, rules: Any, lattice: Any, spelling: Mapping[str, str] | None = None,
                        certificate: Any = None) -> None:
    """The prove-* checks before the proof: the time limit, every output writable, none an input
    (``trace_out`` once overwrote the rules file) — before the proof, not after it."""
    from checkers.atomic import check_distinct, check_output_dir, check_output_file
    from checkers.vocabulary import check_seconds

    check_seconds(timeout, option=spell("{timeout}", spelling))
    if trace_out is not None:
        check_output_file(trace_out, option=spell("{trace_out}", spelling))
    if smt2 is not None:  # also refuses an existing file that is not a directory
        check_output_dir(smt2, option=spell("{smt2}", spelling))
    if certificate is not None:
        check_output_dir(certificate, option=spell("{certificate}", spelling))
    path_like = (str, Path)
    check_distinct(outputs={spell("{trace_out}", spelling): trace_out, spell("{smt2}", spelling): smt2,
                            spell("{certificate}", spelling): certificate},
                   inputs={spell("{rules}", spelling): rules if isinstance(rules, path_like) else None,
                           spell("{lattice}", spelling): lattice if isinstance(lattice, path_like) else None})


def write_smt2(directory: Any, obligations: Any, spelling: Mapping[str, str] | None = None) -> list[str]:
    """Every obligation as an SMT-LIB 2 file in ``directory`` (none if ``None``); their paths."""
    from proofs.smtlib import write_obligations

    if directory is None:
        return []
    try:
        return [str(p) for p in write_obligations(directory, obligations)]
    except OSError as exc:
        raise OptionError(spell(f"cannot write {{smt2}} directory {directory}: {exc.strerror}", spelling)) from None


