"""``check-probability`` as a function (:func:`check_probability`), and the probabilities as exact
polynomials in p (:func:`probability_polynomials`, ``check-probability --parametric``)."""

from __future__ import annotations

import copy
import math
import os
import time
from dataclasses import dataclass, field
from fractions import Fraction
from typing import TYPE_CHECKING, Any, Callable, Sequence

from models.errors import OptionError

from checkers import limits
from checkers.api._common import CommandReport, _html_table, _lattice, _refusing_unknown_options, _rules
from checkers.vocabulary import HOLDS, INTERRUPTED, UNKNOWN, VIOLATION

if TYPE_CHECKING:
    from models.lattice import Lattice
    from models.traffic import ConfigurationSpace

    from checkers.atomic import AtomicText
    from checkers.probability.base import ConfigProbability, ProbabilityEngine, ProbabilityRequest
    from checkers.probability.base import ProbabilityReport as Tally
    from checkers.probability.polynomial import PStar

__all__ = ["ProbabilityReport", "check_probability", "ParametricReport", "probability_polynomials", "engine_names",
           "resolver_names", "fleet_resolver"]

#: What a probability option takes: ``"0.05"``, ``"1/20"``, ``"0,0.05,0.1"`` (read exactly), a
#: :class:`~fractions.Fraction`, a number (a float as its shortest decimal: ``0.1`` is 1/10), or a list of them.
Probabilities = str | float | Fraction | Sequence[str | float | Fraction]


# -- check-probability -------------------------------------------------------------------------
@dataclass(frozen=True)
class ProbabilityReport(CommandReport):
    """What ``check-probability`` found: :meth:`to_dict` is its ``--json``, :meth:`text` its table.

    ``summaries``: one ``--json`` summary per probability given (``--parametric``: one, the
    polynomials).  ``verdict``: :data:`~checkers.vocabulary.HOLDS` (figures, or every p within
    ``max_p``), :data:`~checkers.vocabulary.VIOLATION` (the scenario's P(LoS) exceeds ``max_p``
    at some p), :data:`~checkers.vocabulary.UNKNOWN` (an engine could not decide a
    configuration, or a simulation's interval straddles ``max_p``) or
    :data:`~checkers.vocabulary.INTERRUPTED` (the figures are over the ``configurations``
    finished of ``total``).  ``undecided``: the configurations the engine could not decide.
    """

    summaries: tuple[dict[str, Any], ...]
    verdict: str
    engine: str
    configurations: int
    total: int
    undecided: tuple[int, ...]
    complete: bool
    parametric: bool = False
    lines: tuple[str, ...] = field(default=(), repr=False)

    def to_dict(self) -> Any:  # the command's --json: a list when several p were given
        """``check-probability --json``: the summary (a list of them, one per p, when several p were given)."""
        docs = copy.deepcopy(list(self.summaries))
        return docs[0] if len(docs) == 1 else docs

    def text(self) -> str:
        """The command's text summary (what it prints without ``--json``)."""
        return "\n".join(self.lines)

    def _repr_html_(self) -> str:
        d = self.summaries[0]
        what = "p_lost" if "p_lost" in d else "p_delay"
        rows: list[tuple[str, object]] = [(k, d[k]) for k in ("n", "engine", "lattice", "resolver", "fuel", "min_len",
                                                              "space", "configurations", "complete") if k in d]
        rows.append(("verdict", self.verdict))
        for s in self.summaries:
            if what in s:
                rows.append((f"P(LoS), P(FE) at {what} = {s[what + '_exact']}",
                             f"{s['p_loss_of_separation']}, {s['p_fuel_emergency']}"))
        if "p_loss_of_separation_polynomial" in d:
            rows.append(("mean P_LoS(p), coefficients of p^0, p^1, ...",
                         _coefficients(tuple(d["p_loss_of_separation_polynomial"]))))
        return _html_table(rows, caption="check_probability")


@_refusing_unknown_options
def check_probability(*, n: int, p_delay: Probabilities | None = None, p_lost: Probabilities | None = None,
                      equipped: Sequence[int] | None = None, parametric: str | bool | None = None,
                      target: str | float | Fraction | None = None, at: str | float | Fraction | None = None,
                      likeliest: str | float | Fraction | None = None, trace: str | os.PathLike[str] | None = None,
                      lattice: Any = "hex:2", resolver: str = "implicit", rules: Any = None,
                      fuel: int = 20, min_len: int = 4, engine: str = "exact", exact: bool = False,
                      max_p: str | float | Fraction | None = None, runs: int | None = None,
                      confidence: float | None = None, results: str | os.PathLike[str] | None = None,
                      sample: int | None = None, seed: int | None = None, workers: int | None = None,
                      scheduler: str | None = None, progress: bool = False) -> ProbabilityReport:
    """The probability of a loss of separation and of a fuel emergency under random delays
    (SPEC §10) or lost coordination rounds (SPEC §13): ``check-probability`` as a function.

    Options are the command's long options with underscores; each is refused here exactly as
    the command refuses it, before any file is written.  ``results`` and ``trace`` are written
    (whole or not at all) as the command writes them.

    Parameters
    ----------
    n : int
        Number of aircraft.
    p_delay : str, float, Fraction or a list of them, optional
        The delay probabilities p (``"0.05"``, ``"1/20"``, ``"0,0.05,0.1"``; read exactly, a float
        by its shortest decimal).  Required unless ``p_lost``, ``parametric`` or ``target``.
    p_lost : same as ``p_delay``, optional
        Instead of ``p_delay``: the probability q that an equipped airborne aircraft loses its
        coordination round in a step (SPEC §13); with ``resolver="collaborative"`` or ``equipped``.
    equipped : list of int, optional
        A mixed fleet: the aircraft that negotiate (the others follow the implicit rules).
    parametric : str or bool, optional
        ``"delay"`` (or True): P(LoS) and P(FE) as exact polynomials in p (``"lost"`` is refused:
        SPEC §13's q is not a parameter yet).
    target : str, float or Fraction, optional
        Implies ``parametric``: the largest p* with mean P(LoS)(p) <= ``target`` on [0, p*], certified.
    at : str, float or Fraction, optional
        With ``parametric``: the means and their derivatives d/dp at p = ``at``.
    likeliest : str, float or Fraction, optional
        With ``parametric``: the most probable LoS history at p = ``likeliest`` (Viterbi).
    trace : path, optional
        With ``likeliest``: write that history as an ``aam-trace/1`` file.
    lattice : str or Lattice, default "hex:2"
        ``hex:R``, ``para:WxH``, a JSON vertex file, or a :class:`~models.lattice.Lattice`.
    resolver : str, default "implicit"
        A built-in resolver or a plug-in (``module:Class``, ``file.py:Class``, an entry point).
    rules : path or RightOfWay, optional
        Right-of-way rules (a TOML or JSON file, or a :class:`~resolvers.rules.RightOfWay`) for the implicit resolver.
    fuel : int, default 20
        Edges an aircraft may fly (the horizon F).
    min_len : int, default 4
        Minimum flight-plan length in edges.
    engine : str, default "exact"
        ``exact`` (ours), ``storm`` (stormpy) or ``simulate`` (Monte Carlo).
    exact : bool, default False
        Also the exact rationals (engines exact and storm).
    max_p : str, float or Fraction, optional
        A verdict: :data:`~checkers.vocabulary.VIOLATION` if the scenario's P(LoS) exceeds it.
    runs, confidence : optional
        ``engine="simulate"``: runs per configuration and p (default 1000), the intervals' level (0.95).
    results : path, optional
        One JSON line per configuration and p (``parametric``: per configuration).
    sample, seed : int, optional
        A seeded sample of ``sample`` configurations (``seed`` also seeds ``simulate``; default 0).
    workers : int, optional
        Threads for the exact engine's compiled path.
    scheduler : str, optional
        A Dask scheduler address: checked, then refused by every probability engine (with the reason).
    progress : bool, default False
        A progress bar on stderr.

    Returns
    -------
    ProbabilityReport
        ``to_dict()`` is the command's ``--json``; ``text()`` its table; ``verdict`` its exit status.
        A Ctrl-C during the run returns the partial figures (``verdict == "interrupted"``).

    Raises
    ------
    OptionError, ConfigurationError, LatticeError, RulesError, ResolverError
        For bad input, as the command refuses it; the message names the parameters (``p_delay``).

    Examples
    --------
    >>> from checkers import check_probability
    >>> report = check_probability(n=2, p_delay="1/10", sample=3, seed=1)
    >>> report.verdict, report.to_dict()["configurations"]
    ('holds', 3)
    """
    started = time.perf_counter()
    for name, value in (("n", n), ("fuel", fuel), ("min_len", min_len), ("sample", sample), ("workers", workers),
                        ("runs", runs)):
        if value is not None or name in ("n", "fuel", "min_len"):
            limits.whole(value, name=name, minimum=1)
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int)):
        raise OptionError(f"{{seed}} must be a whole number, not {limits.brief(seed)}")
    limits.flag(exact, name="exact")
    limits.flag(progress, name="progress")
    if p_lost is not None:
        if p_delay is not None:
            raise OptionError("{p_lost} and {p_delay} are two disturbances: give one (SPEC §13 defines no chain of "
                              "lost rounds and delays together)")
        if parametric not in (None, False):
            raise OptionError("{parametric} with {p_lost}: the loss probability is not a parameter yet "
                              "(give {p_lost} Q)")
    mode = _parametric_mode(parametric, target=target, trace=trace, likeliest=likeliest, at=at,
                            p_delay=p_delay, p_lost=p_lost, max_p=max_p, exact=exact)
    target_p = None if target is None else _in_open_unit(target, "target", "the risk budget R must be in (0, 1) "
                                                         "(R = 0 allows no loss of separation at all; R >= 1 every p)")
    at_p = None if at is None else _probabilities(at, "at", one=True)[0]
    likeliest_p = None if likeliest is None else _in_open_unit(likeliest, "likeliest", "p must be in (0, 1) (at 0 or 1 "
                                                               "one history has all the probability)", quoted=False)
    if p_lost is not None:
        ps = _probabilities(p_lost, "p_lost")
    else:
        ps = _probabilities(p_delay, "p_delay") if mode is None and p_delay is not None else ()
    max_p_value = None if max_p is None else _probabilities(max_p, "max_p", one=True)[0]
    if seed is not None and sample is None and engine != "simulate":
        raise OptionError("{seed} is the seed of {sample} (and of {engine} simulate): give {sample} K too")
    _check_outputs(results=results, trace=trace, rules=rules, lattice=lattice, workers=workers, scheduler=scheduler)
    lat = _lattice(lattice)
    space, indices, sample_text = _space(lat, n=n, min_len=min_len, sample=sample, seed=seed)
    fleet = fleet_resolver(n=n, resolver=resolver, rules=rules, fuel=fuel, equipped=equipped, lost=p_lost is not None)
    request = _request(lattice=lat, space=space, resolver=fleet, resolver_name=resolver, fuel=fuel, min_len=min_len,
                       indices=indices, p_delay=ps, exact=exact, workers=workers, scheduler=scheduler,
                       progress=progress, options=_engine_options(engine, runs=runs, confidence=confidence, seed=seed),
                       parametric=mode, lost=p_lost is not None)
    chosen = _engine_named(engine, request)  # refuses before any file is opened
    setting = _Setting(request=request, sample=sample, seed=seed, sample_text=sample_text, started=started)
    if mode is not None:
        return _parametric(setting, chosen, request, results=results, target=target_p, at=at_p,
                           likeliest=likeliest_p, trace=trace, parametric=mode)
    what = "lost" if p_lost is not None else "delay"
    tally = _run(chosen, request, results, lambda out: None if out is None else _writer(out, lat, space, ps, exact, what))
    docs = _summaries(setting, chosen.name, tally, max_p=max_p_value, confidence=0.95 if confidence is None else confidence)
    lines = _format(docs, sample_text, lost=p_lost is not None).splitlines()
    if p_lost is not None:  # SPEC §13: the probability is the loss probability q
        docs = [_lost_keys(d, fleet) for d in docs]
    verdicts = [d.get("verdict") for d in docs]
    verdict = (INTERRUPTED if not tally.complete else VIOLATION if "exceeds" in verdicts
               else UNKNOWN if tally.undecided or "undecided" in verdicts else HOLDS)
    return ProbabilityReport(summaries=tuple(docs), verdict=verdict, engine=chosen.name,
                             configurations=tally.configurations, total=len(indices), undecided=tuple(tally.undecided),
                             complete=tally.complete, lines=tuple(lines))


def engine_names() -> tuple[str, ...]:
    """The built-in probability engines (``engine=``), the default first."""
    from checkers.probability.base import BUILTIN

    return tuple(BUILTIN)


def resolver_names() -> list[str]:
    """The built-in resolvers (``resolver=``), sorted; a plug-in is named ``module:Class`` or by its entry point."""
    from resolvers.registry import RESOLVERS

    return sorted(RESOLVERS)


@dataclass(frozen=True)
class _Setting:
    """What a summary repeats of the request (the scenario, the sample), and when the call started."""

    request: ProbabilityRequest
    sample: int | None
    seed: int | None
    sample_text: str
    started: float

    @property
    def total(self) -> int:
        return len(self.request.indices)

    def common(self) -> dict[str, Any]:
        """The fields every summary has after the figures: engine first, then the scenario."""
        r = self.request
        return {"lattice": r.lattice.spec, "vertices": r.lattice.size, "resolver": r.resolver_name,
                "fuel": r.fuel, "min_len": r.min_len, "space": len(r.space),
                "sample": None if self.sample is None else {"k": self.sample, "seed": 0 if self.seed is None else self.seed}}


def _parametric_mode(parametric: str | bool | None, *, target: Any, trace: Any, likeliest: Any, at: Any, p_delay: Any,
                     p_lost: Any, max_p: Any, exact: bool) -> str | None:
    """``parametric`` checked against the rest: ``"delay"`` (``target`` implies it) or ``None``."""
    mode = "delay" if parametric is True else None if parametric is False else parametric
    if target is not None and mode is None:
        mode = "delay"
    if trace is not None and likeliest is None:
        raise OptionError("{trace} FILE writes the likeliest LoS history of {likeliest} P: give {likeliest} too")
    if mode is None:
        if at is not None or likeliest is not None:
            raise OptionError(f"{'{at}' if at is not None else '{likeliest}'} P goes with {{parametric}}: give "
                              "{parametric} too")
        if p_delay is None and p_lost is None:
            raise OptionError("give {p_delay} P (the delay probability), or {parametric} / {target} R for P(LoS) "
                              "as a function of p")
        return None
    if mode == "lost":
        raise OptionError("{parametric} lost: the lost-round probability q needs SPEC §13 (lost coordination "
                          "messages), which is not implemented yet; {parametric} delay is available")
    if mode != "delay":
        raise OptionError(f"{{parametric}} {mode!r}: the parameter is 'delay' (the delay probability p)")
    if p_delay is not None:
        raise OptionError("{parametric} makes the delay probability p the unknown: it takes no {p_delay} "
                          "(one parameter at a time; use {at} P for the value and slope at one p)")
    if max_p is not None:
        raise OptionError("{max_p} is a verdict at given p: with {parametric} use {target} R (the largest p with "
                          "P(LoS) <= R)")
    if exact:
        raise OptionError("{exact} with {parametric}: the polynomials are exact already")
    return mode


def _probabilities(value: Any, name: str, *, one: bool = False) -> tuple[Fraction, ...]:
    """``value`` (text, a number, a Fraction or a list of them) as exact probabilities, each in [0, 1]."""
    from checkers.probability.base import parse_probabilities, parse_probability

    option = f"{{{name}}}"
    if isinstance(value, str) and not one:
        return parse_probabilities(value, option=option)
    items = [value] if one or not isinstance(value, (list, tuple)) else list(value)
    if not items:
        raise OptionError(f"{option}: an empty list (give at least one probability, e.g. {option} 0.05)")
    out = tuple(parse_probability(_probability_text(x, option), option=option) for x in items)
    if len(set(out)) != len(out):
        raise OptionError(f"{option} {value!r} names a probability twice")
    return out


def _probability_text(value: Any, option: str) -> str:
    if isinstance(value, Fraction):
        return f"{value.numerator}/{value.denominator}"
    if isinstance(value, bool) or not isinstance(value, (str, int, float)):
        raise OptionError(f"{option} must be a probability (a decimal such as 0.05, a fraction such as '1/20' or a "
                          f"Fraction), not {type(value).__name__}")
    return value if isinstance(value, str) else repr(value)  # a float by its shortest decimal: 0.1 is 1/10


def _in_open_unit(value: Any, name: str, why: str, *, quoted: bool = True) -> Fraction:
    """A probability strictly between 0 and 1; the message shows the text given (``quoted``) or its value."""
    p = _probabilities(value, name, one=True)[0]
    if not 0 < p < 1:
        shown = repr(_probability_text(value, name)) if quoted else str(p)
        raise OptionError(f"{{{name}}} {shown}: {why}")
    return p


def _check_outputs(*, results: Any, trace: Any, rules: Any, lattice: Any, workers: int | None,
                   scheduler: str | None) -> None:
    """The output paths (writable, none another output or an input), ``workers`` and ``scheduler``."""
    from checkers.atomic import check_distinct, check_output_file

    inputs = {name: value if isinstance(value, (str, os.PathLike)) else None  # a Lattice or RightOfWay object is no file
              for name, value in (("{rules}", rules), ("{lattice}", lattice))}
    if results is not None:
        check_output_file(results, option="{results}")
        check_distinct(outputs={"{results}": results}, inputs=inputs)
    if workers is not None:  # the bound check-safety's --workers has (threads here, processes there)
        from checkers.campaigns.executors import MAX_LOCAL_WORKERS

        if workers > MAX_LOCAL_WORKERS:
            raise OptionError(f"{{workers}} {workers}: at most {MAX_LOCAL_WORKERS} local threads")
    if trace is not None:
        check_output_file(trace, option="{trace}")
        check_distinct(outputs={"{trace}": trace, "{results}": results}, inputs=inputs)
    if scheduler is not None:
        from checkers.campaigns.executors import parse_scheduler_address

        parse_scheduler_address(scheduler)


def _space(lattice: Lattice, *, n: int, min_len: int, sample: int | None,
           seed: int | None) -> tuple[ConfigurationSpace, Sequence[int], str]:
    """The configurations of ``n`` aircraft, the indices checked (all, or a seeded sample) and how to say which."""
    from models.traffic import ConfigurationSpace

    space = ConfigurationSpace(lattice, n, min_len=min_len)
    if sample is None:
        return space, range(len(space)), "exhaustive"
    seed = 0 if seed is None else seed
    indices = space.sample_indices(sample, seed)
    return space, indices, f"sample of {len(indices):,} of {len(space):,}, seed {seed}"


def fleet_resolver(*, n: int, resolver: str, rules: Any, fuel: int, equipped: Sequence[int] | None,
                   lost: bool) -> Any:
    """The resolver of a probability run: ``resolver``, or a mixed fleet (SPEC §13) with ``equipped`` or ``lost``.

    Shared with ``export-model --format prism`` (the one reading of ``equipped`` and ``p_lost``).

    Parameters
    ----------
    n : int
        Number of aircraft (``equipped`` names aircraft ``0 .. n-1``).
    resolver : str
        The resolver's name (``implicit`` or ``collaborative`` for a mixed fleet).
    rules : path, optional
        Right-of-way rules for the implicit resolver (or the fleet's unequipped aircraft).
    fuel : int
        The horizon, which the ``strategic`` planner plans within.
    equipped : list of int, optional
        The equipped aircraft of a mixed fleet.
    lost : bool
        Lost coordination rounds (``p_lost``): a mixed fleet, everyone equipped by default.

    Returns
    -------
    Resolver

    Raises
    ------
    OptionError, ResolverError, RulesError
        A fleet with another resolver, ``lost`` without equipped aircraft, a bad list.
    """
    from resolvers.registry import make_resolver

    if not isinstance(resolver, str):
        raise OptionError(f"{{resolver}} must be a resolver's name (or a plug-in's module:Class), not "
                          f"{type(resolver).__name__}")
    options: dict[str, Any] = {}
    if rules is not None:
        options["rules"] = _rules(rules)
    if equipped is not None or lost:  # SPEC §13: a mixed fleet
        from checkers.api.safety import EQUIPAGE_RESOLVERS, equipped_list

        if resolver not in EQUIPAGE_RESOLVERS:
            raise OptionError(f"{{equipped}} and {{p_lost}} fly a fleet of implicit and collaborative aircraft (SPEC "
                              f"§13): {{resolver}} implicit or collaborative, not {resolver!r}")
        if equipped is None and resolver != "collaborative":
            raise OptionError("{p_lost} loses coordination messages, which only equipped aircraft send: give "
                              "{resolver} collaborative or {equipped} LIST")
        if isinstance(equipped, str) and equipped.strip() == "mixed":
            raise OptionError("{equipped} mixed is a worst case of check-safety: a probability model takes one "
                              "equipped set ({equipped} LIST)")
        fleet = range(n) if equipped is None else equipped_list(equipped, n)  # refuses a bad list, and text
        return make_resolver("mixed", equipped=list(fleet), **options)
    if resolver == "strategic":  # the planner must know the fuel it plans within
        options["fuel"] = fuel
    return make_resolver(resolver, **options)


def _engine_options(engine: str, *, runs: int | None, confidence: float | None, seed: int | None) -> dict[str, Any]:
    options: dict[str, Any] = {}
    if runs is not None:
        options["runs"] = runs
    if confidence is not None:
        if isinstance(confidence, bool) or not isinstance(confidence, (int, float)) or not (
                math.isfinite(confidence) and 0 < confidence < 1):
            raise OptionError(f"{{confidence}} must be in (0, 1), got {confidence}")
        options["confidence"] = confidence
    if engine == "simulate":
        options["seed"] = 0 if seed is None else seed
    return options


def _request(**fields: Any) -> ProbabilityRequest:
    from checkers.probability.base import ProbabilityRequest

    return ProbabilityRequest(**fields)


def _engine_named(name: Any, request: ProbabilityRequest) -> ProbabilityEngine:
    from checkers.probability.base import engine_named

    if not isinstance(name, str):
        raise OptionError(f"{{engine}} must be an engine's name, not {type(name).__name__}")
    return engine_named(name, request)


def _run(engine: ProbabilityEngine, request: ProbabilityRequest, results: Any,
         writer: Callable[[AtomicText | None], Callable[[ConfigProbability], None] | None]) -> Tally:
    """Run ``engine``, each record through ``writer(the results file, or None)``; what was computed
    is kept in ``results``, interrupted or not, and the file is left untouched if the run fails."""
    from checkers.atomic import AtomicText
    from checkers.probability.base import run_probabilities

    if results is None:
        return run_probabilities(engine, request, on_result=writer(None))
    with AtomicText(results, option="{results}") as out:  # committed when the run returns, discarded if it fails
        return run_probabilities(engine, request, on_result=writer(out))


def _aircraft(lattice: Lattice, conf: Any) -> list[dict[str, Any]]:
    return [{"origin": list(lattice.coords[p.origin]), "destination": list(lattice.coords[p.destination]),
             "priority": k} for k, p in enumerate(conf.plans)]


def _num(x: float) -> float | None:
    return None if math.isnan(x) else x


def _writer(out: AtomicText, lattice: Lattice, space: ConfigurationSpace, ps: tuple[Fraction, ...], exact: bool,
            what: str = "delay") -> Callable[[ConfigProbability], None]:
    """``on_result``: one JSON line per configuration and p (every line has the same shape);
    ``what`` names the probability (``p_delay``, or ``p_lost`` under SPEC §13)."""
    import json

    from checkers.probability.base import fraction_text

    def on_result(r: ConfigProbability) -> None:
        aircraft = _aircraft(lattice, space.unrank(r.index))
        for i, p in enumerate(ps):
            line: dict[str, Any] = {"index": r.index, "aircraft": aircraft, f"p_{what}": float(p),
                                    f"p_{what}_exact": fraction_text(p),
                                    "p_loss_of_separation": _num(r.p_los[i]), "p_fuel_emergency": _num(r.p_fe[i])}
            if exact and r.exact_los is not None and r.exact_fe is not None:
                line["p_loss_of_separation_exact"] = fraction_text(r.exact_los[i])
                line["p_fuel_emergency_exact"] = fraction_text(r.exact_fe[i])
            if r.interval_los is not None and r.interval_fe is not None:
                line["interval_loss_of_separation"] = list(r.interval_los[i])
                line["interval_fuel_emergency"] = list(r.interval_fe[i])
                line["runs"] = r.runs
            if r.states is not None:
                line["states"] = r.states
                line["branches"] = r.branches
            if not r.decided:
                line["undecided"] = r.reason
            out.write(json.dumps(line) + "\n")

    return on_result


def _summaries(setting: _Setting, engine: str, tally: Tally, *, max_p: Fraction | None,
               confidence: float) -> list[dict[str, Any]]:
    """One ``--json`` summary per p."""
    from checkers.probability.base import fraction_text, wilson_interval

    elapsed = time.perf_counter() - setting.started
    out = []
    for i, p in enumerate(tally.p_delay):
        doc: dict[str, Any] = {
            "n": setting.request.n, "p_delay": float(p), "p_delay_exact": fraction_text(p),
            "configurations": tally.configurations,
            "p_loss_of_separation": _num(tally.mean_los(i)), "p_fuel_emergency": _num(tally.mean_fe(i)),
            "engine": engine, **setting.common(),
            "decided": tally.decided, "undecided": len(tally.undecided), "undecided_first": tally.undecided[:5],
            "complete": tally.complete, "elapsed_seconds": elapsed, "engine_seconds": tally.elapsed,
        }
        exact = tally.mean_exact(i)
        if exact is not None:
            doc["p_loss_of_separation_exact"] = fraction_text(exact[0])
            doc["p_fuel_emergency_exact"] = fraction_text(exact[1])
        if tally.hits_los is not None and tally.hits_fe is not None:
            doc["runs"] = tally.runs
            doc["confidence"] = confidence
            doc["interval_loss_of_separation"] = list(wilson_interval(tally.hits_los[i], tally.runs, confidence))
            doc["interval_fuel_emergency"] = list(wilson_interval(tally.hits_fe[i], tally.runs, confidence))
        if tally.decided and tally.states:
            doc["states_mean"] = tally.states / tally.decided
            doc["branches_mean"] = tally.branches / tally.decided
            doc["states_max"] = tally.max_states
        doc.update(tally.stats)
        if max_p is not None:
            doc["max_p"] = float(max_p)
            doc["verdict"] = _verdict(tally, i, max_p, setting.total)
        out.append(doc)
    return out


def _verdict(tally: Tally, i: int, max_p: Fraction, total: int) -> str:
    """``exceeds``, ``within`` or ``undecided`` for the scenario's P(LoS) at the i-th p."""
    from checkers.probability.base import wilson_interval

    if not tally.complete:
        # the configurations not reached count 0: a lower bound on the mean over all of them
        return "exceeds" if tally.sum_los[i] / max(total, 1) > max_p else "interrupted"
    if tally.hits_los is not None:
        lo, hi = wilson_interval(tally.hits_los[i], tally.runs, float(tally.stats.get("confidence", 0.95)))
        return "exceeds" if lo > max_p else ("within" if hi <= max_p else "undecided")
    if tally.exact_los is not None and not tally.undecided:
        return "exceeds" if tally.exact_los[i] / tally.decided > max_p else "within"
    lower = tally.sum_los[i] / max(tally.configurations, 1)  # undecided ones count 0: a lower bound
    if lower > max_p:
        return "exceeds"
    return "undecided" if tally.undecided else "within"


def _lost_keys(doc: dict[str, Any], resolver: Any) -> dict[str, Any]:
    """A ``p_lost`` summary: ``p_lost`` / ``p_lost_exact`` for the probability, with the fleet."""
    out = {("p_lost" + k[len("p_delay"):] if k.startswith("p_delay") else k): v for k, v in doc.items()}
    out["disturbance"] = {"kind": "lost"}
    out["equipage"] = {"equipped": list(resolver.equipped)}
    return out


def _format(docs: list[dict[str, Any]], sample_text: str, *, lost: bool = False) -> str:
    """The text table; ``lost``: the probability is SPEC §13's loss probability q, not a delay's."""
    d = docs[0]
    what = "p_lost" if lost else "p_delay"
    path = f" ({d['path']})" if "path" in d else ""
    lines = [
        f"check-probability: {d['resolver']} resolver on {d['lattice']} ({d['vertices']} vertices), N={d['n']}, "
        f"fuel {d['fuel']}, minimum plan length {d['min_len']}",
        f"  engine {d['engine']}{path}, {d['configurations']:,} configurations ({sample_text})",
        f"  {what:<16} {'P(loss of separation)':>24} {'P(fuel emergency)':>24}",
    ]
    for doc in docs:
        p = doc["p_delay_exact"]
        label = f"{p} ({doc['p_delay']:g})" if "/" in p and not p.endswith("/1") else f"{doc['p_delay']:g}"
        los, fe = doc["p_loss_of_separation"], doc["p_fuel_emergency"]
        cells = f"{_fmt(los):>24} {_fmt(fe):>24}"
        if "interval_loss_of_separation" in doc:
            a, b = doc["interval_loss_of_separation"]
            c, e = doc["interval_fuel_emergency"]
            cells += f"   {100 * doc['confidence']:g}% [{a:.4f}, {b:.4f}] [{c:.4f}, {e:.4f}]"
        lines.append(f"  {label:<16} {cells}")
        if "p_loss_of_separation_exact" in doc:
            lines.append(f"  {'':<16} exact P(LoS) = {_brief(doc['p_loss_of_separation_exact'])}, "
                         f"P(FE) = {_brief(doc['p_fuel_emergency_exact'])}")
    if "states_mean" in d:
        lines.append(f"  per configuration: {d['states_mean']:,.0f} collective states, {d['branches_mean']:,.0f} "
                     f"{'lost-round' if lost else 'delay'} branches on average (at most {d['states_max']:,} states)")
    if "runs" in d:
        lines.append(f"  runs                 {d['runs']:,} ({d['runs'] // max(d['decided'], 1):,} per configuration and p)")
    lines.append(f"  elapsed              {d['elapsed_seconds']:.2f} s")
    if d["undecided"]:
        lines.append(f"  undecided            {d['undecided']:,} configurations (first {d['undecided_first']}); "
                     "the means leave them out")
    if not d["complete"]:
        lines.append(f"INTERRUPTED: the figures are over the {d['configurations']:,} configurations finished; no verdict")
    elif "verdict" in d:
        bad = [doc for doc in docs if doc["verdict"] == "exceeds"]
        unknown = [doc for doc in docs if doc["verdict"] == "undecided"]
        if bad:
            lines.append("EXCEEDS: P(loss of separation) > " + f"{d['max_p']:g} at p = "
                         + ", ".join(f"{doc['p_delay']:g}" for doc in bad))
        elif unknown:
            lines.append(f"UNDECIDED: cannot tell whether P(loss of separation) exceeds {d['max_p']:g}")
        else:
            lines.append(f"WITHIN: P(loss of separation) <= {d['max_p']:g} at every p")
    return "\n".join(lines)


def _fmt(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.10g}"


def _brief(text: str, width: int = 60) -> str:
    return text if len(text) <= width else f"{text[:width // 2]}…{text[-width // 4:]} ({len(text)} characters)"


# -- check-probability --parametric ----------------------------------------------------------
def _parametric(setting: _Setting, engine: ProbabilityEngine, request: ProbabilityRequest, *, results: Any,
                target: Fraction | None, at: Fraction | None, likeliest: Fraction | None, trace: Any,
                parametric: str) -> ProbabilityReport:
    """The ``--parametric`` run, its records and its summary (``--json`` and text)."""
    from checkers.probability.base import fraction_text
    from checkers.probability.polynomial import derivative, evaluate, p_star

    best: dict[str, Any] = {}
    tally = _run(engine, request, results, lambda out: _polynomial_writer(out, request, target, likeliest, best))
    means = tally.mean_polynomials()
    doc: dict[str, Any] = {"n": request.n, "parametric": parametric, "configurations": tally.configurations,
                           "engine": engine.name, **setting.common(),
                           "decided": tally.decided, "undecided": len(tally.undecided), "complete": tally.complete}
    star = None
    if means is not None:
        los, fe = means
        doc["p_loss_of_separation_polynomial"] = [fraction_text(c) for c in los]
        doc["p_fuel_emergency_polynomial"] = [fraction_text(c) for c in fe]
        doc["degree_los"], doc["degree_fe"] = len(los) - 1, len(fe) - 1
        if at is not None:
            doc["at"] = {"p": fraction_text(at),
                         **{f"{name}{kind}": fraction_text(Fraction(evaluate(poly, at)))
                            for name, poly in (("p_loss_of_separation", los), ("p_fuel_emergency", fe))
                            for kind, poly in (("", poly), ("_derivative", derivative(poly)))}}
        if target is not None and tally.complete:
            star = p_star(los, target)
            doc["target"] = fraction_text(target)
            doc.update(_star_fields(star))
            doc["p_star_certificate"] = star.certificate
    if likeliest is not None:
        doc["likeliest_los"] = None if not best else {
            "p": fraction_text(likeliest), "index": best["index"],
            "schedule": [list(d) for d in best["schedule"]],
            "probability": fraction_text(best["probability"]),
            "trace": _likeliest_trace(setting, trace, best) if trace is not None else None}
    doc["elapsed_seconds"] = time.perf_counter() - setting.started
    doc["engine_seconds"] = tally.elapsed
    if tally.decided and tally.states:
        doc["states_mean"] = tally.states / tally.decided
        doc["states_max"] = tally.max_states
    doc.update(tally.stats)
    verdict = INTERRUPTED if not tally.complete else UNKNOWN if tally.undecided else HOLDS
    return ProbabilityReport(summaries=(doc,), verdict=verdict, engine=engine.name,
                             configurations=tally.configurations, total=setting.total,
                             undecided=tuple(tally.undecided), complete=tally.complete, parametric=True,
                             lines=tuple(_parametric_lines(doc, setting, means, star, target, likeliest)))


def _parametric_lines(doc: dict[str, Any], setting: _Setting, means: tuple[tuple[Fraction, ...], ...] | None,
                      star: PStar | None, target: Fraction | None, likeliest: Fraction | None) -> list[str]:
    """The ``--parametric`` text summary."""
    from checkers.probability.base import fraction_text
    from checkers.probability.polynomial import poly_text

    r = setting.request
    lines = [f"check-probability --parametric: {r.resolver_name} resolver on {r.lattice.spec} "
             f"({r.lattice.size} vertices), N={r.n}, fuel {r.fuel}, minimum plan length {r.min_len}",
             f"  engine {doc['engine']}, {doc['configurations']:,} configurations ({setting.sample_text})"]
    if means is not None:
        lines.append(f"  mean P(LoS)(p) = {poly_text(means[0])}")
        lines.append(f"  mean P(FE)(p)  = {poly_text(means[1])}")
    if "at" in doc:
        a = doc["at"]
        lines.append(f"  at p = {a['p']}: P(LoS) = {float(Fraction(a['p_loss_of_separation'])):.10g}, "
                     f"dP(LoS)/dp = {float(Fraction(a['p_loss_of_separation_derivative'])):.10g}; P(FE) = "
                     f"{float(Fraction(a['p_fuel_emergency'])):.4g}, dP(FE)/dp = "
                     f"{float(Fraction(a['p_fuel_emergency_derivative'])):.4g} (exact in --json)")
    if star is not None and target is not None:
        lines += _star_lines(star, target)
    if doc.get("likeliest_los"):
        b = doc["likeliest_los"]
        lines.append(f"  likeliest LoS history at p = {b['p']}: configuration {b['index']}, delays "
                     f"{b['schedule']} (t, aircraft), probability {float(Fraction(b['probability'])):.6g}"
                     + (f"; trace {b['trace']}" if b["trace"] else ""))
    elif likeliest is not None:
        lines.append(f"  likeliest LoS history at p = {fraction_text(likeliest)}: none (no configuration "
                     "can lose separation)")
    lines.append(f"  elapsed              {doc['elapsed_seconds']:.2f} s")
    if not doc["complete"]:
        lines.append(f"INTERRUPTED: the polynomials are over the {doc['configurations']:,} configurations finished")
    return lines


def _star_fields(star: PStar) -> dict[str, Any]:
    """The ``p_star`` fields of a record or summary (strings "a/b")."""
    from checkers.probability.base import fraction_text

    return {"p_star": None if star.value is None else fraction_text(star.value),
            "p_star_float": None if star.value is None else float(star.value),
            "p_star_upper": None if star.upper is None else fraction_text(star.upper),
            "p_star_exact": star.exact, "p_star_reason": star.reason}


def _star_lines(star: PStar, target: Fraction) -> list[str]:
    from checkers.probability.base import fraction_text

    c = star.certificate
    if star.value is None:
        return [f"  p* for R = {float(target):g}: none ({star.reason})"]
    lo, hi = c.get("interval", [fraction_text(star.value)] * 2)
    out = [f"  p* for R = {float(target):g}: {float(star.value):.9g} (= {fraction_text(star.value)}"
           f"{', exact' if star.exact else ''}); the true p* lies in [{lo}, {hi}]",
           f"  certificate: Q(p) = mean P(LoS)(p) - R, times a positive integer: {len(c['Q_integer_coefficients'])} "
           f"integer coefficients (in --json); {star.reason}"]
    out.append("    Q (integer form, coefficients of p^0, p^1, ...): " + " ".join(c["Q_integer_coefficients"]))
    if "sturm_roots_in_(0,lo]" in c:
        out.append(f"    Sturm sequence ({c['sturm_sequence_length']} polynomials) of the odd-multiplicity part of Q "
                   f"(degree {c['odd_part_degree']}): {c['sturm_roots_in_(0,lo]']} roots in (0, lo], "
                   f"{c['sturm_roots_in_(lo,hi]']} in (lo, hi]; sign Q(0) = {c['sign_Q(0)']}, Q(lo) = {c['sign_Q(lo)']}, "
                   f"Q(hi) = {c['sign_Q(hi)']}")
    return out


def _polynomial_writer(out: AtomicText | None, request: ProbabilityRequest, target: Fraction | None,
                       likeliest_p: Fraction | None,
                       best: dict[str, Any]) -> Callable[[ConfigProbability], None]:
    """``on_result`` of ``parametric``: one JSON line per configuration (the coefficients as JSON
    integers) if ``out``; with ``likeliest_p`` the Viterbi pass per configuration, the likeliest
    of all kept in ``best``."""
    import json

    from checkers.probability.base import fraction_text
    from checkers.probability.parametric import configuration_chain, likeliest_schedule
    from checkers.probability.polynomial import p_star_fast

    def on_result(r: ConfigProbability) -> None:
        if r.los_polynomial is None or r.fe_polynomial is None:  # undecided (Storm)
            if out is not None:
                out.write(json.dumps({"index": r.index, "undecided": r.reason}) + "\n")
            return
        line: dict[str, Any] = {"index": r.index, "aircraft": _aircraft(request.lattice, request.space.unrank(r.index)),
                                "p_los_polynomial": list(r.los_polynomial), "p_fe_polynomial": list(r.fe_polynomial),
                                "states": r.states, "branches": r.branches}
        if target is not None and out is not None:
            line.update(_star_fields(p_star_fast(r.los_polynomial, target)))
        if likeliest_p is not None:
            found = likeliest_schedule(configuration_chain(request, r.index), likeliest_p)
            line["likeliest_los_schedule"] = None if found.schedule is None else [list(d) for d in found.schedule]
            line["likeliest_los_probability"] = fraction_text(found.probability)
            if found.schedule is not None and found.probability > best.get("probability", Fraction(0)):
                best.update(index=r.index, schedule=found.schedule, probability=found.probability)
        if out is not None:
            out.write(json.dumps(line) + "\n")

    return on_result


def _likeliest_trace(setting: _Setting, path: Any, best: dict[str, Any]) -> str:
    """Write the likeliest LoS history as a trace (``check-trace`` replays it); its path."""
    from models.disturbance import fly
    from models.state import Scenario

    from checkers.traces.format import write_trace
    from checkers.traces.writer import counterexample_document

    r = setting.request
    configuration = r.space.unrank(best["index"])
    scenario = Scenario.of(r.lattice, configuration)
    run = fly(scenario, r.resolver.disturbed_policy(scenario), fuel=r.fuel, schedule=best["schedule"])
    if run.outcome != "loss_of_separation":  # the chain and the transition function disagree: a bug, never hidden
        raise RuntimeError(f"configuration {best['index']}: the likeliest LoS history ends {run.outcome}")
    doc = counterexample_document(lattice=r.lattice, configuration=configuration, resolver=r.resolver,
                                  resolver_name=r.resolver_name, fuel=r.fuel, min_len=r.min_len, run=run)
    return str(write_trace(path, doc))


# -- probabilities as polynomials in p (check-probability --parametric) ------------------------
@dataclass(frozen=True)
class ParametricReport:
    """P_LoS and P_FE as exact polynomials in the delay probability p (``check-probability --parametric``).

    ``per_configuration[index] = (los, fe)``: integer coefficients of ``p^0, p^1, …``
    (trimmed; the zero polynomial is ``(0,)``).  ``mean_los`` / ``mean_fe``: the scenario
    means, :class:`~fractions.Fraction` coefficients.  Evaluate, differentiate and bound
    them with :func:`polynomial_value`, :func:`polynomial_derivative`,
    :func:`polynomial_bounds`; :func:`largest_tolerable_p` is ``--target``.
    """

    n: int
    resolver: str
    per_configuration: dict[int, tuple[tuple[int, ...], tuple[int, ...]]]
    mean_los: tuple[Any, ...]
    mean_fe: tuple[Any, ...]
    complete: bool

    def _repr_html_(self) -> str:
        rows: list[tuple[str, object]] = [("n", self.n), ("resolver", self.resolver),
                                          ("configurations", f"{len(self.per_configuration):,}"),
                                          ("complete", self.complete),
                                          ("mean P_LoS(p), coefficients of p^0, p^1, ...", _coefficients(self.mean_los)),
                                          ("mean P_FE(p), coefficients of p^0, p^1, ...", _coefficients(self.mean_fe))]
        return _html_table(rows, caption="probability_polynomials")


def _coefficients(poly: tuple[Any, ...]) -> str:
    shown = ", ".join(str(c) for c in poly[:6])
    return shown + (f", ... ({len(poly)} coefficients)" if len(poly) > 6 else "")


def probability_polynomials(n: int = 2, *, lattice: Any = "hex:2", resolver: str = "implicit", rules: Any = None,
                            fuel: int = 20, min_len: int = 4, sample: int | None = None, seed: int = 0,
                            engine: str = "exact", workers: int | None = None) -> ParametricReport:
    """``check-probability --parametric`` as a function.

    Parameters
    ----------
    n, lattice, resolver, rules, fuel, min_len, sample, seed, engine, workers
        As the command's options (``rules``: a rules file for the implicit resolver;
        ``sample``: a seeded sample of that many configurations; ``engine``: exact or storm).

    Returns
    -------
    ParametricReport

    Raises
    ------
    OptionError
        An engine that cannot take the request (``simulate``; ``storm`` without its
        parametric builder), as the command refuses it.

    Examples
    --------
    >>> report = probability_polynomials(2, sample=5, seed=1)
    >>> len(report.per_configuration), report.complete
    (5, True)
    """
    from checkers.probability.base import run_probabilities

    lat = _lattice(lattice)
    space, indices, _ = _space(lat, n=n, min_len=min_len, sample=sample, seed=seed)
    request = _request(lattice=lat, space=space, resolver=fleet_resolver(n=n, resolver=resolver, rules=rules, fuel=fuel,
                                                                    equipped=None, lost=False),
                       resolver_name=resolver, fuel=fuel, min_len=min_len, indices=indices, p_delay=(),
                       workers=workers, parametric="delay")
    per: dict[int, tuple[tuple[int, ...], tuple[int, ...]]] = {}

    def keep(r: Any) -> None:  # a parametric request: both polynomials are set
        per[r.index] = (r.los_polynomial, r.fe_polynomial)

    report = run_probabilities(_engine_named(engine, request), request, on_result=keep)
    means = report.mean_polynomials() or ((0,), (0,))
    return ParametricReport(n=n, resolver=resolver, per_configuration=per, mean_los=means[0], mean_fe=means[1],
                            complete=report.complete)
