"""``replay-bluesky``: fly a trace (or a configuration) in BlueSky and report its conflicts.

Same inputs and placement options as ``export-scenario``.  Runs BlueSky headless (no GUI,
no network), with conflict detection on and resolution off, and reports the pairs BlueSky
detects in conflict and in loss of separation, with their times and the minimum distance
BlueSky's aircraft reached, next to the closest approach of our straight segments
(:mod:`models.geometry`).  Exit 1 if BlueSky reports a loss of separation, 0 if not.
"""

from __future__ import annotations

import argparse
import json
import sys

from models.errors import OptionError

from checkers.cli.common import EXIT_HOLDS, EXIT_VIOLATION, Parser, emit, entry_point, positive_float
from checkers.cli.export_scenario import add_inputs, load_input

__all__ = ["main", "build_parser", "compare"]

EPILOG = """\
exit status: 0 BlueSky reports no loss of separation, 1 it reports one, 2 usage or input
error (BlueSky not installed: pip install 'aam-verify[bluesky]'; a trace BlueSky cannot
fly; non-positive --spacing; --pz not below --spacing), 130 interrupted.

The first run parses BlueSky's navigation data once (several seconds) into
~/.cache/aam-verify/bluesky ($XDG_CACHE_HOME), BlueSky's working directory.

examples:
  replay-bluesky traces/loss_of_separation-00007961.json
  replay-bluesky --n 3 --index 100 --pz 100 --json
"""


def build_parser() -> Parser:
    p = Parser(prog="replay-bluesky", description=__doc__.split("\n\n")[0].replace("``", "").rstrip(".") + ".",
               epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_inputs(p)
    p.add_argument("--dt", type=positive_float, default=0.5, metavar="S",
                   help="BlueSky's simulation time step in seconds (default 0.5)")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--verbose", action="store_true", help="show BlueSky's own messages on stderr")
    return p


def compare(scenario, replay) -> list[dict]:
    """One row per pair airborne together: our closed-form distance against BlueSky's."""
    from checkers.bluesky.scenario import lattice_distances

    ours = lattice_distances(scenario.lattice, scenario.flights)
    spacing = scenario.placement.spacing
    rows = []
    for pair in sorted(set(ours) | set(replay.pairs)):
        lat = ours.get(pair)
        seen = replay.pairs.get(pair)
        rows.append({
            "aircraft": list(pair),
            "ours_edges": None if lat is None else lat[0],
            "ours_m": None if lat is None else lat[0] * spacing,
            "ours_step": None if lat is None else lat[1],
            **({} if seen is None else seen.as_dict()),
        })
    return rows


def _fmt_span(span) -> str:
    return "-" if not span else f"{span[0]:.1f}-{span[1]:.1f} s"


def _replay(argv: list[str] | None = None) -> int:
    from checkers.bluesky.replay import replay, unavailable

    args = build_parser().parse_args(argv)
    scenario = load_input(args, "replay-bluesky")  # bad input first, then whether BlueSky is here
    why = unavailable()
    if why is not None:
        raise OptionError(why)
    result = replay(scenario.lines(), n=len(scenario.flights), end_time=scenario.end_time, dt=args.dt,
                    reference=scenario.placement.reference, verbose=args.verbose)
    rows = compare(scenario, result)
    doc = scenario.trace.document
    v = doc.get("violation")
    pl = scenario.placement
    report = {
        "source": scenario.source,
        "spacing_m": pl.spacing, "step_seconds": pl.step_seconds, "pz_m": pl.pz, "dt": args.dt,
        "trace_violation": None if v is None else {k: v.get(k) for k in ("kind", "t", "aircraft", "conflict")},
        "bluesky_los_pairs": [list(p) for p in result.los_pairs],
        "bluesky_conflict_pairs": [list(p) for p in result.conflict_pairs],
        "pairs": rows,
        "verdict": "loss_of_separation" if result.los_pairs else "no_loss_of_separation",
    }
    if args.json:
        emit(json.dumps(report))
    else:
        lines = [f"replay-bluesky: {scenario.source}: {len(scenario.flights)} aircraft, spacing {pl.spacing:g} m, "
                 f"step {pl.step_seconds:g} s, protected zone {pl.pz:g} m, BlueSky dt {args.dt:g} s",
                 ("  trace: " + (f"{v['kind']} at t={v['t']} between aircraft {v.get('aircraft')}"
                                 + (f" ({v['conflict']})" if v.get("conflict") else "") if v else "no violation")),
                 f"  {'pair':<7} {'ours (edges)':>12} {'ours (m)':>9} {'BlueSky (m)':>11} {'at':>8}  "
                 f"{'conflict':<15} {'loss of separation':<18}"]
        for r in rows:
            ours = "-" if r["ours_edges"] is None else f"{r['ours_edges']:.4f}"
            ours_m = "-" if r["ours_m"] is None else f"{r['ours_m']:.1f}"
            bs = r.get("min_distance_m")
            bs_t = r.get("min_distance_time_s")
            lines.append(f"  {r['aircraft'][0]}-{r['aircraft'][1]:<5} {ours:>12} {ours_m:>9} "
                         f"{'-' if bs is None else f'{bs:.1f}':>11} {'-' if bs_t is None else f'{bs_t:.1f} s':>8}  "
                         f"{_fmt_span(r.get('conflict_s')):<15} {_fmt_span(r.get('los_s')):<18}")
        lines.append("LOSS OF SEPARATION in BlueSky: " + ", ".join(f"{a}-{b}" for a, b in result.los_pairs)
                     if result.los_pairs else "NO LOSS OF SEPARATION in BlueSky")
        emit("\n".join(lines))
    return EXIT_VIOLATION if result.los_pairs else EXIT_HOLDS


main = entry_point("replay-bluesky", _replay)

if __name__ == "__main__":
    sys.exit(main())
