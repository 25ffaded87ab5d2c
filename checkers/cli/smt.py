"""``check-safety --engine smt --depth K``: bounded model checking with Z3 (SMT).

Reached from :mod:`checkers.cli.check_safety` through one branch; it reads the same options (lattice,
N, rules, fuel, sample, traces, json) and reports events *within K steps* only: an
``unsat`` is a proof up to depth K, not a proof of safety (docs/proofs.md).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from checkers.progress import progress
from checkers.cli.common import EXIT_HOLDS, EXIT_VIOLATION
from checkers.traces.format import run_to_trace, trace_filename, write_trace
from models.dynamics import LIVELOCK, LOSS_OF_SEPARATION
from models.errors import OptionError
from models.lattice import Lattice
from models.traffic import ConfigurationSpace
from resolvers.rules import load_rules

from proofs.bmc import INVALID_MOVE, Finding, bmc_configurations, bmc_symbolic

__all__ = ["check_safety_smt", "SEARCHES"]

SEARCHES = ("configurations", "symbolic")
KINDS = (LOSS_OF_SEPARATION, LIVELOCK, INVALID_MOVE)


def check_safety_smt(args, lattice: Lattice, space: ConfigurationSpace) -> int:
    """Run the SMT search the parsed ``args`` ask for; print; return the exit status."""
    started = time.perf_counter()
    if args.resolver != "implicit":
        raise OptionError(f"--engine smt encodes the implicit resolver only, not {args.resolver!r}")
    depth = args.depth if args.depth is not None else args.fuel
    search = getattr(args, "smt_search", None) or "configurations"
    rules = load_rules(args.rules)
    if search == "symbolic" and args.sample is not None:
        raise OptionError("--smt-search symbolic searches the whole space; it does not take --sample")
    counts = {kind: 0 for kind in KINDS}
    findings: list[Finding] = []
    solver_seconds = 0.0
    checked = 0
    if search == "symbolic":
        limit = max(args.max_traces, 1)
        result = bmc_symbolic(lattice=lattice, rules=rules, n=args.n, depth=depth, min_len=args.min_len,
                              fuel=args.fuel, max_findings=limit)
        findings = list(result.findings)
        for f in findings:
            counts[f.kind] += 1
        solver_seconds = result.seconds
        checked = len(space)
        sample_text = f"symbolic: all {len(space):,} at once, stops after {limit} finding(s)"
        unknown = [f"depth {k}: {why}" for k, why in result.unknown]
    else:
        if args.sample is not None:
            indices = space.sample_indices(args.sample, args.seed)
            sample_text = f"sample of {len(indices):,} of {len(space):,}, seed {args.seed}"
        else:
            indices, sample_text = range(len(space)), "exhaustive"
        confs = (space.unrank(i) for i in indices)
        show = args.progress if args.progress is not None else sys.stderr.isatty() and not args.json
        stream = bmc_configurations(lattice=lattice, rules=rules, configurations=confs, depth=depth, fuel=args.fuel)
        for conf, finding, seconds in progress(stream, total=len(indices), enabled=show, desc=f"N={args.n} smt"):
            checked += 1
            solver_seconds += seconds
            if finding is not None:
                counts[finding.kind] += 1
                findings.append(finding)
        unknown = []
    written = _write_traces(findings, args, rules)
    summary = {
        "lattice": lattice.spec,
        "n": args.n,
        "resolver": "implicit",
        "rules": rules.name,
        "engine": "smt",
        "search": search,
        "depth": depth,
        "fuel": args.fuel,
        "min_len": args.min_len,
        "configurations": checked,
        "space": len(space),
        "events_within_depth": counts,
        "findings": [
            {"kind": f.kind, "t": f.t, "index": f.configuration.index, "cycle_start": f.cycle_start}
            for f in findings[:1000]
        ],
        "unknown": unknown,
        "solver_seconds": solver_seconds,
        "elapsed_seconds": time.perf_counter() - started,
        "traces": written,
    }
    if args.json:
        print(json.dumps(summary))
    else:
        print(_format(summary, sample_text))
    if any(counts.values()):
        return EXIT_VIOLATION
    return EXIT_HOLDS if not unknown else 3


def _write_traces(findings: list[Finding], args, rules) -> list[str]:
    if args.traces is None:
        return []
    d = Path(args.traces)
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OptionError(f"cannot create --traces directory {args.traces}: {exc.strerror}") from None
    written, per_kind = [], {}
    for f in findings:
        if f.run is None or per_kind.get(f.kind, 0) >= args.max_traces:
            continue
        per_kind[f.kind] = per_kind.get(f.kind, 0) + 1
        trace = run_to_trace(f.run, resolver="implicit", rules=rules.to_dict(), min_len=args.min_len)
        written.append(str(write_trace(d / trace_filename(f.kind, f.configuration.index), trace)))
    return written


def _format(s: dict, sample_text: str) -> str:
    c = s["events_within_depth"]
    lines = [
        f"check-safety: SMT bounded model checking (Z3, {s['search']}) of the implicit resolver, rules "
        f"{s['rules']!r}, on {s['lattice']}, N={s['n']}, depth {s['depth']}, fuel {s['fuel']}",
        f"  configurations            {s['configurations']:>10,}  ({sample_text})",
        f"  loss of separation        {c[LOSS_OF_SEPARATION]:>10,}  (first within {s['depth']} steps)",
        f"  livelock (lasso)          {c[LIVELOCK]:>10,}",
        f"  move off the lattice      {c[INVALID_MOVE]:>10,}",
        f"  solver time               {s['solver_seconds']:>10.2f} s",
        f"  elapsed                   {s['elapsed_seconds']:>10.2f} s",
    ]
    for f in s["findings"][:5]:
        lines.append(f"  found: {f['kind']} at t={f['t']} in configuration {f['index']}")
    if s["traces"]:
        lines.append(f"  traces written            {len(s['traces']):>10}  ({Path(s['traces'][0]).parent})")
    for u in s["unknown"]:
        lines.append(f"  UNKNOWN {u}")
    if any(c.values()):
        lines.append(f"VIOLATION within {s['depth']} steps")
    elif s["unknown"]:
        lines.append("UNKNOWN: the solver could not decide every query")
    else:
        lines.append(f"HOLDS up to depth {s['depth']}: no loss of separation, livelock or invalid move "
                     f"within {s['depth']} steps in any configuration checked (bounded: says nothing beyond)")
    return "\n".join(lines)
