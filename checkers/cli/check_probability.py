"""``check-probability``: exact P(loss of separation) and P(fuel emergency) under random delays."""

from __future__ import annotations

import json
import math
import sys
import time
from fractions import Fraction

from models.errors import OptionError
from models.lattice import parse_lattice
from models.traffic import ConfigurationSpace
from resolvers.registry import RESOLVERS, make_resolver
from resolvers.rules import load_rules

from checkers.cli.common import (
    EXIT_HOLDS,
    EXIT_INCONCLUSIVE,
    EXIT_INTERRUPTED,
    EXIT_VIOLATION,
    FUEL_HELP,
    AtomicText,
    Parser,
    check_distinct,
    check_output_file,
    emit,
    entry_point,
    fuel_value,
    positive_int,
    runs_value,
)
from checkers.probability.base import (
    BUILTIN,
    ProbabilityRequest,
    engine_named,
    fraction_text,
    parse_probabilities,
    parse_probability,
    run_probabilities,
    wilson_interval,
)
from checkers.progress import show_progress

__all__ = ["main", "build_parser", "summaries"]

DESCRIPTION = """\
The probability that a traffic configuration ends in a loss of separation (LoS) or a fuel
emergency when every airborne aircraft is a step late in each step with probability p,
independently (SPEC §10, "Probabilistic"): per configuration, and the means over the
configurations checked (the scenario figures).

A delayed aircraft stays on its vertex for the step and keeps its heading; the resolvers
decide from the state as in a perfect world.  The run ends at the first LoS, when every
aircraft has landed, or at t = F (a fuel emergency if someone is still airborne).  The
probabilities are computed over the tree of every delay history to depth F, with states
merged on (t, state).

engines (--engine):
  exact     ours (default): backward induction, compiled for the implicit and collaborative
            resolvers (numba), any other resolver through the plain transition function;
            floats, and with --exact the exact rationals too
  storm     the Storm probabilistic model checker (stormpy) on the same DTMC:
            P=? [F "los"] and P=? [F "fuel"] in sound mode (exact arithmetic with --exact)
  simulate  Monte Carlo: --runs seeded runs per configuration, Wilson confidence intervals
"""

EPILOG = """\
--p-delay takes decimals or fractions, read exactly (0.1 is 1/10): 0.05, 1/20, 0,0.05,0.1.

--parametric: P(LoS) and P(FE) as exact polynomials in p, per configuration (--results:
"p_los_polynomial", "p_fe_polynomial", integer coefficients of p^0, p^1, ...) and as scenario
means ("a/b" coefficients in --json).  --target R: the largest p* with mean P(LoS) <= R on
[0, p*], with its Sturm certificate (per configuration in --results, by Bernstein
coefficients).  --at P: value and slope dP/dp at P.  --likeliest P [--trace FILE]: the most
probable LoS history at P (Viterbi), as a trace check-trace replays.  --parametric lost is
refused (it needs SPEC §13, not implemented).

exit status: without --max-p the probabilities are figures, not a verdict: 0.  With
--max-p X: 1 if the scenario's P(LoS) exceeds X at some p (simulate: the interval's lower
bound exceeds X), else 0.  2 usage or input error, 3 an engine could not decide (Storm
gave no answer; simulate: the interval straddles X), 130 interrupted (partial figures).

examples:
  check-probability --n 3 --p-delay 0.05
  check-probability --n 2 --p-delay 1/10 --exact --results n2.jsonl
  check-probability --n 3 --p-delay 0,0.05,0.1,0.2 --resolver collaborative --json
  check-probability --n 3 --p-delay 0.05 --engine storm --sample 100 --seed 1
  check-probability --n 4 --p-delay 0.05 --max-p 0.2 --workers 2
  check-probability --n 2 --parametric --results n2poly.jsonl
  check-probability --n 3 --target 1/1000 --workers 2
  check-probability --n 2 --parametric --at 0.05 --likeliest 0.05 --trace likeliest.json
  check-probability --n 2 --parametric --engine storm --sample 10
"""


def build_parser() -> Parser:
    import argparse

    p = Parser(prog="check-probability", description=DESCRIPTION, epilog=EPILOG,
               formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--n", type=positive_int, required=True, metavar="N", help="number of aircraft")
    p.add_argument("--p-delay", metavar="P[,P2,...]",
                   help="probability that an airborne aircraft is a step late in a step: decimals or fractions "
                   "(required unless --parametric or --target)")
    p.add_argument("--p-lost", metavar="Q[,Q2,...]",
                   help="instead of --p-delay (SPEC §13): each equipped airborne aircraft loses its coordination round "
                   "with probability Q in each step (it then decides, and is treated, as unequipped; nobody is delayed). "
                   "With --resolver collaborative (everyone equipped) or --equipped LIST; engines exact (the reference "
                   "chain), storm and simulate.  Not with --p-delay: SPEC §13 defines no chain of both")
    p.add_argument("--equipped", metavar="LIST",
                   help="a mixed fleet (SPEC §13, check-safety --equipped): the aircraft in LIST (such as 0,2) negotiate, "
                   "the others follow the implicit rules; with --resolver implicit (default) or collaborative")
    p.add_argument("--parametric", nargs="?", const="delay", metavar="PARAM",
                   help="P(LoS) and P(FE) as exact polynomials in the delay probability p (PARAM delay, the "
                   "default; 'lost' needs SPEC §13, not implemented yet): 'p_los_polynomial' in --results, the "
                   "means with rational coefficients in --json; engines exact and storm; not with --p-delay")
    p.add_argument("--target", metavar="R", help="implies --parametric: the largest p* with mean P(LoS)(p) <= R on all "
                   "of [0, p*] (R in (0, 1), decimal or fraction), certified by Sturm sequences, within a relative "
                   "1e-6 and never above the true value; per configuration in --results")
    p.add_argument("--at", metavar="P", help="with --parametric: the mean P(LoS), P(FE) and their derivatives d/dp "
                   "at p = P, exactly (the sensitivity)")
    p.add_argument("--likeliest", metavar="P", help="with --parametric: per configuration the most probable delay "
                   "history ending in a LoS at p = P (a Viterbi pass over the same chain; in --results), and the "
                   "likeliest of all in the summary")
    p.add_argument("--trace", metavar="FILE.json", help="with --likeliest: write the likeliest LoS history of all as "
                   "a trace (check-trace FILE replays it)")
    p.add_argument("--lattice", default="hex:2", metavar="SPEC",
                   help="hex:R, para:WxH or a JSON vertex file (default hex:2, the paper's 19 vertices)")
    p.add_argument("--resolver", default="implicit", metavar="NAME",
                   help=f"conflict resolver: {', '.join(sorted(RESOLVERS))} (default implicit), or a plug-in "
                        "module:Class, path/to/file.py:Class or entry-point name (docs/plugins.md: the exact "
                        "reference engine and simulate run it)")
    p.add_argument("--rules", metavar="FILE", help="right-of-way rules file (TOML or JSON) for the implicit resolver")
    p.add_argument("--fuel", type=fuel_value, default=20, metavar="F", help=FUEL_HELP)
    p.add_argument("--min-len", type=positive_int, default=4, metavar="L",
                   help="minimum flight-plan length in edges (default 4)")
    p.add_argument("--engine", default="exact", metavar="NAME", help=f"{', '.join(BUILTIN)} (default exact; see above)")
    p.add_argument("--exact", action="store_true",
                   help="also the exact rationals (p_loss_of_separation_exact \"num/den\"); engines exact and storm")
    p.add_argument("--max-p", metavar="X", help="a verdict: exit 1 if the scenario's P(LoS) exceeds X (decimal or fraction)")
    p.add_argument("--runs", type=runs_value, metavar="R", help="with --engine simulate: runs per configuration "
                   "and p (default 1000, at most 1,000,000,000)")
    p.add_argument("--confidence", type=float, metavar="C", help="with --engine simulate: the intervals' confidence "
                   "level, in (0, 1) (default 0.95)")
    p.add_argument("--json", action="store_true", help="print only the JSON summary (a list when several p)")
    p.add_argument("--results", metavar="FILE.jsonl", help="write one JSON line per configuration and p")
    p.add_argument("--sample", type=positive_int, metavar="K", help="K configurations drawn without replacement")
    p.add_argument("--seed", type=int, default=None, metavar="S",
                   help="seed of --sample and of --engine simulate's random delays (default 0)")
    p.add_argument("--workers", type=positive_int, metavar="K",
                   help="threads for the exact engine's compiled path (default 1)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="a Dask scheduler: refused by every probability engine for now (with the reason)")
    prog = p.add_mutually_exclusive_group()
    prog.add_argument("--progress", dest="progress", action="store_true", default=None, help="always show progress")
    prog.add_argument("--no-progress", dest="progress", action="store_false", help="never show progress")
    return p


def _resolver(args):
    options = {}
    if args.rules is not None:
        options["rules"] = load_rules(args.rules)
    if args.equipped is not None or args.p_lost is not None:  # SPEC §13: a mixed fleet
        from checkers.api.safety import EQUIPAGE_RESOLVERS, equipped_list
        from checkers.cli.check_safety import equipped_value

        if args.resolver not in EQUIPAGE_RESOLVERS:
            raise OptionError(f"--equipped and --p-lost fly a fleet of implicit and collaborative aircraft (SPEC §13): "
                              f"--resolver implicit or collaborative, not {args.resolver!r}")
        if args.equipped is None and args.resolver != "collaborative":
            raise OptionError("--p-lost loses coordination messages, which only equipped aircraft send: give "
                              "--resolver collaborative or --equipped LIST")
        if args.equipped is None:
            equipped = list(range(args.n))
        else:
            import argparse

            try:
                given = equipped_value(args.equipped)
            except argparse.ArgumentTypeError as exc:
                raise OptionError(f"--equipped {exc}") from None
            if given == "mixed":
                raise OptionError("--equipped mixed is a worst case of check-safety: check-probability takes one "
                                  "equipped set (--equipped LIST)")
            equipped = list(equipped_list(given, args.n))
        return make_resolver("mixed", equipped=equipped, **options)
    if args.resolver == "strategic":  # the planner must know the fuel it plans within
        options["fuel"] = args.fuel
    return make_resolver(args.resolver, **options)


def _engine_options(args) -> dict:
    options = {}
    if args.runs is not None:
        options["runs"] = args.runs
    if args.confidence is not None:
        if not (math.isfinite(args.confidence) and 0 < args.confidence < 1):
            raise OptionError(f"--confidence must be in (0, 1), got {args.confidence}")
        options["confidence"] = args.confidence
    if args.engine == "simulate":
        options["seed"] = 0 if args.seed is None else args.seed
    return options


def _main(argv: list[str] | None = None) -> int:
    started = time.perf_counter()
    args = build_parser().parse_args(argv)
    if args.p_lost is not None:
        if args.p_delay is not None:
            raise OptionError("--p-lost and --p-delay are two disturbances: give one (SPEC §13 defines no chain of "
                              "lost rounds and delays together)")
        if args.parametric is not None:
            raise OptionError("--parametric with --p-lost: the loss probability is not a parameter yet (give --p-lost Q)")
    target, at = _parametric_options(args)
    if args.p_lost is not None:
        ps = parse_probabilities(args.p_lost, option="--p-lost")
    else:
        ps = parse_probabilities(args.p_delay) if args.parametric is None else ()
    max_p = None if args.max_p is None else parse_probability(args.max_p, option="--max-p")
    if args.seed is not None and args.sample is None and args.engine != "simulate":
        raise OptionError("--seed is the seed of --sample (and of --engine simulate): give --sample K too")
    if args.results is not None:
        check_output_file(args.results, option="--results")
        check_distinct(outputs={"--results": args.results}, inputs={"--rules": args.rules, "--lattice": args.lattice})
    if args.workers is not None:  # the bound check-safety's --workers has (threads here, processes there)
        from checkers.campaigns.executors import MAX_LOCAL_WORKERS

        if args.workers > MAX_LOCAL_WORKERS:
            raise OptionError(f"--workers {args.workers}: at most {MAX_LOCAL_WORKERS} local threads")
    if args.trace is not None:
        check_output_file(args.trace, option="--trace")
        check_distinct(outputs={"--trace": args.trace, **({"--results": args.results} if args.results else {})},
                       inputs={"--rules": args.rules, "--lattice": args.lattice})
    if args.scheduler is not None:
        from checkers.campaigns.executors import parse_scheduler_address

        parse_scheduler_address(args.scheduler)
    lattice = parse_lattice(args.lattice)
    space = ConfigurationSpace(lattice, args.n, min_len=args.min_len)
    resolver = _resolver(args)
    seed = 0 if args.seed is None else args.seed
    if args.sample is not None:
        indices = space.sample_indices(args.sample, seed)
        sample_text = f"sample of {len(indices):,} of {len(space):,}, seed {seed}"
    else:
        indices, sample_text = range(len(space)), "exhaustive"
    request = ProbabilityRequest(
        lattice=lattice, space=space, resolver=resolver, resolver_name=args.resolver, fuel=args.fuel,
        min_len=args.min_len, indices=indices, p_delay=ps, exact=args.exact, workers=args.workers,
        scheduler=args.scheduler, progress=show_progress(args.progress, json_output=args.json),
        options=_engine_options(args), parametric=args.parametric, lost=args.p_lost is not None,
    )
    engine = engine_named(args.engine, request)  # refuses before any file is opened
    results_file = AtomicText(args.results, option="--results") if args.results is not None else None
    likeliest: dict = {}
    if args.parametric is not None:
        on_result = _polynomial_writer(results_file, lattice, space, target, request, args.likeliest, likeliest)
    elif results_file is None:
        on_result = None
    else:
        on_result = _writer(results_file, lattice, space, ps, args.exact, "lost" if args.p_lost is not None else "delay")
    try:
        report = run_probabilities(engine, request, on_result=on_result)
    except BaseException:
        if results_file is not None:
            results_file.discard()
        raise
    if results_file is not None:  # what was computed is kept, interrupted or not
        results_file.commit()
    if args.parametric is not None:
        return _parametric_end(args=args, lattice=lattice, space=space, engine=engine, report=report,
                               target=target, at=at, started=started, sample_text=sample_text, total=len(indices),
                               likeliest=likeliest, resolver=resolver)
    docs = summaries(args=args, lattice=lattice, space=space, engine=engine, report=report, max_p=max_p,
                     elapsed=time.perf_counter() - started, total=len(indices))
    if args.json:
        if args.p_lost is not None:  # SPEC §13: the probability is the loss probability q
            docs = [_lost_keys(d, resolver) for d in docs]
        emit(json.dumps(docs[0] if len(docs) == 1 else docs))
    else:
        emit(_format(docs, sample_text, report, lost=args.p_lost is not None))
    if not report.complete:
        print(f"check-probability: interrupted after {report.configurations:,} of {len(indices):,} configurations",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    verdicts = [d.get("verdict") for d in docs]
    if "exceeds" in verdicts:
        return EXIT_VIOLATION
    if report.undecided:
        for index in report.undecided[:5]:
            print(f"check-probability: configuration {index}: {engine.name} could not decide", file=sys.stderr)
        return EXIT_INCONCLUSIVE
    if "undecided" in verdicts:
        return EXIT_INCONCLUSIVE
    return EXIT_HOLDS


def _lost_keys(doc: dict, resolver) -> dict:
    """A ``--p-lost`` summary: ``p_lost`` / ``p_lost_exact`` for the probability, with the fleet."""
    out = {("p_lost" + k[len("p_delay"):] if k.startswith("p_delay") else k): v for k, v in doc.items()}
    out["disturbance"] = {"kind": "lost"}
    out["equipage"] = {"equipped": list(resolver.equipped)}
    return out


def _parametric_options(args) -> tuple[Fraction | None, Fraction | None]:
    """Check --parametric / --target / --at against the rest; ``(target, at)``.  Sets
    ``args.parametric`` to ``"delay"`` when --target implies it."""
    if args.target is not None and args.parametric is None:
        args.parametric = "delay"
    if args.trace is not None and args.likeliest is None:
        raise OptionError("--trace FILE writes the likeliest LoS history of --likeliest P: give --likeliest too")
    if args.parametric is None:
        if args.at is not None or args.likeliest is not None:
            raise OptionError(f"{'--at' if args.at is not None else '--likeliest'} P goes with --parametric: give "
                              "--parametric too")
        if args.p_delay is None and args.p_lost is None:
            raise OptionError("give --p-delay P (the delay probability), or --parametric / --target R for P(LoS) "
                              "as a function of p")
        return None, None
    if args.parametric == "lost":
        raise OptionError("--parametric lost: the lost-round probability q needs SPEC §13 (lost coordination "
                          "messages), which is not implemented yet; --parametric delay is available")
    if args.parametric != "delay":
        raise OptionError(f"--parametric {args.parametric!r}: the parameter is 'delay' (the delay probability p)")
    if args.p_delay is not None:
        raise OptionError("--parametric makes the delay probability p the unknown: it takes no --p-delay "
                          "(one parameter at a time; use --at P for the value and slope at one p)")
    if args.max_p is not None:
        raise OptionError("--max-p is a verdict at given p: with --parametric use --target R (the largest p with "
                          "P(LoS) <= R)")
    if args.exact:
        raise OptionError("--exact with --parametric: the polynomials are exact already")
    target = None
    if args.target is not None:
        target = parse_probability(args.target, option="--target")
        if not 0 < target < 1:
            raise OptionError(f"--target {args.target!r}: the risk budget R must be in (0, 1) (R = 0 allows no "
                              "loss of separation at all; R >= 1 every p)")
    at = None if args.at is None else parse_probability(args.at, option="--at")
    if args.likeliest is not None:
        args.likeliest = parse_probability(args.likeliest, option="--likeliest")
        if not 0 < args.likeliest < 1:
            raise OptionError(f"--likeliest {args.likeliest}: p must be in (0, 1) (at 0 or 1 one history has all "
                              "the probability)")
    return target, at


def _star_fields(star) -> dict:
    """The ``p_star`` fields of a record or summary (strings "a/b")."""
    return {"p_star": None if star.value is None else fraction_text(star.value),
            "p_star_float": None if star.value is None else float(star.value),
            "p_star_upper": None if star.upper is None else fraction_text(star.upper),
            "p_star_exact": star.exact, "p_star_reason": star.reason}


def _polynomial_writer(out: AtomicText | None, lattice, space, target: Fraction | None, request,
                       likeliest_p: Fraction | None, best: dict):
    """``on_result`` of --parametric: one JSON line per configuration (the coefficients as JSON
    integers) if ``out``; with ``likeliest_p`` the Viterbi pass per configuration, the likeliest
    of all kept in ``best``."""
    from checkers.probability.parametric import configuration_chain, likeliest_schedule
    from checkers.probability.polynomial import p_star_fast

    def on_result(r) -> None:
        if r.los_polynomial is None:  # undecided (Storm)
            line = {"index": r.index, "undecided": r.reason}
            if out is not None:
                out.write(json.dumps(line) + "\n")
            return
        line = {"index": r.index, "aircraft": _aircraft(lattice, space.unrank(r.index)),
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


def _likeliest_trace(args, lattice, space, resolver, best: dict) -> str:
    """Write the likeliest LoS history as a trace (``check-trace`` replays it); its path."""
    from models.disturbance import fly
    from models.state import Scenario

    from checkers.traces.format import write_trace
    from checkers.traces.writer import counterexample_document

    configuration = space.unrank(best["index"])
    scenario = Scenario.of(lattice, configuration)
    run = fly(scenario, resolver.disturbed_policy(scenario), fuel=args.fuel, schedule=best["schedule"])
    if run.outcome != "loss_of_separation":  # the chain and the transition function disagree: a bug, never hidden
        raise RuntimeError(f"configuration {best['index']}: the likeliest LoS history ends {run.outcome}")
    doc = counterexample_document(lattice=lattice, configuration=configuration, resolver=resolver,
                                  resolver_name=args.resolver, fuel=args.fuel, min_len=args.min_len, run=run)
    return str(write_trace(args.trace, doc))


def _parametric_end(*, args, lattice, space, engine, report, target, at, started, sample_text, total, likeliest,
                    resolver) -> int:
    """The --parametric summary (--json or text) and the exit status."""
    from checkers.probability.polynomial import derivative, evaluate, p_star, poly_text

    means = report.mean_polynomials()
    doc = {"n": args.n, "parametric": args.parametric, "configurations": report.configurations,
           "engine": engine.name, "lattice": lattice.spec, "vertices": lattice.size, "resolver": args.resolver,
           "fuel": args.fuel, "min_len": args.min_len, "space": len(space),
           "sample": None if args.sample is None else {"k": args.sample, "seed": 0 if args.seed is None else args.seed},
           "decided": report.decided, "undecided": len(report.undecided), "complete": report.complete}
    star = None
    if means is not None:
        los, fe = means
        doc["p_loss_of_separation_polynomial"] = [fraction_text(c) for c in los]
        doc["p_fuel_emergency_polynomial"] = [fraction_text(c) for c in fe]
        doc["degree_los"], doc["degree_fe"] = len(los) - 1, len(fe) - 1
        if at is not None:
            doc["at"] = {"p": fraction_text(at),
                         **{f"{name}{kind}": fraction_text(evaluate(poly, at))
                            for name, poly in (("p_loss_of_separation", los), ("p_fuel_emergency", fe))
                            for kind, poly in (("", poly), ("_derivative", derivative(poly)))}}
        if target is not None and report.complete:
            star = p_star(los, target)
            doc["target"] = fraction_text(target)
            doc.update(_star_fields(star))
            doc["p_star_certificate"] = star.certificate
    if args.likeliest is not None:
        doc["likeliest_los"] = None if not likeliest else {
            "p": fraction_text(args.likeliest), "index": likeliest["index"],
            "schedule": [list(d) for d in likeliest["schedule"]],
            "probability": fraction_text(likeliest["probability"]),
            "trace": _likeliest_trace(args, lattice, space, resolver, likeliest) if args.trace else None}
    doc["elapsed_seconds"] = time.perf_counter() - started
    doc["engine_seconds"] = report.elapsed
    if report.decided and report.states:
        doc["states_mean"] = report.states / report.decided
        doc["states_max"] = report.max_states
    doc.update(report.stats)
    if args.json:
        emit(json.dumps(doc))
    else:
        lines = [f"check-probability --parametric: {args.resolver} resolver on {lattice.spec} ({lattice.size} "
                 f"vertices), N={args.n}, fuel {args.fuel}, minimum plan length {args.min_len}",
                 f"  engine {engine.name}, {report.configurations:,} configurations ({sample_text})"]
        if means is not None:
            lines.append(f"  mean P(LoS)(p) = {poly_text(means[0])}")
            lines.append(f"  mean P(FE)(p)  = {poly_text(means[1])}")
        if "at" in doc:
            a = doc["at"]
            lines.append(f"  at p = {a['p']}: P(LoS) = {float(Fraction(a['p_loss_of_separation'])):.10g}, "
                         f"dP(LoS)/dp = {float(Fraction(a['p_loss_of_separation_derivative'])):.10g}; P(FE) = "
                         f"{float(Fraction(a['p_fuel_emergency'])):.4g}, dP(FE)/dp = "
                         f"{float(Fraction(a['p_fuel_emergency_derivative'])):.4g} (exact in --json)")
        if star is not None:
            lines += _star_lines(star, target)
        if doc.get("likeliest_los"):
            b = doc["likeliest_los"]
            lines.append(f"  likeliest LoS history at p = {b['p']}: configuration {b['index']}, delays "
                         f"{b['schedule']} (t, aircraft), probability {float(Fraction(b['probability'])):.6g}"
                         + (f"; trace {b['trace']}" if b["trace"] else ""))
        elif args.likeliest is not None:
            lines.append(f"  likeliest LoS history at p = {fraction_text(args.likeliest)}: none (no configuration "
                         "can lose separation)")
        lines.append(f"  elapsed              {doc['elapsed_seconds']:.2f} s")
        if not report.complete:
            lines.append(f"INTERRUPTED: the polynomials are over the {report.configurations:,} configurations finished")
        emit("\n".join(lines))
    if not report.complete:
        print(f"check-probability: interrupted after {report.configurations:,} of {total:,} configurations",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    if report.undecided:  # Storm gave no polynomial for some configuration: the means leave it out
        for index in report.undecided[:5]:
            print(f"check-probability: configuration {index}: {engine.name} could not decide", file=sys.stderr)
        return EXIT_INCONCLUSIVE
    return EXIT_HOLDS


def _star_lines(star, target: Fraction) -> list[str]:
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


def _aircraft(lattice, conf) -> list[dict]:
    return [{"origin": list(lattice.coords[p.origin]), "destination": list(lattice.coords[p.destination]),
             "priority": k} for k, p in enumerate(conf.plans)]


def _writer(out: AtomicText, lattice, space, ps, exact: bool, what: str = "delay"):
    """``on_result``: one JSON line per configuration and p (every line has the same shape);
    ``what`` names the probability (``p_delay``, or ``p_lost`` under SPEC §13)."""

    def on_result(r) -> None:
        aircraft = _aircraft(lattice, space.unrank(r.index))
        for i, p in enumerate(ps):
            line = {"index": r.index, "aircraft": aircraft, f"p_{what}": float(p), f"p_{what}_exact": fraction_text(p),
                    "p_loss_of_separation": _num(r.p_los[i]), "p_fuel_emergency": _num(r.p_fe[i])}
            if exact and r.exact_los is not None:
                line["p_loss_of_separation_exact"] = fraction_text(r.exact_los[i])
                line["p_fuel_emergency_exact"] = fraction_text(r.exact_fe[i])
            if r.interval_los is not None:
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


def _num(x: float):
    return None if math.isnan(x) else x


def summaries(*, args, lattice, space, engine, report, max_p: Fraction | None, elapsed: float, total: int) -> list[dict]:
    """One ``--json`` summary per p."""
    out = []
    confidence = float(args.confidence or 0.95)
    for i, p in enumerate(report.p_delay):
        doc = {
            "n": args.n, "p_delay": float(p), "p_delay_exact": fraction_text(p),
            "configurations": report.configurations,
            "p_loss_of_separation": _num(report.mean_los(i)), "p_fuel_emergency": _num(report.mean_fe(i)),
            "engine": engine.name, "lattice": lattice.spec, "vertices": lattice.size, "resolver": args.resolver,
            "fuel": args.fuel, "min_len": args.min_len, "space": len(space),
            "sample": None if args.sample is None else {"k": args.sample, "seed": 0 if args.seed is None else args.seed},
            "decided": report.decided, "undecided": len(report.undecided), "undecided_first": report.undecided[:5],
            "complete": report.complete, "elapsed_seconds": elapsed, "engine_seconds": report.elapsed,
        }
        exact = report.mean_exact(i)
        if exact is not None:
            doc["p_loss_of_separation_exact"] = fraction_text(exact[0])
            doc["p_fuel_emergency_exact"] = fraction_text(exact[1])
        if report.hits_los is not None:
            doc["runs"] = report.runs
            doc["confidence"] = confidence
            doc["interval_loss_of_separation"] = list(wilson_interval(report.hits_los[i], report.runs, confidence))
            doc["interval_fuel_emergency"] = list(wilson_interval(report.hits_fe[i], report.runs, confidence))
        if report.decided and report.states:
            doc["states_mean"] = report.states / report.decided
            doc["branches_mean"] = report.branches / report.decided
            doc["states_max"] = report.max_states
        doc.update(report.stats)
        if max_p is not None:
            doc["max_p"] = float(max_p)
            doc["verdict"] = _verdict(report, i, max_p, total)
        out.append(doc)
    return out


def _verdict(report, i: int, max_p: Fraction, total: int) -> str:
    """``exceeds``, ``within`` or ``undecided`` for the scenario's P(LoS) at the i-th p."""
    if not report.complete:
        # the configurations not reached count 0: a lower bound on the mean over all of them
        return "exceeds" if report.sum_los[i] / max(total, 1) > max_p else "interrupted"
    if report.hits_los is not None:
        lo, hi = wilson_interval(report.hits_los[i], report.runs, float(report_confidence(report)))
        return "exceeds" if lo > max_p else ("within" if hi <= max_p else "undecided")
    if report.exact_los is not None and not report.undecided:
        return "exceeds" if report.exact_los[i] / report.decided > max_p else "within"
    lower = report.sum_los[i] / max(report.configurations, 1)  # undecided ones count 0: a lower bound
    if lower > max_p:
        return "exceeds"
    return "undecided" if report.undecided else "within"


def report_confidence(report) -> float:
    return report.stats.get("confidence", 0.95)


def _format(docs: list[dict], sample_text: str, report, *, lost: bool = False) -> str:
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
            lines.append(f"  {'':<16} exact P(LoS) = {brief(doc['p_loss_of_separation_exact'])}, "
                         f"P(FE) = {brief(doc['p_fuel_emergency_exact'])}")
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


def _fmt(x) -> str:
    return "n/a" if x is None else f"{x:.10g}"


def brief(text: str, width: int = 60) -> str:
    return text if len(text) <= width else f"{text[:width // 2]}…{text[-width // 4:]} ({len(text)} characters)"


main = entry_point("check-probability", _main)

if __name__ == "__main__":
    sys.exit(main())
