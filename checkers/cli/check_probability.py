"""``check-probability``: exact P(loss of separation) and P(fuel emergency) under random delays."""

from __future__ import annotations

import sys
from typing import Any

from models.errors import OptionError

from checkers.api import ProbabilityReport, check_probability
from checkers.api.probability import engine_names, resolver_names
from checkers.cli.common import (
    EXIT_HOLDS,
    EXIT_INCONCLUSIVE,
    EXIT_INTERRUPTED,
    EXIT_VIOLATION,
    FUEL_HELP,
    Parser,
    emit,
    entry_point,
    fuel_value,
    positive_int,
    runs_value,
    show_progress,
)
from checkers.vocabulary import INTERRUPTED, UNKNOWN, VIOLATION

__all__ = ["main", "build_parser"]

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
                   help=f"conflict resolver: {', '.join(resolver_names())} (default implicit), or a plug-in "
                        "module:Class, path/to/file.py:Class or entry-point name (docs/plugins.md: the exact "
                        "reference engine and simulate run it)")
    p.add_argument("--rules", metavar="FILE", help="right-of-way rules file (TOML or JSON) for the implicit resolver")
    p.add_argument("--fuel", type=fuel_value, default=20, metavar="F", help=FUEL_HELP)
    p.add_argument("--min-len", type=positive_int, default=4, metavar="L",
                   help="minimum flight-plan length in edges (default 4)")
    p.add_argument("--engine", default="exact", metavar="NAME", help=f"{', '.join(engine_names())} (default exact; see above)")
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


def _equipped(text: str | None) -> list[int] | str | None:
    """``--equipped LIST`` as the API takes it (check-safety's reading of the list)."""
    if text is None:
        return None
    import argparse

    from checkers.cli.common import equipped_value

    try:
        return equipped_value(text)
    except argparse.ArgumentTypeError as exc:
        raise OptionError(f"{{equipped}} {exc}") from None


def _options(args: Any) -> dict[str, Any]:
    """The parsed options as :func:`checkers.api.check_probability`'s keywords."""
    return {"n": args.n, "p_delay": args.p_delay, "p_lost": args.p_lost, "equipped": _equipped(args.equipped),
            "parametric": args.parametric, "target": args.target, "at": args.at, "likeliest": args.likeliest,
            "trace": args.trace, "lattice": args.lattice, "resolver": args.resolver, "rules": args.rules,
            "fuel": args.fuel, "min_len": args.min_len, "engine": args.engine, "exact": args.exact,
            "max_p": args.max_p, "runs": args.runs, "confidence": args.confidence, "results": args.results,
            "sample": args.sample, "seed": args.seed, "workers": args.workers, "scheduler": args.scheduler,
            "progress": show_progress(args.progress, json_output=args.json)}


def _main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    report = check_probability(**_options(args))
    emit(report.to_json() if args.json else report.text())
    return _exit_status(report)


def _exit_status(report: ProbabilityReport) -> int:
    """The verdict as an exit status, with why on stderr (interrupted, or the configurations undecided)."""
    if report.verdict == INTERRUPTED:
        print(f"check-probability: interrupted after {report.configurations:,} of {report.total:,} configurations",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    if report.verdict == VIOLATION:
        return EXIT_VIOLATION
    for index in report.undecided[:5]:
        print(f"check-probability: configuration {index}: {report.engine} could not decide", file=sys.stderr)
    return EXIT_INCONCLUSIVE if report.verdict == UNKNOWN else EXIT_HOLDS


main = entry_point("check-probability", _main)

if __name__ == "__main__":
    sys.exit(main())
