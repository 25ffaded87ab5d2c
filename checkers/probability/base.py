"""Probability engines behind one interface, and a registry that skips what is not installed.

The question (SPEC §10, "Probabilistic"): each airborne aircraft is a step late in each
step with probability ``p``, independently; what are ``P_LoS(c)`` and ``P_FE(c)``, per
configuration ``c`` and as means over the scenario?  A :class:`ProbabilityEngine` takes a
:class:`ProbabilityRequest` and yields one :class:`ConfigProbability` per requested
configuration, in the order of ``request.indices``; :func:`run_probabilities` adds them up
into a :class:`ProbabilityReport` (and keeps the partial figures of an interrupted run).
Engines never print, never choose exit codes and never parse arguments.

The engines (:data:`BUILTIN`, one module each):

``exact``     ours: backward induction over the chain of (t, state) (:mod:`.chain`),
              compiled for the resolvers the numba kernel decides; floats, or rationals
              with ``exact``
``storm``     the Storm probabilistic model checker (stormpy) on the same chain, sound mode
``simulate``  Monte Carlo runs of :func:`models.dynamics.step` with random delays, seeded,
              with a Wilson confidence interval

In the manner of :mod:`checkers.engines.base`: an engine asked for by name is
checked for :meth:`ProbabilityEngine.unavailable` (a missing package: the message says
how to install it) and :meth:`ProbabilityEngine.refuses` (a request it cannot honour).
"""

from __future__ import annotations

import importlib
import math
import time
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any, Callable, ClassVar, Iterator, Mapping, Sequence

from models.errors import OptionError
from models.lattice import Lattice
from models.traffic import ConfigurationSpace

from checkers.limits import check_probability_text

__all__ = ["ProbabilityRequest", "ConfigProbability", "ProbabilityReport", "ProbabilityEngine", "ENGINES",
           "BUILTIN", "register", "load_builtin", "engine_named", "run_probabilities", "wilson_interval",
           "Undecided", "parse_probability", "parse_probabilities", "fraction_text"]

#: name -> engine; ``exact`` is the default.
ENGINES: dict[str, "ProbabilityEngine"] = {}
#: The built-in engines, by module (imported on first use: stormpy loads in a second).
BUILTIN = {"exact": "checkers.probability.exact", "storm": "checkers.probability.storm",
           "simulate": "checkers.probability.simulate"}


@dataclass(frozen=True, kw_only=True)
class ProbabilityRequest:
    """What to compute.

    ``p_delay`` are the delay probabilities, exact rationals (``0.05`` is ``1/20``); each
    engine computes all of them for each configuration.  ``exact``: also the exact
    rationals (``ConfigProbability.exact_los``).  ``workers``: threads or processes on this
    machine; ``scheduler``: a Dask scheduler (no probability engine takes one yet: they
    refuse it).  ``options``: engine settings (``runs``, ``seed``, ``confidence`` for
    ``simulate``).
    """

    lattice: Lattice
    space: ConfigurationSpace
    resolver: Any
    resolver_name: str
    fuel: int
    min_len: int
    indices: Sequence[int]
    p_delay: tuple[Fraction, ...]
    exact: bool = False
    workers: int | None = None
    scheduler: str | None = None
    progress: bool = False
    options: Mapping[str, Any] = field(default_factory=dict)
    #: ``"delay"``: the probabilities as polynomials in p (``p_delay`` is then empty);
    #: ``ConfigProbability.los_polynomial`` / ``fe_polynomial`` (:mod:`.parametric`).
    parametric: str | None = None
    #: SPEC §13: ``p_delay`` holds loss probabilities ``q`` instead: each equipped airborne
    #: aircraft loses its coordination round with probability ``q`` per step (nobody is delayed).
    #: The resolver is then a mixed fleet (:class:`~resolvers.mixed.MixedResolver`).
    lost: bool = False

    @property
    def n(self) -> int:
        return self.space.n


@dataclass(frozen=True)
class ConfigProbability:
    """One configuration's probabilities, one entry per ``p`` of the request.

    ``exact_los`` / ``exact_fe``: the rationals (``exact`` requests).  ``interval_los`` /
    ``interval_fe``: the Monte Carlo confidence intervals (``simulate``).  ``decided`` is
    False when the engine could not answer (Storm gave no value): the probabilities are
    then NaN and the scenario figures leave the configuration out.  ``states`` and
    ``branches``: the size of what the engine built — the compiled exact path its state
    graph (each collective state once, time left out), the other paths the chain of
    ``(t, state)``.
    """

    index: int
    p_los: tuple[float, ...]
    p_fe: tuple[float, ...]
    exact_los: tuple[Fraction, ...] | None = None
    exact_fe: tuple[Fraction, ...] | None = None
    interval_los: tuple[tuple[float, float], ...] | None = None
    interval_fe: tuple[tuple[float, float], ...] | None = None
    runs: int | None = None
    states: int | None = None
    branches: int | None = None
    decided: bool = True
    reason: str | None = None
    #: ``--parametric``: P_LoS and P_FE as integer coefficients of p^0, p^1, ... (trimmed).
    los_polynomial: tuple[int, ...] | None = None
    fe_polynomial: tuple[int, ...] | None = None


class Undecided(Exception):
    """An engine's backend answered neither way (raised inside engines, turned into a record)."""


@dataclass
class ProbabilityReport:
    """The scenario figures: sums over the decided configurations, per ``p``."""

    p_delay: tuple[Fraction, ...]
    configurations: int = 0
    decided: int = 0
    sum_los: list[float] = field(default_factory=list)
    sum_fe: list[float] = field(default_factory=list)
    exact_los: list[Fraction] | None = None
    exact_fe: list[Fraction] | None = None
    hits_los: list[int] | None = None
    hits_fe: list[int] | None = None
    runs: int = 0
    undecided: list[int] = field(default_factory=list)
    states: int = 0
    branches: int = 0
    max_states: int = 0
    complete: bool = True
    elapsed: float = 0.0
    stats: dict[str, Any] = field(default_factory=dict)
    #: ``--parametric``: the sums of the configurations' polynomials (integer coefficients).
    sum_los_polynomial: tuple[int, ...] | None = None
    sum_fe_polynomial: tuple[int, ...] | None = None

    def __post_init__(self) -> None:
        k = len(self.p_delay)
        self.sum_los = self.sum_los or [0.0] * k
        self.sum_fe = self.sum_fe or [0.0] * k

    def add(self, r: ConfigProbability) -> None:
        self.configurations += 1
        if not r.decided:
            self.undecided.append(r.index)
            return
        self.decided += 1
        for i in range(len(self.p_delay)):
            self.sum_los[i] += r.p_los[i]
            self.sum_fe[i] += r.p_fe[i]
        if r.exact_los is not None:
            if self.exact_los is None:
                self.exact_los = [Fraction(0)] * len(self.p_delay)
                self.exact_fe = [Fraction(0)] * len(self.p_delay)
            for i in range(len(self.p_delay)):
                self.exact_los[i] += r.exact_los[i]
                self.exact_fe[i] += r.exact_fe[i]
        if r.runs is not None:
            if self.hits_los is None:
                self.hits_los = [0] * len(self.p_delay)
                self.hits_fe = [0] * len(self.p_delay)
            for i in range(len(self.p_delay)):
                self.hits_los[i] += round(r.p_los[i] * r.runs)
                self.hits_fe[i] += round(r.p_fe[i] * r.runs)
            self.runs += r.runs
        if r.los_polynomial is not None:
            from checkers.probability.polynomial import add

            self.sum_los_polynomial = add(self.sum_los_polynomial or (0,), r.los_polynomial)
            self.sum_fe_polynomial = add(self.sum_fe_polynomial or (0,), r.fe_polynomial)
        if r.states is not None:
            self.states += r.states
            self.branches += r.branches or 0
            self.max_states = max(self.max_states, r.states)

    def mean_los(self, i: int) -> float:
        return self.sum_los[i] / self.decided if self.decided else math.nan

    def mean_fe(self, i: int) -> float:
        return self.sum_fe[i] / self.decided if self.decided else math.nan

    def mean_polynomials(self) -> tuple[tuple[Fraction, ...], tuple[Fraction, ...]] | None:
        """``--parametric``: the scenario means of P_LoS and P_FE, rational coefficients."""
        if self.sum_los_polynomial is None or not self.decided:
            return None
        return (tuple(Fraction(c, self.decided) for c in self.sum_los_polynomial),
                tuple(Fraction(c, self.decided) for c in self.sum_fe_polynomial))

    def mean_exact(self, i: int) -> tuple[Fraction, Fraction] | None:
        if self.exact_los is None or not self.decided:
            return None
        return self.exact_los[i] / self.decided, self.exact_fe[i] / self.decided


def wilson_interval(hits: int, runs: int, confidence: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (``hits`` of ``runs``).

    Covers the true proportion with probability about ``confidence`` even near 0 and 1,
    where the normal approximation ``p̂ ± z·sqrt(p̂(1-p̂)/n)`` collapses to a point.
    """
    if runs <= 0:
        return 0.0, 1.0
    from statistics import NormalDist

    z = NormalDist().inv_cdf(0.5 + confidence / 2)
    ph = hits / runs
    denom = 1 + z * z / runs
    centre = (ph + z * z / (2 * runs)) / denom
    half = z * math.sqrt(ph * (1 - ph) / runs + z * z / (4 * runs * runs)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def parse_probability(text: str, *, option: str = "--p-delay") -> Fraction:
    """A probability written as a decimal (``0.05``, ``5e-2``) or a fraction (``1/20``), exactly.

    ``0.1`` is the rational 1/10, not the nearest binary float.  Refused with
    :class:`OptionError` (one line): an empty item, NaN, infinity, a malformed number or
    fraction, a zero denominator, a value outside ``[0, 1]``, more digits or a larger exponent
    than :func:`checkers.limits.check_probability_text` takes.
    """
    item = text.strip()
    if not item:
        raise OptionError(f"{option}: an empty probability (expected a decimal such as 0.05 or a fraction such as 1/20)")
    check_probability_text(item, option=option)  # 1e-5000: refused before Fraction builds 10**5000
    try:
        value = Fraction(item)
    except ZeroDivisionError:
        raise OptionError(f"{option} {item!r}: zero denominator") from None
    except ValueError:
        raise OptionError(f"{option} {item!r} is not a probability (a decimal such as 0.05 or a fraction "
                          "such as 1/20; not NaN or infinity)") from None
    if not 0 <= value <= 1:
        raise OptionError(f"{option} {item!r} is outside [0, 1]")
    return value


def parse_probabilities(text: str, *, option: str = "--p-delay") -> tuple[Fraction, ...]:
    """A comma list of :func:`parse_probability` values, each at most once, at least one."""
    if not text.strip():
        raise OptionError(f"{option}: an empty list (give at least one probability, e.g. {option} 0.05)")
    values = tuple(parse_probability(part, option=option) for part in text.split(","))
    if len(set(values)) != len(values):
        raise OptionError(f"{option} {text!r} names a probability twice")
    return values


def fraction_text(value: Fraction) -> str:
    """``"num/den"`` (``"0/1"``, ``"1/1"`` included: one shape for every record).

    An exact probability's denominator grows as ``p``'s to the power of the delays in a
    run: ``--p-delay 1e-1000 --exact`` gives tens of thousands of digits, more than
    Python's ``str(int)`` writes (4,300): :func:`_decimal` writes them in pieces.
    """
    return f"{_decimal(value.numerator)}/{_decimal(value.denominator)}"


def _decimal(value: int) -> str:
    """``str(value)`` for an integer of any size (halves below Python's 4,300-digit limit)."""
    if value < 0:
        return "-" + _decimal(-value)
    if value.bit_length() < 13_000:  # < 3,914 digits
        return str(value)
    half = int(value.bit_length() * 0.30103) // 2
    high, low = divmod(value, 10**half)
    return _decimal(high) + _decimal(low).rjust(half, "0")


class ProbabilityEngine(ABC):
    """A way of computing ``P_LoS`` and ``P_FE``.  Subclasses set ``name`` and ``description``."""

    name: ClassVar[str]
    description: ClassVar[str]
    #: ``request.options`` keys this engine reads.
    options: ClassVar[frozenset[str]] = frozenset()
    #: Whether the answer is exact (a simulation's is an estimate with an interval).
    estimates: ClassVar[bool] = False

    def unavailable(self) -> str | None:
        """Why this engine cannot run here (a missing package, and how to install it), or ``None``."""
        return None

    def refuses(self, request: ProbabilityRequest) -> str | None:
        """Why this engine cannot honour ``request`` (one line), or ``None``."""
        if request.scheduler is not None:
            return (f"{{engine}} {self.name} runs on this machine: the probability engines take no {{scheduler}} "
                    "(they share no campaign layer yet; use {workers} for local cores)")
        return None

    def stats(self) -> dict[str, Any]:
        """The engine's own figures for the last run (merged into the ``--json`` summary)."""
        return {}

    def prepare(self, request: ProbabilityRequest) -> None:
        """Compile or load what a run of ``request`` needs, before its progress bar starts.

        :func:`run_probabilities` calls it first, so that the bar's rate and remaining time
        are the work's and not a kernel load's, and a bar on the screen means the work has
        begun.  :meth:`results` must not rely on it (a caller may iterate it directly).
        Default: nothing to prepare.
        """

    @abstractmethod
    def results(self, request: ProbabilityRequest) -> Iterator[ConfigProbability]:
        """One record per index of ``request.indices``, in that order."""


def register(engine: ProbabilityEngine) -> ProbabilityEngine:
    ENGINES[engine.name] = engine
    return engine


def load_builtin(names: Sequence[str] | None = None) -> None:
    """Import the built-in engine modules (each registers itself)."""
    for name in BUILTIN if names is None else names:
        if name not in ENGINES:
            importlib.import_module(BUILTIN[name])


def engine_named(name: str, request: ProbabilityRequest) -> ProbabilityEngine:
    """The engine ``name`` if it is installed and takes ``request``; else :class:`OptionError`."""
    if name not in BUILTIN:
        raise OptionError(f"unknown probability engine {name!r} (choose from {', '.join(BUILTIN)})")
    load_builtin([name])
    engine = ENGINES[name]
    why = engine.unavailable()
    if why is None:
        extra = sorted(set(request.options) - engine.options)
        why = f"takes no option {extra[0]!r}" if extra else engine.refuses(request)
    if why is not None:
        raise OptionError(f"{{engine}} {name}: {why}")
    return engine


def run_probabilities(engine: ProbabilityEngine, request: ProbabilityRequest, *,
                      on_result: Callable[[ConfigProbability], None] | None = None) -> ProbabilityReport:
    """Run ``engine`` over ``request`` and add the records up.

    An interrupt ends the run with ``complete = False`` and the figures of the
    configurations finished before it (the caller reports them as partial).
    """
    from checkers.progress import progress_bar

    report = ProbabilityReport(request.p_delay)
    bar = None
    started = time.perf_counter()
    try:
        engine.prepare(request)
        bar = progress_bar(total=len(request.indices), enabled=request.progress,
                           desc=f"check-probability {engine.name}")
        for r in engine.results(request):
            report.add(r)
            if on_result is not None:
                on_result(r)
            bar.update(1)
    except KeyboardInterrupt:
        report.complete = False
    finally:
        if bar is not None:
            bar.close()
        report.elapsed = time.perf_counter() - started
        report.stats = engine.stats()
    return report
