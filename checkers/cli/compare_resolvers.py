"""``compare-resolvers``: the paper's comparison, as a Markdown report with figures."""

from __future__ import annotations

import argparse
import shlex
import sys
from typing import Any, Sequence

from checkers.api import compare_resolvers, comparison_status
from checkers.cli.common import (
    EXIT_HOLDS,
    EXIT_INCONCLUSIVE,
    EXIT_VIOLATION,
    FUEL_HELP,
    Parser,
    entry_point,
    fuel_value,
    positive_int,
    sample_size,
)
from checkers.vocabulary import HOLDS, VIOLATION

__all__ = ["main", "build_parser", "exit_status"]

DESCRIPTION = """\
Compare the implicit, collaborative and strategic resolvers on the same exhaustive sets
of traffic configurations (the paper's Section 3, Figures 4-7), check the paper's claims
one by one (holds / does not hold / not tested), measure optimality gaps against the MIP
oracle, P(fuel emergency) against the fuel load, rule-set variants and equity, and write
a Markdown report with PNG figures and counterexample traces.

Cost (hex:2, 2 cores shared with other jobs, load 8-13; an idle machine is faster):
the default N = 3 took 1.5-4 min, --n 3 4 took 12.5-20 min (strategic and the oracle
sampled where a space has more than 15,000 configurations: N = 4).  Opt-in campaigns,
extrapolated from the rates measured in those runs:
  --slow-sample all   strategic and the oracle exhaustive: N = 4 adds 35-60 min
  --large-n 5         implicit (explicit engine) and collaborative at N = 5: 8-15 min
  --large-n 5 6       N = 6 on top: 40-90 min more (--large-sample K samples collaborative)
  --fuel-sample all   strategic's fuel curve exhaustive: 3-5 min at N = 3, 1-2 h at N = 4
  --no-variants       saves 30-80 s at N = 3, 4-6 min at N = 4
  --robustness        the robustness table (SPEC §10: one delay, one non-compliant aircraft, per
                      resolver and N) by the branching explorer, --robustness-sample configurations
                      per row (default 2000): measured ~8 s for the three resolvers at N = 2
                      (exhaustive, 1,050) and ~65 s for 2,000 configurations each at N = 3
  --holds             the holds section (SPEC §11: each hold option against the paper's table, per
                      resolver and N): measured ~80 s at N = 2 (exhaustive), most of it the
                      collaborative --holds rows (no compiled engine: simulator, branching explorer
                      and the Python Markov chain); at N = 3 (exhaustive, P(LoS) on 300) the
                      implicit rows take seconds, collaborative --holds ~17 min
"""

EPILOG = """\
exit status:
  0  report written; no main resolver (implicit, collaborative, strategic) lost separation
     or ran out of fuel at --fuel, and every MIP the oracle solved was decided.  Claims
     that were not tested (e.g. with one N, the claims comparing two numbers of aircraft)
     are reported as "not tested", in the report and in the summary lines
  1  report written; some main resolver lost separation or ran out of fuel at --fuel
  2  usage or input error (nothing written)
  3  report written; no main resolver lost separation or ran out of fuel, but a solver
     could not decide: the MIP oracle stopped without a proven optimum (its time limit)
     for some configuration, or a run contradicted a proven optimum (a bug)
A claim the paper makes that does not hold in our model is a finding of the report, not
a failure of the command: it never changes the exit status; neither does "not tested".

examples:
  compare-resolvers --n 3 -o report/                    # 1.5-4 minutes
  compare-resolvers --n 3 4 -o report/                  # 12.5-20 minutes
  compare-resolvers --n 3 4 --slow-sample all --store campaign.sqlite -o docs/report
  compare-resolvers --n 3 --no-variants --large-n 5 --scheduler tcp://127.0.0.1:8786 -o report/
"""


def build_parser() -> Parser:
    p = Parser(prog="compare-resolvers", description=DESCRIPTION, epilog=EPILOG,
               formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--n", type=positive_int, nargs="+", default=[3], metavar="N",
                   help="numbers of aircraft (default 3; the claims comparing two numbers of aircraft need two, e.g. 3 4)")
    p.add_argument("--lattice", default="hex:2", metavar="SPEC", help="hex:R, para:WxH or a JSON vertex file (default hex:2)")
    p.add_argument("--fuel", type=fuel_value, default=20, metavar="F", help=FUEL_HELP)
    p.add_argument("--min-len", type=positive_int, default=4, metavar="L", help="minimum plan length (default 4)")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="directory of the report (index.md, PNGs, traces)")
    p.add_argument("--slow-sample", type=sample_size, default=15000, metavar="K",
                   help="strategic runs and the MIP oracle on a sample of K configurations where a space has more "
                        "(default 15000: N = 3 exhaustive, N = 4 sampled on hex:2; 'all': exhaustive)")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of every sample (default 0)")
    p.add_argument("--no-oracle", dest="oracle", action="store_false", help="skip the optimality gaps")
    p.add_argument("--mip-sample", type=int, default=5, metavar="K",
                   help="time the plain MIP (no shortcuts, 0.5-1 s each on an idle core) on K configurations per N "
                        "(default 5; 0 skips)")
    p.add_argument("--no-variants", dest="variants", action="store_false",
                   help="skip the rule-set variants (4 extra campaigns per N)")
    p.add_argument("--large-n", type=positive_int, nargs="*", metavar="N", default=[],
                   help="larger N for implicit and collaborative (default none; see the costs above)")
    p.add_argument("--large-sample", type=positive_int, metavar="K",
                   help="collaborative at the larger N on a sample of K (implicit stays exhaustive: it has a fast engine)")
    p.add_argument("--no-fuel-curve", dest="fuel_curve", action="store_false",
                   help="skip P(fuel emergency) against the fuel load (implicit and collaborative cost nothing extra; "
                        "strategic solves its sample again at lower fuel)")
    p.add_argument("--fuel-sample", type=sample_size, default=1000, metavar="K",
                   help="strategic's fuel curve on a sample of K configurations per N (default 1000; 'all': exhaustive)")
    p.add_argument("--p-delay", metavar="P[,P2,...]", default=None,
                   help="also the curves of P(loss of separation) and P(fuel emergency) against the delay probability "
                   "(SPEC §10, exact engine; implicit, collaborative, and plan-following strategic on at most 200 "
                   "configurations per N), e.g. 0,0.01,0.02,0.05,0.1,0.15,0.2; the implicit and collaborative "
                   "curves are drawn from the exact polynomial P_LoS(p), with p* for R = 1e-2, 1e-3, 1e-4 (their "
                   "--parametric pass costs 5-10x one p)")
    p.add_argument("--p-sample", type=sample_size, default=2000, metavar="K",
                   help="with --p-delay: configurations per N for the curves, or all (default 2000; N=3 all: 1-2 min "
                   "per resolver, N=4 all: 30 min and more per resolver)")
    p.add_argument("--robustness", action="store_true",
                   help="add the robustness table: per resolver and N, the fraction of configurations not robust to "
                        "one delay and to one non-compliant aircraft (SPEC §10; see the costs above)")
    p.add_argument("--robustness-sample", type=sample_size, default=2000, metavar="K",
                   help="configurations per robustness row where a space has more (default 2000; 'all': exhaustive)")
    p.add_argument("--plugin", action="append", default=[], metavar="SPEC",
                   help="a resolver plug-in to run beside the built-in ones (repeatable; SPEC §12, docs/plugins.md): "
                        "module:Class, path/to/file.py:Class or an entry-point name of aam_verify.resolvers; "
                        "exhaustive at every --n by the simulator, in the table of variants")
    p.add_argument("--mixed", action="store_true",
                   help="the mixed-fleet table (SPEC §13): per N, the configurations that fail under some mix of "
                   "equipped and unequipped aircraft, by number equipped, and under one lost round (compiled kernel, "
                   "exhaustive: N = 4 in about 5 s)")
    p.add_argument("--holds", action="store_true",
                   help="add the holds section (SPEC §11): implicit with hold = never (the paper's table), fallback "
                        "and give_way, collaborative with and without --holds, per N: LoS, fuel emergencies "
                        "(livelocks), inefficiency, configurations not robust to one delay, and the exact mean "
                        "P(LoS) at --holds-p (see the costs above)")
    p.add_argument("--holds-sample", type=sample_size, default=2000, metavar="K",
                   help="configurations per holds row where a space has more (default 2000; 'all': exhaustive); "
                        "P(LoS) on at most 200 of them")
    p.add_argument("--holds-p", metavar="P", default="0.05",
                   help="the delay probability of the holds section's P(LoS) column (default 0.05)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object instead of the summary lines: the claims and their verdicts, the "
                        "campaigns' counts, the exit status's reasons, the report's files (the to_dict() of "
                        "checkers.compare_resolvers)")
    p.add_argument("--note", action="append", default=[], metavar="TEXT",
                   help="a note for the report's Notes section (repeatable): the machine, the occasion")
    p.add_argument("--workers", type=positive_int, metavar="K", help="local worker processes (default: every local core)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run the campaigns on this Dask scheduler")
    p.add_argument("--store", metavar="FILE", help="SQLite results store; a rerun resumes and recomputes nothing stored")
    prog = p.add_mutually_exclusive_group()
    prog.add_argument("--progress", dest="progress", action="store_true", default=None,
                      help="always show progress (default: when stderr is a terminal)")
    prog.add_argument("--no-progress", dest="progress", action="store_false", help="never show progress")
    return p


def _main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    report = compare_resolvers(
        n=args.n, output=args.output, lattice=args.lattice, fuel=args.fuel, min_len=args.min_len,
        slow_sample=args.slow_sample, seed=args.seed, oracle=args.oracle, mip_sample=args.mip_sample,
        variants=args.variants, large_n=args.large_n, large_sample=args.large_sample, fuel_curve=args.fuel_curve,
        fuel_sample=args.fuel_sample, p_delay=args.p_delay, p_sample=args.p_sample, robustness=args.robustness,
        robustness_sample=args.robustness_sample, plugin=args.plugin, mixed=args.mixed, holds=args.holds,
        holds_sample=args.holds_sample, holds_p=args.holds_p, note=args.note, workers=args.workers,
        scheduler=args.scheduler, store=args.store, progress=args.progress,
        command=_command_line(argv if argv is not None else sys.argv[1:]))
    code = _EXIT.get(report.verdict, EXIT_INCONCLUSIVE)
    if args.json:
        print(report.to_json())
        return code
    print(report.text())
    for reason in report.reasons:
        print(f"  exit {code}: {reason}")
    return code


#: The exit status of each verdict of :func:`checkers.compare_resolvers`.
_EXIT = {HOLDS: EXIT_HOLDS, VIOLATION: EXIT_VIOLATION}


def exit_status(runs: Sequence[Any], *, undecided: dict[int, int], fuel: int) -> tuple[int, list[str]]:
    """The exit status of a comparison and the lines that explain it (none for 0): the verdict of
    :func:`checkers.api.comparison_status` as an exit status, its reasons as the command prints them."""
    verdict, reasons = comparison_status(runs, undecided=undecided, fuel=fuel)
    code = _EXIT.get(verdict, EXIT_INCONCLUSIVE)
    return code, [f"  exit {code}: {reason}" for reason in reasons]


def _command_line(argv: Sequence[str]) -> str:
    """The command as typed, less its ``--note`` texts (they are printed under Notes)."""
    kept, skip = [], False
    for a in argv:
        if skip:
            skip = False
        elif a == "--note":
            skip = True
        elif not a.startswith("--note="):
            kept.append(a)
    return " ".join(["compare-resolvers", *map(shlex.quote, kept)])


main = entry_point("compare-resolvers", _main)

if __name__ == "__main__":
    sys.exit(main())
