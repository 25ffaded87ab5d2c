"""``check-safety --all-priorities``: does the property hold whatever order was agreed?

The aircraft's fixed priorities are "arbitrarily fixed" (SPEC §5): a safe verdict under
the canonical order says nothing about the others.  This report explores every priority
order of every configuration (one shared visited set) and lists which orders fail,
shortest violation first, writing a trace per failing order (``--traces``).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from models.dynamics import simulate
from models.state import Scenario

from checkers.cli.common import EXIT_HOLDS, EXIT_VIOLATION
from checkers.explore.explicit import check_all_priorities
from checkers.explore.explorer import Stats
from checkers.traces.format import run_to_trace, trace_filename, write_trace

__all__ = ["run_all_priorities"]


def run_all_priorities(
    *, args, lattice, configurations, total: int, sample_text: str, resolver, traces_dir: Path | None, started: float
) -> int:
    """Explore, print the report (text or ``--json``), write traces; the exit status."""
    stats = Stats()
    failing_confs = 0
    failing_orders = 0
    shortest = None
    listed: list[dict] = []
    written: list[str] = []
    per_kind: dict[str, int] = {}
    rules_doc = resolver.describe()
    for conf, failures in check_all_priorities(lattice, configurations, resolver, fuel=args.fuel, stats=stats):
        if not failures:
            continue
        failing_confs += 1
        failing_orders += len(failures)
        order, first = failures[0]
        t = first.los.t if first.los is not None else args.fuel
        entry = {
            "index": conf.index,
            "failing_orders": [{"priorities": list(p), "violation": r.violation} for p, r in failures],
            "shortest": {"priorities": list(order), "violation": first.violation, "t": t},
        }
        listed.append(entry)
        if shortest is None or t < shortest["t"]:
            shortest = {"index": conf.index, **entry["shortest"]}
        if traces_dir is not None:
            for prio, result in failures:
                kind = result.violation
                if per_kind.get(kind, 0) >= args.max_traces:
                    continue
                per_kind[kind] = per_kind.get(kind, 0) + 1
                scenario = Scenario.of(lattice, conf, prio)
                run = simulate(scenario, resolver.policy(scenario), fuel=args.fuel)
                doc = run_to_trace(run, resolver=args.resolver, rules=rules_doc, min_len=args.min_len,
                                   options=resolver.options())
                path = write_trace(traces_dir / trace_filename(kind, conf.index, prio), doc)
                written.append(str(path))
    summary = {
        "lattice": lattice.spec,
        "n": args.n,
        "resolver": args.resolver,
        "fuel": args.fuel,
        "all_priorities": True,
        "configurations": total,
        "failing_configurations": failing_confs,
        "failing_orders": failing_orders,
        "shortest": shortest,
        "failures": listed,
        "explorer": stats.as_dict(),
        "traces": written,
        "elapsed_seconds": time.perf_counter() - started,
    }
    if args.json:
        print(json.dumps(summary))
    else:
        print(_format(summary, sample_text))
    return EXIT_VIOLATION if failing_confs else EXIT_HOLDS


def _format(summary: dict, sample_text: str) -> str:
    ex = summary["explorer"]
    lines = [
        f"check-safety --all-priorities: {summary['resolver']} resolver on {summary['lattice']}, "
        f"N={summary['n']}, fuel {summary['fuel']}",
        f"  configurations       {summary['configurations']:>10,}  ({sample_text}), every priority order",
        f"  failing configs      {summary['failing_configurations']:>10,}",
        f"  failing orders       {summary['failing_orders']:>10,}",
        f"  states generated     {ex['states_generated']:>10,}  distinct {ex['distinct_states']:,}",
        f"  states / second      {ex['states_per_second']:>10,.0f}  peak memory {ex['peak_memory_mb']:.0f} MiB",
        f"  elapsed              {summary['elapsed_seconds']:>10.2f} s",
    ]
    for entry in summary["failures"][:10]:
        orders = ", ".join("".join(map(str, o["priorities"])) + f" ({o['violation']})" for o in entry["failing_orders"])
        lines.append(f"  configuration {entry['index']}: fails under {orders}")
    if len(summary["failures"]) > 10:
        lines.append(f"  ... {len(summary['failures']) - 10:,} more (see --json)")
    if summary["shortest"] is not None:
        s = summary["shortest"]
        lines.append(
            f"VIOLATION: shortest counterexample: configuration {s['index']}, priorities "
            f"{''.join(map(str, s['priorities']))}, {s['violation']} at t={s['t']}"
        )
    else:
        lines.append("HOLDS: safe under every priority order of every configuration checked")
    return "\n".join(lines)
