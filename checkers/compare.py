"""``compare-resolvers``: the paper's Section 3 comparison, its claims checked, as a report.

Runs implicit, collaborative and strategic on the same configuration sets (through the
campaign layer: local cores, ``--scheduler`` for Dask, ``--store`` to resume), the MIP
oracle for optimality gaps, the rule-set variants and larger N, and the equity
statistics; then :mod:`checkers.report` writes ``index.md``, figures 4-7 and traces.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from models.dynamics import LOSS_OF_SEPARATION
from models.errors import OptionError
from models.lattice import Lattice, parse_lattice
from models.traffic import ConfigurationSpace
from resolvers.registry import make_resolver
from resolvers.rules import DEFAULT_RULES, RightOfWay

from .campaign import ConfigResult, Tally, run_configuration
from .campaigns import Executor, Job, make_executor, run_campaign
from .cliutil import EXIT_HOLDS, EXIT_VIOLATION, Parser, entry_point, positive_int
from .equity import EquityTally
from .report import RunSummary, evaluate_claims, render_report
from .traces import run_to_trace, trace_filename, write_trace

__all__ = ["main", "build_parser", "Spec", "default_specs", "run_spec"]

MAIN_RESOLVERS = ("implicit", "collaborative", "strategic")
#: Resolvers whose runs are slow enough to be sampled with ``--slow-sample``.
SLOW = ("strategic",)


@dataclass(frozen=True)
class Spec:
    """One campaign of the report: a resolver (and rule set) at one N."""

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
        return f"{name}-n{self.n}"


def _rules(**changes) -> RightOfWay:
    return DEFAULT_RULES.with_(**changes)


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
    resolution itself), variants at the same N, implicit and collaborative at larger N."""
    specs = [Spec(r, r, n, sample=slow_sample if r in SLOW else None) for n in ns for r in MAIN_RESOLVERS]
    if variants:
        specs += [Spec(label, r, n, "variant", rules, _engine_for(r, rules)) for n in ns for label, r, rules in VARIANTS]
    for n in large_ns:
        # Implicit has a fast engine and stays exhaustive; collaborative may be sampled.
        specs += [Spec("implicit", "implicit", n, "large", None, "explicit"),
                  Spec("collaborative", "collaborative", n, "large", None, "simulate", large_sample)]
    return specs


def _indices(space: ConfigurationSpace, sample: int | None, seed: int) -> tuple[Sequence[int], str]:
    if sample is None or sample >= len(space):
        return range(len(space)), "exhaustive"
    return space.sample_indices(sample, seed), f"sample of {sample:,} (seed {seed})"


def _trace(out: Path, spec: Spec, lattice: Lattice, result: ConfigResult, resolver, *, fuel: int, min_len: int) -> dict:
    """Write the counterexample trace of ``result`` and its picture; their paths relative to ``out``."""
    from .draw import draw_trace

    run = result.run or run_configuration(lattice, result.configuration, resolver, fuel=fuel).run
    doc = run_to_trace(run, resolver=spec.resolver, rules=resolver.describe(), min_len=min_len,
                       options=resolver.options())
    folder = out / "traces" / spec.slug
    folder.mkdir(parents=True, exist_ok=True)
    path = write_trace(folder / trace_filename(result.violation, result.index), doc)
    png = draw_trace(doc, path.with_suffix(".png"))
    return {"index": result.index, "json": str(path.relative_to(out)), "png": str(Path(png).relative_to(out))}


def run_spec(
    spec: Spec, *, lattice: Lattice, fuel: int, min_len: int, seed: int, out: Path, executor: Executor,
    store, oracle: dict | None, show: bool,
) -> RunSummary:
    """Run one campaign; tally outcomes, equity, oracle gaps; write one trace per violation kind."""
    from .oracle import OracleTally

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
    traces: dict[str, dict] = {}
    for result in run_campaign(job, indices, executor=executor, store=store, show_progress=show,
                               desc=f"N={spec.n} {spec.label}"):
        tally.add(result)
        equity.add(result)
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
    )


def _oracle(lattice: Lattice, n: int, *, fuel: int, min_len: int, sample: int | None, seed: int, workers: int,
            show: bool) -> dict:
    from .cliutil import progress
    from .oracle import oracle_stream

    space = ConfigurationSpace(lattice, n, min_len=min_len)
    indices, set_text = _indices(space, sample, seed)
    stream = oracle_stream(space, indices, fuel=fuel, workers=workers)
    records = {r.index: r for r in progress(stream, total=len(indices), enabled=show, desc=f"N={n} oracle")}
    return {"records": records, "set": set_text}


def _plain_mip(lattice: Lattice, n: int, *, fuel: int, min_len: int, k: int, seed: int) -> dict:
    """Mean seconds of the strategic MIP alone (no exact shortcuts) on ``k`` sampled configurations."""
    import time

    from resolvers.strategic import strategic_optimum

    space = ConfigurationSpace(lattice, n, min_len=min_len)
    indices, _ = _indices(space, k, seed)
    total = 0.0
    for i in indices:
        start = time.perf_counter()
        strategic_optimum(lattice, space.unrank(i), fuel=fuel, shortcuts=False)
        total += time.perf_counter() - start
    return {"k": len(indices), "seconds_mean": total / len(indices)}


DESCRIPTION = """\
Compare the implicit, collaborative and strategic resolvers on the same exhaustive sets
of traffic configurations (the paper's Section 3, Figures 4-7), check the paper's claims
one by one, measure optimality gaps against the MIP oracle, rule-set variants, larger N
and equity, and write a Markdown report with PNG figures and counterexample traces.
"""

EPILOG = """\
exit status: 0 report written and no main resolver lost separation, 1 report written and
some main resolver lost separation or ran out of fuel, 2 usage or input error.

examples:
  compare-resolvers --n 3 4 -o report/
  compare-resolvers --n 3 4 --slow-sample 5000 --store campaign.sqlite -o docs/report
  compare-resolvers --n 3 --no-variants --large-n --scheduler tcp://127.0.0.1:8786 -o report/
"""


def build_parser() -> Parser:
    p = Parser(prog="compare-resolvers", description=DESCRIPTION, epilog=EPILOG,
               formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--n", type=positive_int, nargs="+", default=[3, 4], metavar="N", help="numbers of aircraft (default 3 4)")
    p.add_argument("--lattice", default="hex:2", metavar="SPEC", help="hex:R, para:WxH or a JSON vertex file (default hex:2)")
    p.add_argument("--fuel", type=positive_int, default=20, metavar="F", help="edges an aircraft may fly (default 20)")
    p.add_argument("--min-len", type=positive_int, default=4, metavar="L", help="minimum plan length (default 4)")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="directory of the report (index.md, PNGs, traces)")
    p.add_argument("--slow-sample", type=positive_int, metavar="K",
                   help="strategic runs and the MIP oracle on a sample of K configurations per N (default exhaustive)")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of every sample (default 0)")
    p.add_argument("--no-oracle", dest="oracle", action="store_false", help="skip the optimality gaps")
    p.add_argument("--mip-sample", type=int, default=20, metavar="K",
                   help="time the plain MIP (no shortcuts) on K configurations per N (default 20; 0 skips)")
    p.add_argument("--no-variants", dest="variants", action="store_false", help="skip the rule-set variants")
    p.add_argument("--large-n", type=positive_int, nargs="*", metavar="N", default=None,
                   help="larger N for implicit and collaborative (default 5 6 on hex:2, none elsewhere; empty: none)")
    p.add_argument("--large-sample", type=positive_int, metavar="K", help="collaborative at the larger N on a sample of K (implicit stays exhaustive: it has a fast engine)")
    p.add_argument("--note", action="append", default=[], metavar="TEXT",
                   help="a note for the report's Notes section (repeatable): the machine, the occasion")
    p.add_argument("--workers", type=positive_int, metavar="K", help="local worker processes (default: every local core)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run the campaigns on this Dask scheduler")
    p.add_argument("--store", metavar="FILE", help="SQLite results store; a rerun resumes and recomputes nothing stored")
    prog = p.add_mutually_exclusive_group()
    prog.add_argument("--progress", dest="progress", action="store_true", default=None, help="always show progress")
    prog.add_argument("--no-progress", dest="progress", action="store_false", help="never show progress")
    return p


def _main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    lattice = parse_lattice(args.lattice)
    ns = sorted(set(args.n))
    large = args.large_n if args.large_n is not None else ([5, 6] if lattice.spec == "hex:2" else [])
    for n in ns + list(large):
        ConfigurationSpace(lattice, n, min_len=args.min_len)  # fail early, one line, on an impossible N
    out = Path(args.output)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OptionError(f"cannot create report directory {out}: {exc.strerror}") from None
    show = args.progress if args.progress is not None else sys.stderr.isatty()
    store = None
    if args.store is not None:
        from .store import ResultStore

        store = ResultStore(args.store)
    executor = make_executor(workers=args.workers, scheduler=args.scheduler, total=10**9)
    from .campaigns import local_cores

    oracle_workers = args.workers or local_cores()
    runs: list[RunSummary] = []
    plain_mip: dict = {}
    try:
        oracles = {}
        if args.oracle:
            for n in ns:
                oracles[n] = _oracle(lattice, n, fuel=args.fuel, min_len=args.min_len, sample=args.slow_sample,
                                     seed=args.seed, workers=oracle_workers, show=show)
        plain_mip = {str(n): _plain_mip(lattice, n, fuel=args.fuel, min_len=args.min_len, k=args.mip_sample,
                                        seed=args.seed) for n in ns} if args.mip_sample > 0 else {}
        specs = default_specs(ns, slow_sample=args.slow_sample, variants=args.variants, large_ns=large,
                              large_sample=args.large_sample)
        for spec in specs:
            runs.append(run_spec(spec, lattice=lattice, fuel=args.fuel, min_len=args.min_len, seed=args.seed, out=out,
                                 executor=executor, store=store, oracle=oracles.get(spec.n) if spec.group == "main" else None,
                                 show=show))
    finally:
        executor.close()
        if store is not None:
            store.close()
    context = {
        "command": _command_line(argv if argv is not None else sys.argv[1:]),
        "plain_mip": plain_mip,
        "notes": list(args.note),
        "lattice": lattice.spec, "fuel": args.fuel, "min_len": args.min_len, "n": ns, "large_n": list(large),
        "note": "Compute times are wall-clock per configuration of the resolution alone (simulate engine), "
                "measured on whatever machine ran the command; only their ratios are meaningful.",
        "variants_note": "Variants and larger N are checked with the same campaign layer; the implicit runs without "
                         "look-ahead use the explicit-state engine (same results as the simulator, faster), so their "
                         "compute times are not comparable and are not reported.",
    }
    index = render_report(out, runs, ns=ns, context=context)
    print(f"compare-resolvers: report written to {index}")
    for claim in evaluate_claims(runs, ns, plain_mip):
        mark = {True: "holds", False: "DOES NOT HOLD", None: "not judged"}[claim.holds]
        print(f"  {mark:>13}  {claim.text}")
    bad = any(r.group == "main" and (r.metrics["outcomes"][LOSS_OF_SEPARATION] or r.metrics["outcomes"]["fuel_emergency"])
              for r in runs)
    return EXIT_VIOLATION if bad else EXIT_HOLDS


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
