"""``prove-safety``: whole-run safety of N aircraft by induction (Z3), or a real counterexample."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from checkers.api import SafetyProof, prove_safety
from checkers.cli.common import Parser, entry_point, int_at_least, nonnegative_int
from checkers.cli.proofs_common import add_where, proof_exit, reachability_lines
from checkers.progress import show_progress
from checkers.vocabulary import UNKNOWN, VIOLATION

__all__ = ["main", "build_parser"]

DESCRIPTION = """\
Prove with Z3 that every run of N aircraft under the implicit rules, from every
configuration, keeps separation, or find a real counterexample. --method chooses how:

kind  k-induction. If the one-step claim (prove-step) holds for every K = 2..N, it is
      inductive: proved, for ever (no fuel bound). Else, on a finite lattice: the first
      --search-configurations configurations in canonical order are flown by the
      simulator, stopping at the first loss, which per-configuration bounded model
      checking (Z3) must confirm; unless every configuration was flown, BMC from every
      configuration at once (--search-depth steps); then induction with histories (no
      state whose step loses separation has a J-step loss-free past, J = 1..--max-depth),
      blocking counterexamples to induction proved unreachable, up to --max-ctis.
pdr   IC3/PDR (Z3's Spacer engine on Horn clauses): an inductive invariant, for ever
      (no fuel bound), re-decided by z3 as three obligations (initiation, consecution,
      safety); a reachable loss is located by flying every configuration. Finite lattices.
bmc   bounded model checking of every configuration to t = --fuel: a complete decision
      within fuel, since every run ends by then (the flight search first finds the first
      loss, if any, confirmed by BMC). Finite lattices; about 30-75 ms per configuration.
auto  (default) kind, then pdr if unknown, then bmc: on a finite lattice it answers
      unknown only when a solver gives up (--timeout). It prints what each step found.

--certificate DIR writes a proof's certificate: .smt2 files, each asserting the negation of
one obligation and ending with (check-sat), each to answer unsat in any SMT solver (cvc5,
z3): for pdr initiation, consecution and safety of the invariant; for bmc the unrolling
from every configuration; for kind the one-step obligations. README.txt (and, for pdr,
invariant.txt) say what they are. Nothing is written for a refutation.

--delays K decides safety under every schedule of at most K delays (SPEC §10; method bmc or
auto): proved, or refuted by the first configuration in canonical order with its
canonical witness schedule (the one check-safety --delays K reports), as a trace.
Rules with lookahead = 2 are refused (the Z3 encoding covers lookahead = 1); no following
(following = "give_way") is encoded.
"""

EPILOG = """\
exit status: 0 proved, 1 a real counterexample (written by --trace-out as a trace from
the configuration that check-trace replays), 2 usage or input error, 3 unknown (a solver
gave up, or kind's counterexample to induction, printed as a state).

examples:
  prove-safety --n 3 --unbounded
  prove-safety --n 3 --lattice hex:2 --certificate cert/   # proved by bmc after kind, pdr (6-20 min)
  prove-safety --n 4 --lattice hex:2 --trace-out loss.json
  prove-safety --n 3 --lattice hex:3     # refuted: configuration 838888 (about 3 min)
  prove-safety --n 2 --delays 1 --trace-out witness.json
"""


def build_parser() -> Parser:
    p = Parser(prog="prove-safety", description=DESCRIPTION, epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--n", type=int_at_least(2), default=3, metavar="N", help="number of aircraft (default 3)")
    add_where(p)
    p.add_argument("--method", default="auto", metavar="M",
                   help="auto (default), kind (k-induction), pdr (IC3/PDR, an invariant) or bmc (to the fuel horizon)")
    p.add_argument("--pdr-timeout", type=float, default=60.0, metavar="S",
                   help="auto: seconds PDR may take before BMC decides (default 60; --method pdr uses --timeout)")
    p.add_argument("--certificate", metavar="DIR",
                   help="write a proof's certificate into DIR: .smt2 obligations, each must answer unsat")
    p.add_argument("--delays", type=nonnegative_int, default=0, metavar="K",
                   help="safety under every schedule of at most K delays (SPEC §10; default 0: none)")
    p.add_argument("--search-depth", type=nonnegative_int, default=4, metavar="D",
                   help="bounded model checking depth for real counterexamples (default 4; 0 skips)")
    p.add_argument("--search-configurations", type=nonnegative_int, default=1_000_000, metavar="M",
                   help="configurations flown in canonical order looking for a real loss (default 1000000; hex:3 at N = 3 needs 838889; 0 skips)")
    p.add_argument("--max-depth", type=int_at_least(1), default=1, metavar="J", help="history depth of the induction (default 1)")
    p.add_argument("--max-ctis", type=int_at_least(0), default=20, metavar="M", help="unreachable CTIs blocked per depth (default 20)")
    p.add_argument("--min-len", type=int_at_least(1), default=4, metavar="L", help="minimum plan length (default 4)")
    p.add_argument("--fuel", type=int_at_least(1), default=20, metavar="F",
                   help="fuel: the horizon of bmc and --delays, and of the runs written (default 20)")
    p.add_argument("--progress", dest="progress", action="store_true", default=None, help="always show progress of the flight search")
    p.add_argument("--no-progress", dest="progress", action="store_false", help="never show progress")
    p.add_argument("--trace-out", metavar="FILE", help="write a real counterexample as an aam-trace/1 trace")
    return p


def _format(report: SafetyProof) -> str:
    r, trace, certificate = report.result, report.trace, report.certificate
    claim = "keeps separation" if not r.delays else f"keeps separation under every schedule of at most {r.delays} delay(s)"
    lines = [f"prove-safety: rules {r.rules.name!r} on {r.geometry}, N = {r.n}: every run from every configuration {claim}"]
    for q in r.queries:
        lines.append(f"  {q.status:<8} {q.name}  ({q.seconds:.2f} s)")
    if r.run is not None:
        lat = r.run.scenario.lattice
        conf = r.run.scenario.configuration
        plans = ", ".join(f"{list(lat.coords[p.origin])}→{list(lat.coords[p.destination])}" for p in conf.plans)
        los = r.run.los
        lines.append(f"  configuration {conf.index} ({plans}) loses separation at t = {los.t} "
                     f"(aircraft {los.aircraft[0]} and {los.aircraft[1]}, {los.kind})")
    if r.cti is not None and report.verdict != VIOLATION:
        lines.append("  counterexample to induction (a state whose step loses separation):")
        lines += [f"      {line}" for line in r.cti.describe()]
        lines += reachability_lines(r.cti_reachability)
    if r.blocked:
        lines.append(f"  {r.blocked} counterexample(s) to induction blocked, each proved unreachable by backward search")
    if r.schedule is not None:
        lines.append(f"  canonical witness: delays {[list(d) for d in r.schedule]} (t, aircraft)")
    for step in r.explanation:
        lines.append(f"  {step}")
    lines.append(f"{r.status} ({r.engine}): {r.method}" + (f" — {r.reason}" if r.reason and report.verdict == UNKNOWN else "")
                 + f" (solver time {r.seconds:.2f} s)")
    if trace:
        lines.append(f"trace written to {trace} (replay: check-trace {trace})")
    if certificate:
        lines.append(f"certificate: {len(certificate)} files in {Path(certificate[0]).parent} "
                     "(each .smt2 must answer unsat)")
    return "\n".join(lines)


def _main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    report = prove_safety(args.n, lattice=args.lattice, unbounded=args.unbounded, rules=args.rules,
                          timeout=args.timeout, search_depth=args.search_depth,
                          search_configurations=args.search_configurations, max_depth=args.max_depth,
                          max_ctis=args.max_ctis, min_len=args.min_len, fuel=args.fuel,
                          progress=show_progress(args.progress, json_output=args.json), trace_out=args.trace_out,
                          smt2=args.smt2, method=args.method, certificate=args.certificate, delays=args.delays,
                          pdr_timeout=args.pdr_timeout)
    print(report.to_json() if args.json else _format(report))
    return proof_exit(report.verdict)


main = entry_point("prove-safety", _main)

if __name__ == "__main__":
    sys.exit(main())
