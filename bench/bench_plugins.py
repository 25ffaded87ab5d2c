"""A plug-in resolver's cost per configuration, against the built-in implicit rules (docs/plugins.md).

Flies the example plug-in (``examples/plugins/aam_hover``: give way by hovering) on every
configuration of N aircraft on hex:2 (default N = 4: 122,415 configurations) with the
explicit-state engine, and the paper's implicit rules with ``--engine explicit`` on the same
space, and prints the wall time per configuration of each.  For the plug-in it also splits the
time into the plug-in's own ``decide`` (timed around each call) and the toolkit's share (view,
checks, memo, dynamics, exploration), and counts the distinct views asked and re-asked.  The
collaborative resolver on the same engine (the generic explorer path, Python decisions) is
printed for scale.

    python3 bench/bench_plugins.py            # N = 4, exhaustive (about a minute or two)
    python3 bench/bench_plugins.py --n 3
    python3 bench/bench_plugins.py --sample 20000
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from resolvers.plugin import load_plugin, wrap_plugin

from checkers import check_safety

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "plugins" / "aam_hover" / "__init__.py"


class _Timed:
    """A plug-in with a clock around its ``decide`` (``spent``: the seconds it took)."""

    def __init__(self, plugin) -> None:
        self.plugin = plugin
        self.spent = 0.0

    def decide(self, view):
        start = time.perf_counter()
        try:
            return self.plugin.decide(view)
        finally:
            self.spent += time.perf_counter() - start


def _timed_plugin(spec: str):
    """The plug-in ``spec`` names, clocked, as the resolver the API wraps it in (public names
    only: load_plugin's instance, wrap_plugin)."""
    timed = _Timed(load_plugin(spec).plugin)
    return wrap_plugin(timed), timed


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--n", type=int, default=4)
    p.add_argument("--sample", type=int, default=None, help="a seeded sample of K configurations (default: all)")
    p.add_argument("--plugin", default=f"{EXAMPLE}:GiveWayByHovering", help="the plug-in (default: the example)")
    args = p.parse_args()
    common = dict(n=args.n, engine="explicit", sample=args.sample, seed=0 if args.sample else None)

    resolver, timed = _timed_plugin(args.plugin)
    start = time.perf_counter()
    plug = check_safety(resolver=resolver, **common)
    plug_s = time.perf_counter() - start
    count = plug.configurations

    states = plug.to_dict()["explorer"]["states_generated"]

    start = time.perf_counter()
    implicit = check_safety(resolver="implicit", **common)
    implicit_s = time.perf_counter() - start
    path = implicit.to_dict().get("explorer", {}).get("path", "?")

    # A built-in resolver that decides in Python on the same generic explorer path, for scale.
    start = time.perf_counter()
    check_safety(resolver="collaborative", **common)
    collaborative_s = time.perf_counter() - start

    us = 1e6 / count
    print(f"N = {args.n} on hex:2, {count:,} configurations ({'sample' if args.sample else 'exhaustive'}), "
          "engine explicit, fuel 20")
    print(f"  plug-in  {plug_s:8.2f} s  {plug_s * us:8.1f} µs / configuration   "
          f"outcomes {plug.outcomes['safe']:,} safe, {plug.outcomes['loss_of_separation']:,} LoS, "
          f"{plug.outcomes['fuel_emergency']:,} fuel emergency")
    print(f"    of which decide  {timed.spent:8.2f} s  {timed.spent * us:8.1f} µs / configuration; toolkit "
          f"{(plug_s - timed.spent) * us:8.1f} µs / configuration")
    print(f"    decide called {resolver.asked:,} times: {resolver.asked - resolver.rechecked:,} distinct views, "
          f"{resolver.rechecked:,} asked twice (1 in 8); {states:,} states flown: toolkit "
          f"{1e6 * (plug_s - timed.spent) / states:.1f} µs / state")
    print(f"  implicit {implicit_s:8.2f} s  {implicit_s * us:8.1f} µs / configuration   ({path} path)   "
          f"outcomes {implicit.outcomes['safe']:,} safe, {implicit.outcomes['loss_of_separation']:,} LoS")
    print(f"  collaborative {collaborative_s:8.2f} s  {collaborative_s * us:8.1f} µs / configuration   "
          "(generic path: a built-in resolver deciding in Python)")
    print(f"  ratio plug-in / implicit: {plug_s / implicit_s:.1f}x; plug-in / collaborative: "
          f"{plug_s / collaborative_s:.2f}x")


if __name__ == "__main__":
    main()
