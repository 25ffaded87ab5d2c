"""``prove-live``: Z3 proves that every two-aircraft run lands both, with a bound on extra distance."""

from __future__ import annotations

import argparse
import sys

from checkers.api import LivenessProof, prove_live
from checkers.cli.common import Parser, entry_point, int_at_least
from checkers.cli.proofs_common import add_where, proof_exit

__all__ = ["main", "build_parser"]

DESCRIPTION = """\
Prove with Z3 that every run of two aircraft lands both (a ranking function: the sum of
distances to destination strictly decreases every step, from every state), hence
flown <= dist + (the other aircraft's distance); on a finite lattice, also the tightest
constant B with flown <= dist + B for each aircraft of every configuration (bounded
model checking, complete because the ranking bounds every run's length).
Safety of two aircraft is prove-step --n 2 (the pairwise theorem).

With --n 3 or more (finite lattices only): every run from every configuration that keeps
separation lands everyone by t = --fuel, by bounded model checking of every configuration
to the fuel horizon (complete: every run ends by then; about 20-80 ms per configuration).
Otherwise the first configuration in canonical order with a fuel emergency is printed, a
lasso (its state repeats: livelock) or a late landing, and --trace-out writes its trace.
--smt2 DIR writes the unrolling, the proof's certificate (it must answer unsat).
"""

EPILOG = """\
exit status: 0 proved, 1 an obligation is refuted (the state or the configuration is
printed), 2 usage or input error, 3 unknown or timeout.

examples:
  prove-live --n 2
  prove-live --n 2 --unbounded
  prove-live --n 3                       # hex:2: every run lands (5-19 min)
"""


def build_parser() -> Parser:
    p = Parser(prog="prove-live", description=DESCRIPTION, epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--n", type=int_at_least(2), default=2, metavar="N",
                   help="number of aircraft (default 2; 3 or more on a finite lattice, by BMC to the fuel horizon)")
    add_where(p)
    p.add_argument("--min-len", type=int_at_least(1), default=4, metavar="L", help="minimum plan length (default 4)")
    p.add_argument("--max-bound", type=int_at_least(0), default=8, metavar="B", help="largest B tried (default 8)")
    p.add_argument("--fuel", type=int_at_least(1), default=20, metavar="F",
                   help="fuel: the horizon of --n 3 or more (default 20)")
    p.add_argument("--trace-out", metavar="FILE", help="--n 3 or more: write a fuel-emergency run as an aam-trace/1 trace")
    return p


def _format(report: LivenessProof) -> str:
    r = report.result
    lines = [f"prove-live: rules {r.rules.name!r} on {r.geometry}"]
    for o in r.obligations:
        lines.append(f"  {o.status:<14} {o.name:<7} {o.claim}  ({o.seconds:.2f} s)")
        if o.counterexample is not None:
            lines += [f"      {line}" for line in o.counterexample.describe()]
    for b, verdict, seconds in r.bound_queries:
        lines.append(f"  {verdict:<14} extra distance > {b} for some aircraft of some configuration  ({seconds:.2f} s)")
    if r.bound_witness is not None:
        run = r.bound_witness
        if run.outcome == "fuel_emergency":
            conf = run.scenario.configuration
            lines.append(f"  configuration {conf.index}: fuel emergency at t = {run.fuel} ("
                         + (f"a lasso: its state at t = {run.end_t} repeats t = {run.cycle_start})" if run.subkind == "livelock"
                            else f"{run.subkind})"))
            return "\n".join(lines + [f"{r.status} (solver time {r.seconds:.2f} s)"])
        lat = run.scenario.lattice
        plans = ", ".join(f"{list(lat.coords[p.origin])}→{list(lat.coords[p.destination])}" for p in run.scenario.configuration.plans)
        lines.append(f"  configuration {run.scenario.configuration.index} ({plans}) attains it: flown {list(run.flown)}")
    if report.proved and r.obligations[0].name == "landing":
        lines.append(f"proved: every run that keeps separation lands everyone within fuel (solver time {r.seconds:.2f} s)")
    elif report.proved:
        lines.append("proved: both aircraft land, flown ≤ dist + the other aircraft's dist"
                     + (f"; tightest constant bound B = {r.bound}" if r.bound is not None else
                        ("; no constant bound proved" if r.geometry != "unbounded plane" else "; a constant bound is not proved on the plane"))
                     + f" (solver time {r.seconds:.2f} s)")
    else:
        lines.append(f"{r.status} (solver time {r.seconds:.2f} s)")
    return "\n".join(lines)


def _main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    report = prove_live(args.n, lattice=args.lattice, unbounded=args.unbounded, rules=args.rules, timeout=args.timeout,
                        smt2=args.smt2, min_len=args.min_len, max_bound=args.max_bound, fuel=args.fuel,
                        trace_out=args.trace_out)
    print(report.to_json() if args.json else _format(report))
    if report.trace and not args.json:
        print(f"trace written to {report.trace} (replay: check-trace {report.trace})")
    # On a lattice the bound is part of the claim: proved without a bound is not "holds" (report.verdict).
    return proof_exit(report.verdict)


main = entry_point("prove-live", _main)

if __name__ == "__main__":
    sys.exit(main())
