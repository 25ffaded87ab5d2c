"""How closely BlueSky's flown distances follow our straight segments (docs/margins.md).

For each input (a trace, or ``N:INDEX`` for a configuration of hex:2 under the paper's
rules), flies it in BlueSky with ``replay-bluesky``'s defaults and prints, per pair of
aircraft airborne together with our closed-form closest approach below ``--within``
edges, ours and BlueSky's minimum distance in metres and the difference; then the mean
and largest absolute difference.  BlueSky must be installed (``pip install 'aam-verify[bluesky]'``).

    python3 bench/bench_bluesky.py docs/traces/loss_of_separation-n4-00007961.json 3:0 3:5000 4:100
"""

from __future__ import annotations

import argparse
import statistics

from checkers import replay_bluesky


def _input(source: str) -> dict:
    """``N:INDEX`` as a configuration of hex:2, anything else as a trace file."""
    if ":" in source and not source.endswith(".json"):
        n, index = source.split(":")
        return {"n": int(n), "index": int(index)}
    return {"trace": source}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("inputs", nargs="+", help="trace files or N:INDEX")
    p.add_argument("--within", type=float, default=1.8, help="pairs whose closest approach is below this (edges)")
    p.add_argument("--dt", type=float, default=0.5)
    args = p.parse_args()
    diffs = []
    print(f"{'input':<46} {'pair':<5} {'ours m':>8} {'BlueSky m':>10} {'diff m':>8}  BlueSky LoS")
    for source in args.inputs:
        for row in replay_bluesky(**_input(source), dt=args.dt).pairs:
            if row["ours_edges"] is None or row["ours_edges"] >= args.within or row.get("min_distance_m") is None:
                continue
            d = row["min_distance_m"] - row["ours_m"]
            diffs.append(abs(d))
            los = "yes" if row.get("los_s") else "no"
            print(f"{source:<46} {row['aircraft'][0]}-{row['aircraft'][1]:<3} {row['ours_m']:>8.1f} "
                  f"{row['min_distance_m']:>10.1f} {d:>+8.1f}  {los}")
    if diffs:
        print(f"pairs {len(diffs)}, mean |diff| {statistics.mean(diffs):.1f} m, largest |diff| {max(diffs):.1f} m "
              f"(spacing 1000 m, step 60 s, BlueSky dt {args.dt} s)")


if __name__ == "__main__":
    main()
