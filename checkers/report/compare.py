"""The campaigns of ``compare-resolvers``: the paper's Section 3 comparison, measured.

Runs implicit, collaborative and strategic on the same configuration sets (through the
campaign layer: local cores, a Dask scheduler, a results store to resume), the MIP
oracle for optimality gaps, the rule-set variants and larger N, the equity statistics
and P(fuel emergency) against the fuel load (:mod:`checkers.report.fuel`); then
:mod:`checkers.report.claims` writes ``index.md``, the figures and traces.  The command
line is :mod:`checkers.cli.compare_resolvers`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Sequence

from models.lattice import Lattice
from models.traffic import ConfigurationSpace
from resolvers.registry import make_resolver
from resolvers.rules import DEFAULT_RULES, RightOfWay

from checkers.campaigns.executors import Executor, run_campaign
from checkers.campaigns.jobs import Job
from checkers.report.claims import RunSummary
from checkers.report.equity import EquityTally
from checkers.report.fuel import FuelCurve, fuel_independent, strategic_fuel_curve
from checkers.results import ConfigResult, Tally
from checkers.traces.format import load_trace
from checkers.traces.writer import traces_folder, write_counterexample

if TYPE_CHECKING:
    from checkers.campaigns.store import ResultStore

__all__ = ["MAIN_RESOLVERS", "VARIANTS", "Spec", "default_specs", "run_spec", "oracle_records",
           "plain_mip_seconds", "strategic_curve", "ROBUSTNESS_RESOLVERS", "RobustnessRow", "robustness_row", "mixed_row",
           "probability_section"]

MAIN_RESOLVERS = ("implicit", "collaborative", "strategic")
#: Resolvers whose runs are slow enough to be sampled with ``--slow-sample``.
SLOW = ("strategic",)


@dataclass(frozen=True, kw_only=True)
class Spec:
    """One campaign of the report: a resolver (and rule set) at one N.

    ``group`` places it in the report (``main``: the three resolvers the claims judge,
    ``variant``, ``large``); ``engine`` is the campaign engine; ``sample`` a sample size
    (``None``: exhaustive, as is any sample at least the size of the space).
    """

    label: str
    resolver: str
    n: int
    group: str = "main"
    rules: RightOfWay | None = None
    engine: str = "simulate"
    sample: int | None = None  # None: exhaustive

    @property
    def slug(self) -> str:
        name = self.label.replace(" ", "-").replace("(", "").replace(")", "").replace(",", "")
        name = re.sub(r"[^A-Za-z0-9_.-]+", "-", name).strip("-.")  # a plug-in's path and ':' (SPEC §12)
        return f"{name}-n{self.n}"


def _rules(**changes) -> RightOfWay:
    return DEFAULT_RULES.with_(**changes)


#: ``(label, resolver, rules)`` of the rule-set variants run beside the main resolvers.
VARIANTS = (
    ("collaborative-greedy (no backtracking)", "collaborative-greedy", None),
    ("collaborative-dynamic (dynamic priority)", "collaborative-dynamic", None),
    ("implicit head-on by last heading", "implicit", _rules(head_on_reference="heading", name="head-on-by-heading")),
    ("implicit two-step look-ahead", "implicit", _rules(lookahead=2, name="lookahead-2")),
)


def _engine_for(resolver: str, rules: RightOfWay | None) -> str:
    # The explicit engine is fast for implicit through its vectorised step, which has no
    # look-ahead (it falls back to the generic explorer there, no faster than simulate).
    if resolver == "implicit" and (rules is None or rules.lookahead == 1):
        return "explicit"
    return "simulate"


def default_specs(
    ns: Sequence[int], *, slow_sample: int | None, variants: bool, large_ns: Sequence[int], large_sample: int | None
) -> list[Spec]:
    """The report's campaigns: main resolvers (simulate engine: figure 7 times the
    resolution itself), variants at the same N, implicit and collaborative at ``large_ns``.

    ``slow_sample`` samples the strategic runs (``None``: exhaustive); ``large_sample``
    the collaborative ones at ``large_ns`` (implicit stays exhaustive: it has a fast engine).
    """
    specs = [Spec(label=r, resolver=r, n=n, sample=slow_sample if r in SLOW else None)
             for n in ns for r in MAIN_RESOLVERS]
    if variants:
        specs += [Spec(label=label, resolver=r, n=n, group="variant", rules=rules, engine=_engine_for(r, rules))
                  for n in ns for label, r, rules in VARIANTS]
    for n in large_ns:
        # Implicit has a fast engine and stays exhaustive; collaborative may be sampled.
        specs += [Spec(label="implicit", resolver="implicit", n=n, group="large", engine="explicit"),
                  Spec(label="collaborative", resolver="collaborative", n=n, group="large", sample=large_sample)]
    return specs


def _indices(space: ConfigurationSpace, sample: int | None, seed: int) -> tuple[Sequence[int], str]:
    """The indices to run (every one, or a seeded sample of ``sample``) and how the report names the set."""
    if sample is None or sample >= len(space):
        return range(len(space)), "exhaustive"
    return space.sample_indices(sample, seed), f"sample of {sample:,} (seed {seed})"


def _trace(out: Path, spec: Spec, lattice: Lattice, result: ConfigResult, resolver, *, fuel: int, min_len: int) -> dict:
    """Write the counterexample trace of ``result`` and its picture; their paths relative to ``out``."""
    from checkers.traces.draw import draw_trace

    path = write_counterexample(traces_folder(out / "traces" / spec.slug), kind=result.violation,
                                configuration=result.configuration, run=result.run, lattice=lattice,
                                resolver=resolver, resolver_name=spec.resolver, fuel=fuel, min_len=min_len)
    png = draw_trace(load_trace(path).document, path.with_suffix(".png"))
    return {"index": result.index, "json": str(path.relative_to(out)), "png": str(Path(png).relative_to(out))}


def run_spec(
    spec: Spec, *, lattice: Lattice, fuel: int, min_len: int, seed: int, out: Path, executor: Executor,
    store: "ResultStore | None", oracle: dict | None, show: bool, fuels: Sequence[int] = (), desc: str | None = None,
) -> RunSummary:
    """Run one campaign; tally outcomes, equity, oracle gaps; write one trace per violation kind.

    ``fuels``: the fuel loads (each ``≤ fuel``) of the P(fuel emergency) curve, read off
    the same results when the resolver ignores the fuel (:mod:`checkers.report.fuel`);
    empty, or a fuel-dependent resolver: no curve (see :func:`strategic_curve`).
    ``desc`` labels the progress bar (default ``N=… label``).
    """
    from checkers.campaigns.oracle import OracleTally

    options = {"rules": spec.rules} if spec.rules is not None else {}
    if spec.resolver == "strategic":
        options["fuel"] = fuel
    resolver = make_resolver(spec.resolver, **options)
    space = ConfigurationSpace(lattice, spec.n, min_len=min_len)
    indices, set_text = _indices(space, spec.sample, seed)
    job = Job.of(lattice=lattice, n=spec.n, min_len=min_len, fuel=fuel, resolver_name=spec.resolver,
                 resolver=resolver, engine=spec.engine)
    tally, equity = Tally(lattice), EquityTally(lattice)
    gaps = OracleTally() if oracle is not None else None
    curve = FuelCurve(tuple(fuels)) if fuels and fuel_independent(resolver) else None
    traces: dict[str, dict] = {}
    for result in run_campaign(job, indices, executor=executor, store=store, show_progress=show,
                               desc=desc or f"N={spec.n} {spec.label}"):
        tally.add(result)
        equity.add(result)
        if curve is not None:
            curve.add(result)
        if gaps is not None and result.index in oracle["records"]:
            gaps.add(result, oracle["records"][result.index])
        kind = result.violation
        if kind is not None and kind not in traces:
            traces[kind] = _trace(out, spec, lattice, result, resolver, fuel=fuel, min_len=min_len)
    summary = None
    if gaps is not None:
        summary = {**gaps.summary(), "set": oracle["set"]}
    return RunSummary(
        label=spec.label, resolver=spec.resolver, n=spec.n, engine=spec.engine, set=set_text,
        configurations=tally.configurations, metrics=tally.metrics(), equity=equity.metrics(),
        rules=None if spec.rules is None else spec.rules.name, oracle=summary, traces=traces, group=spec.group,
        fuel_curve=None if curve is None else curve.as_dict(set_text=set_text, method=f"read off the fuel-{fuel} runs"),
    )


def oracle_records(lattice: Lattice, n: int, *, fuel: int, min_len: int, sample: int | None, seed: int, workers: int,
                   show: bool, desc: str | None = None) -> dict:
    """The MIP oracle of every configuration of N (or of a sample of ``sample``):
    ``{"records": {index: OracleRecord}, "set": text}``, on ``workers`` processes."""
    from checkers.campaigns.oracle import oracle_stream
    from checkers.progress import progress

    space = ConfigurationSpace(lattice, n, min_len=min_len)
    indices, set_text = _indices(space, sample, seed)
    stream = oracle_stream(space, indices, fuel=fuel, workers=workers)
    records = {r.index: r for r in progress(stream, total=len(indices), enabled=show, desc=desc or f"N={n} oracle")}
    return {"records": records, "set": set_text}


def plain_mip_seconds(lattice: Lattice, n: int, *, fuel: int, min_len: int, k: int, seed: int, show: bool = False,
                      desc: str | None = None) -> dict:
    """Mean seconds of the strategic MIP alone (no exact shortcuts) on ``k`` sampled configurations."""
    import time

    from resolvers.strategic import strategic_optimum

    from checkers.progress import progress

    space = ConfigurationSpace(lattice, n, min_len=min_len)
    indices, _ = _indices(space, k, seed)
    total = 0.0
    for i in progress(indices, total=len(indices), enabled=show, desc=desc or f"N={n} plain MIP"):
        start = time.perf_counter()
        strategic_optimum(lattice, space.unrank(i), fuel=fuel, shortcuts=False)
        total += time.perf_counter() - start
    return {"k": len(indices), "seconds_mean": total / len(indices)}




def strategic_curve(lattice: Lattice, n: int, *, fuels: Sequence[int], min_len: int, sample: int | None, seed: int,
                    show: bool, desc: str | None = None) -> dict:
    """The strategic resolver's P(fuel emergency) at each of ``fuels``, over every
    configuration of N or a sample of ``sample`` (:func:`checkers.report.fuel.strategic_fuel_curve`)."""
    from checkers.progress import progress_bar

    space = ConfigurationSpace(lattice, n, min_len=min_len)
    indices, set_text = _indices(space, sample, seed)
    bar = progress_bar(total=len(indices), enabled=show, desc=desc or f"N={n} strategic fuel curve")
    try:
        return strategic_fuel_curve(space, indices, fuels=fuels, set_text=set_text, on_done=bar.update)
    finally:
        bar.close()


def probability_section(out: Path, index: Path, lattice: Lattice, *, ns: Sequence[int], ps, fuel: int, min_len: int,
                        sample: int | None, seed: int, workers: int | None = None, show: bool = False,
                        strategic_sample: int = 200) -> list[dict]:
    """``--p-delay``: the curves of :mod:`checkers.probability.curves` as ``fig_probability.png``,
    ``probability.json`` and a section appended to ``index``.  The plan-following strategic
    resolver runs on the plain Python path (seconds per configuration at N = 3): at most
    ``strategic_sample`` configurations per N."""
    import json

    from checkers.probability.curves import (
        curves_markdown,
        draw_curves,
        p_star_markdown,
        parametric_mean,
        probability_curves,
    )

    common = dict(ps=ps, fuel=fuel, min_len=min_len, seed=seed, workers=workers, progress=show)
    curves, stars = [], []
    for n in ns:
        pair = probability_curves(lattice, resolvers=("implicit", "collaborative"), ns=[n], sample=sample, **common)
        for curve in pair:  # the exact polynomial in p (issue 30): the curve drawn, and p* per risk budget
            mean = parametric_mean(lattice, resolver=curve["resolver"], n=n, fuel=fuel, min_len=min_len,
                                   sample=sample, seed=seed, workers=workers, progress=show)
            curve["p_loss_of_separation_polynomial"] = mean["p_loss_of_separation_polynomial"]
            curve["p_star"] = mean["p_star"]
            stars.append(mean)
        curves += pair
        small = strategic_sample if sample is None else min(sample, strategic_sample)
        curves += probability_curves(lattice, resolvers=("strategic",), ns=[n], sample=small, **common)
    draw_curves(curves, out / "fig_probability.png")
    (out / "probability.json").write_text(json.dumps(curves, indent=1) + "\n")
    lines = ["", "## Random delays: P(loss of separation) and P(fuel emergency) against p", "",
             "Each airborne aircraft is a step late in each step with probability p, independently (SPEC §10); "
             "exact probabilities (check-probability's exact engine), means over the configurations. The "
             f"strategic resolver follows its plan by each aircraft's progress (at most {strategic_sample} "
             "configurations per N: it runs on the plain Python path).", "",
             "![fig_probability.png](fig_probability.png)", "", *curves_markdown(curves), "",
             "The implicit and collaborative curves are drawn from the exact polynomial P_LoS(p) of the same "
             "configurations (check-probability --parametric), not joined between the points; p* is the largest "
             "delay probability with mean P(LoS) at most R on all of [0, p*] (check-probability --target R).", "",
             *p_star_markdown(stars), ""]
    with open(index, "a") as f:
        f.write("\n".join(lines))
    return curves


# -- robustness (SPEC §10) ----------------------------------------------------------------

#: The resolvers of the robustness table.
ROBUSTNESS_RESOLVERS = MAIN_RESOLVERS


@dataclass(frozen=True, kw_only=True)
class RobustnessRow:
    """One resolver at one N under disturbances: how many configurations are not robust.

    ``delay_*`` count configurations with a one-delay witness (SPEC §10: at most one
    delay) of a loss of separation, of a fuel emergency, and of either (not robust);
    ``noncompliant_*`` the same with one non-compliant aircraft, each aircraft in turn.
    ``engine`` names what computed them; ``seconds`` the wall time of the row.
    """

    resolver: str
    n: int
    set: str
    configurations: int
    delay_loss: int
    delay_fuel: int
    delay_not_robust: int
    noncompliant_loss: int
    noncompliant_fuel: int
    noncompliant_not_robust: int
    engine: str
    seconds: float

    def fraction(self, count: int) -> float:
        return count / self.configurations if self.configurations else 0.0

    def as_dict(self) -> dict:
        from dataclasses import asdict

        return {**asdict(self), "p_not_robust_delay": self.fraction(self.delay_not_robust),
                "p_not_robust_noncompliant": self.fraction(self.noncompliant_not_robust)}


#: How the robustness rows are computed (said in the report).
ROBUSTNESS_ENGINE = ("branching explorer (checkers.robustness: every schedule of at most one delay, "
                     "each aircraft non-compliant in turn; tested equal to the reference semantics)")


def robustness_row(lattice: Lattice, resolver_name: str, n: int, *, fuel: int, min_len: int, sample: int | None,
                   seed: int, show: bool = False, desc: str | None = None) -> RobustnessRow:
    """The robustness of ``resolver_name`` at N over every configuration or a seeded sample.

    Each configuration is flown by the resolver's policy under disturbances
    (:meth:`resolvers.base.Resolver.disturbed_policy`: the strategic resolver follows its
    plan by each aircraft's progress, SPEC §10), searched by the branching explorer: its
    canonical one-delay witnesses and one run per non-compliant aircraft.  Complexity: one
    memoised search per configuration (states shared where the resolver allows), plus the
    strategic plan.
    """
    import time

    from models.disturbance import Delays, NonCompliance

    from checkers.progress import progress_bar
    from checkers.robustness.search import robust_results

    options = {"fuel": fuel} if resolver_name == "strategic" else {}
    resolver = make_resolver(resolver_name, **options)
    space = ConfigurationSpace(lattice, n, min_len=min_len)
    indices, set_text = _indices(space, sample, seed)
    counts = dict.fromkeys(("dl", "df", "dn", "nl", "nf", "nn"), 0)
    started = time.perf_counter()
    bar = progress_bar(total=2 * len(indices), enabled=show, desc=desc or f"N={n} {resolver_name} robustness")
    try:
        for r in robust_results(lattice, resolver, (space.unrank(i) for i in indices), Delays(1), fuel=fuel,
                                on_finished=bar.update):
            counts["dl"] += r.loss_of_separation
            counts["df"] += r.fuel_emergency
            counts["dn"] += not r.robust
        for r in robust_results(lattice, resolver, (space.unrank(i) for i in indices), NonCompliance(None),
                                fuel=fuel, on_finished=bar.update):
            counts["nl"] += r.loss_of_separation
            counts["nf"] += r.fuel_emergency
            counts["nn"] += not r.robust
    finally:
        bar.close()
    return RobustnessRow(
        resolver=resolver_name, n=n, set=set_text, configurations=len(indices), delay_loss=counts["dl"],
        delay_fuel=counts["df"], delay_not_robust=counts["dn"], noncompliant_loss=counts["nl"],
        noncompliant_fuel=counts["nf"], noncompliant_not_robust=counts["nn"], engine=ROBUSTNESS_ENGINE,
        seconds=time.perf_counter() - started,
    )


# -- mixed equipage and lost rounds (SPEC §13) ---------------------------------------------
def mixed_row(lattice: Lattice, n: int, *, fuel: int, min_len: int, rules=None) -> dict:
    """The mixed-fleet figures of one N, exhaustively on the compiled kernel
    (:mod:`checkers.explore.kernel.mixed`, pinned to the explorer in the tests).

    ``fails_mixed``: configurations that fail (LoS or fuel emergency) under some non-empty
    proper equipped set; ``by_size[k]``: under some set of ``k`` equipped aircraft
    (``[LoS, FE, either]``); ``lost_round``: everyone equipped, at most one lost round,
    not robust (``[LoS, FE, either]``).  Complexity: ``2^N - 2`` kernel passes plus one
    pass per candidate lost round.
    """
    import time

    from models.disturbance import LostRounds, MixedEquipage
    from resolvers.mixed import MixedResolver, equipage_sets
    from resolvers.rules import DEFAULT_RULES

    from checkers.explore.kernel.mixed import robust_figures

    rules = rules or DEFAULT_RULES
    space = ConfigurationSpace(lattice, n, min_len=min_len)
    started = time.perf_counter()
    f = robust_figures(space, MixedResolver(equipped=[], rules=rules), fuel=fuel,
                       disturbance=MixedEquipage(equipage_sets(n)))
    g = robust_figures(space, MixedResolver(equipped=list(range(n)), rules=rules), fuel=fuel,
                       disturbance=LostRounds(1))
    return {"n": n, "configurations": space.count, "fails_mixed": f.configurations - f.robust,
            "fails_mixed_los": f.loss_of_separation, "fails_mixed_fe": f.fuel_emergency,
            "by_size": {str(k): v for k, v in f.by_size.items()},
            "lost_round": [g.loss_of_separation, g.fuel_emergency, g.configurations - g.robust],
            "seconds": time.perf_counter() - started, "engine": "kernel (checkers.explore.kernel.mixed)"}
