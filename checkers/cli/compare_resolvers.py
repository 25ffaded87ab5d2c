"""``compare-resolvers``: the paper's comparison, as a Markdown report with figures."""

from __future__ import annotations

import argparse
import shlex
import sys
from dataclasses import replace
from typing import Sequence

from models.dynamics import LOSS_OF_SEPARATION
from models.errors import OptionError
from models.lattice import parse_lattice
from models.traffic import ConfigurationSpace
from resolvers.strategic import UNKNOWN

from checkers.campaigns.executors import local_cores, make_executor, parse_scheduler_address
from checkers.campaigns.store import ResultStore, check_store_path
from checkers.cli.common import (
    EXIT_HOLDS,
    EXIT_INCONCLUSIVE,
    EXIT_VIOLATION,
    FUEL_HELP,
    Parser,
    check_distinct,
    check_output_dir,
    entry_point,
    fuel_value,
    positive_int,
    sample_size,
)
from checkers.progress import show_progress
from checkers.report.claims import RunSummary, evaluate_claims, render_report
from checkers.report.compare import (
    ROBUSTNESS_RESOLVERS,
    Spec,
    default_specs,
    oracle_records,
    plain_mip_seconds,
    robustness_row,
    run_spec,
    strategic_curve,
)
from checkers.report.fuel import fuel_loads
from checkers.report.holds import HOLD_VARIANTS, holds_row

__all__ = ["main", "build_parser"]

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
    lattice = parse_lattice(args.lattice)
    ns = sorted(set(args.n))
    large = sorted(set(args.large_n))
    spaces = {n: ConfigurationSpace(lattice, n, min_len=args.min_len) for n in ns + large}  # fail early, one line
    fuels = fuel_loads(spaces[ns[0]], fuel=args.fuel) if args.fuel_curve else ()
    if args.mip_sample < 0:
        raise OptionError(f"--mip-sample must be ≥ 0, got {args.mip_sample}")
    p_delay = None
    if args.p_delay is not None:
        from checkers.probability.base import parse_probabilities

        p_delay = parse_probabilities(args.p_delay)
    from resolvers.registry import make_resolver

    # A plug-in is loaded now (a load error is one line before anything is written); the
    # campaigns name it as traces do (a file's path made absolute).
    plugins = [(spec, make_resolver(spec).name) for spec in args.plugin]
    if args.mixed:
        from checkers.explore import kernel

        why = kernel.unavailable()
        if why is not None:
            raise OptionError(f"--mixed runs on the compiled kernel: {why}")
    holds_p = None
    if args.holds:
        from checkers.probability.base import parse_probability

        holds_p = parse_probability(args.holds_p, option="--holds-p")
    # Everything is checked before anything is created: a refused run leaves no report
    # directory and no store behind.
    out = check_output_dir(args.output, option="-o")
    if args.scheduler is not None:
        parse_scheduler_address(args.scheduler)
    check_distinct(outputs={"--store": args.store, "-o": args.output}, inputs={"--lattice": args.lattice})
    show = show_progress(args.progress)
    store = None
    if args.store is not None:
        check_store_path(args.store)
    executor = make_executor(workers=args.workers, scheduler=args.scheduler, total=10**9)
    try:
        if args.store is not None:
            store = ResultStore(args.store)
        out.mkdir(parents=True, exist_ok=True)
    except BaseException:
        executor.close()
        if store is not None:
            store.close()
        raise
    oracle_workers = args.workers or local_cores()
    specs = default_specs(ns, slow_sample=args.slow_sample, variants=args.variants, large_ns=large,
                          large_sample=args.large_sample)
    specs += [Spec(label=label, resolver=name, n=n, group="plugin") for n in ns for label, name in plugins]
    # One numbered bar per step, so a newcomer sees how far the whole report is.
    steps = (len(ns) if args.oracle else 0) + (len(ns) if args.mip_sample > 0 else 0) + len(specs) \
        + (len(ns) if fuels else 0) + (len(ns) * len(ROBUSTNESS_RESOLVERS) if args.robustness else 0) \
        + (len(ns) if args.mixed else 0) + (len(ns) * len(HOLD_VARIANTS) if args.holds else 0)
    step = iter(range(1, steps + 1))

    def label(text: str) -> str:
        return f"[{next(step)}/{steps}] {text}"

    runs: list[RunSummary] = []
    plain_mip: dict = {}
    robustness: list[dict] = []
    mixed: list[dict] = []
    holds_rows: list = []
    try:
        oracles = {}
        if args.oracle:
            for n in ns:
                oracles[n] = oracle_records(lattice, n, fuel=args.fuel, min_len=args.min_len, sample=args.slow_sample,
                                            seed=args.seed, workers=oracle_workers, show=show,
                                            desc=label(f"N={n} MIP oracle"))
        if args.mip_sample > 0:
            for n in ns:
                plain_mip[str(n)] = plain_mip_seconds(lattice, n, fuel=args.fuel, min_len=args.min_len,
                                                      k=args.mip_sample, seed=args.seed, show=show,
                                                      desc=label(f"N={n} plain MIP (timing)"))
        for spec in specs:
            runs.append(run_spec(spec, lattice=lattice, fuel=args.fuel, min_len=args.min_len, seed=args.seed, out=out,
                                 executor=executor, store=store, oracle=oracles.get(spec.n) if spec.group == "main" else None,
                                 show=show, fuels=fuels if spec.group == "main" else (),
                                 desc=label(f"N={spec.n} {spec.label}")))
        if fuels:
            for k, run in enumerate(runs):
                if run.group == "main" and run.fuel_curve is None:  # fuel-dependent: strategic
                    runs[k] = replace(run, fuel_curve=strategic_curve(
                        lattice, run.n, fuels=fuels, min_len=args.min_len, sample=args.fuel_sample, seed=args.seed,
                        show=show, desc=label(f"N={run.n} {run.label} fuel curve")))
        if args.robustness:
            for n in ns:
                for name in ROBUSTNESS_RESOLVERS:
                    robustness.append(robustness_row(
                        lattice, name, n, fuel=args.fuel, min_len=args.min_len, sample=args.robustness_sample,
                        seed=args.seed, show=show, desc=label(f"N={n} {name} robustness")).as_dict())
        if args.mixed:
            from checkers.report.compare import mixed_row

            for n in ns:
                print(label(f"N={n} mixed equipage and one lost round (kernel)"), file=sys.stderr)
                mixed.append(mixed_row(lattice, n, fuel=args.fuel, min_len=args.min_len))
        if args.holds:
            for n in ns:
                for text, name, rules, with_holds in HOLD_VARIANTS:
                    if show:
                        print(label(f"N={n} {text}"), file=sys.stderr)
                    holds_rows.append(holds_row(
                        lattice, text, name, rules, with_holds, n, fuel=args.fuel, min_len=args.min_len,
                        sample=args.holds_sample, seed=args.seed, p=holds_p,
                        p_sample=200 if args.holds_sample is None else min(200, args.holds_sample)))
    finally:
        executor.close()
        if store is not None:
            store.close()
    context = {
        "mixed": mixed,
        "command": _command_line(argv if argv is not None else sys.argv[1:]),
        "plain_mip": plain_mip,
        "notes": list(args.note),
        "robustness": robustness,
        "lattice": lattice.spec, "fuel": args.fuel, "min_len": args.min_len, "n": ns, "large_n": large,
        "note": "Compute times are wall-clock per configuration of the resolution alone (simulate engine), "
                "measured on whatever machine ran the command; only their ratios are meaningful.",
        "variants_note": "Variants and larger N are checked with the same campaign layer; the implicit runs without "
                         "look-ahead use the explicit-state engine (same results as the simulator, faster), so their "
                         "compute times are not comparable and are not reported.",
    }
    index = render_report(out, runs, ns=ns, context=context)
    if p_delay is not None:
        from checkers.report.compare import probability_section

        probability_section(out, index, lattice, ns=ns, ps=p_delay, fuel=args.fuel, min_len=args.min_len,
                            sample=args.p_sample, seed=args.seed, workers=args.workers, show=show)
    if holds_rows:
        import json

        from checkers.report.holds import holds_section

        holds_section(index, holds_rows)
        (out / "holds.json").write_text(json.dumps([r.as_dict() for r in holds_rows], indent=1) + "\n")
    claims = evaluate_claims(runs, ns, plain_mip)
    tested = sum(c.holds is not None for c in claims)  # not tested: reported, never an exit status
    print(f"compare-resolvers: report written to {index}")
    print(f"  claims: {sum(c.holds is True for c in claims)} hold, {sum(c.holds is False for c in claims)} do not hold, "
          f"{len(claims) - tested} not tested (of {len(claims)})")
    for claim in claims:
        mark = {True: "holds", False: "DOES NOT HOLD", None: "not tested"}[claim.holds]
        print(f"  {mark:>13}  {claim.text}")
    undecided = {n: sum(r.optimal_status == UNKNOWN for r in o["records"].values()) for n, o in oracles.items()}
    code, lines = exit_status(runs, undecided=undecided, fuel=args.fuel)
    for line in lines:
        print(line)
    return code


def exit_status(runs: Sequence[RunSummary], *, undecided: dict[int, int], fuel: int) -> tuple[int, list[str]]:
    """The exit status of a comparison and the lines that explain it (none for 0).

    1 if a main resolver lost separation or ran out of fuel (a finding of the simulation,
    whatever the oracle did); else 3 if a solver could not decide — ``undecided[n]`` oracle
    MIPs of N stopped without a proven optimum, or a run beat a proven optimum (the
    oracle's inconsistencies: a bug); else 0.  Claims not tested are reported, not an
    exit status.  :math:`O(\text{runs})`.
    """
    bad = [f"N={r.n} {r.label}" for r in runs if r.group == "main"
           and (r.metrics["outcomes"][LOSS_OF_SEPARATION] or r.metrics["outcomes"]["fuel_emergency"])]
    if bad:
        return EXIT_VIOLATION, [f"  exit {EXIT_VIOLATION}: lost separation or ran out of fuel at fuel {fuel}: {', '.join(bad)}"]
    lines = [f"  exit {EXIT_INCONCLUSIVE}: the MIP oracle did not decide {k:,} configuration(s) of N={n} "
             "(time limit): their optimality gaps are unknown" for n, k in sorted(undecided.items()) if k]
    lines += [f"  exit {EXIT_INCONCLUSIVE}: N={r.n} {r.label} contradicts the oracle: {message}"
              for r in runs if r.oracle for message in r.oracle.get("errors", [])[:10]]
    return (EXIT_INCONCLUSIVE, lines) if lines else (EXIT_HOLDS, [])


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
