"""The mixed-fleet findings of docs/mixed.md (SPEC §13), reproducible: not a benchmark, a script.

    python3 bench/mixed_figures.py figures [--n 2 3 4 5 6]    # fails under some mix, by size; one lost round
    python3 bench/mixed_figures.py design  [--n 3] [--out FILE.json]   # the default rule space ranked by mixing
    python3 bench/mixed_figures.py curve   [--n 2 3 4] [--sample K] [--out FILE.png]   # P(LoS) against q

``figures``: per N, exhaustively on the compiled kernel, the configurations that fail under
some non-empty proper equipped set (and under some set of k equipped aircraft), and, with
everyone equipped, under some schedule of at most one lost round.  ``design``: every table of
``design-rules``' default space (the implicit rules of the unequipped), ranked by the
configurations that fail under some mix at N, with its undisturbed implicit losses and
inefficiency (tables with the no-following option are skipped: the kernel does not fly them).
"""

from __future__ import annotations

import argparse
import json
import time

from models.lattice import hex_lattice
from models.traffic import ConfigurationSpace
from resolvers.mixed import MixedResolver

from checkers.design.evaluate import evaluate_mixing, refuses_mixing
from checkers.design.space import default_space
from checkers.explore import kernel
from checkers.report.compare import mixed_row


def figures(ns) -> None:
    for n in ns:
        row = mixed_row(hex_lattice(2), n, fuel=20, min_len=4)
        print(json.dumps(row), flush=True)


def design(n: int, out: str | None) -> None:
    lattice = hex_lattice(2)
    space = ConfigurationSpace(lattice, n)
    rows = []
    started = time.perf_counter()
    for cand in default_space().candidates():
        rules = cand.rules
        if refuses_mixing(rules, lattice=lattice, n=n) is not None:  # the no-following tables
            continue
        mixed = evaluate_mixing(rules, lattice=lattice, n=n, fuel=20)  # what design-rules --mixing counts
        fleet = MixedResolver(equipped=[], rules=rules)
        alone = kernel.summarise(space, fleet, fuel=20, workers=1, max_violations=0).tally.metrics()
        rows.append({"label": cand.label, "name": rules.name, "fails_mixed": mixed.fails,
                     "implicit_los": alone["outcomes"]["loss_of_separation"],
                     "implicit_fe": alone["outcomes"]["fuel_emergency"], "inefficiency": alone["inefficiency"]})
    rows.sort(key=lambda r: (r["fails_mixed"], r["implicit_los"] + r["implicit_fe"]))
    for rank, r in enumerate(rows[:10], 1):
        print(f"{rank:>3}. {r['fails_mixed']:>6,} fail mixed; alone {r['implicit_los']:,} LoS, {r['implicit_fe']:,} FE, "
              f"inefficiency {r['inefficiency']:.4f}: {r['label']}")
    paper = next(i for i, r in enumerate(rows, 1) if r["label"] == "paper table")
    print(f"the paper's table: rank {paper} of {len(rows)} ({rows[paper - 1]['fails_mixed']:,}); "
          f"{time.perf_counter() - started:.0f} s")
    if out:
        with open(out, "w", encoding="utf-8") as f:
            json.dump({"n": n, "configurations": space.count, "rows": rows}, f, indent=0)


def curve(ns, sample: int, out: str) -> None:
    """P(LoS) and P(FE) against the loss probability q (SPEC §13), everyone equipped, and at
    N = 2 also one of two equipped: the exact engine, N = 2 exhaustive, larger N a seeded sample."""
    from fractions import Fraction

    from checkers.probability.curves import curves_markdown, draw_curves, probability_curves

    qs = [Fraction(x) for x in ("0", "0.01", "0.05", "0.1", "0.2", "0.3", "0.5", "0.7", "1")]
    curves = []
    for n in ns:
        names = ["collaborative"] + (["mixed:0"] if n == 2 else [])
        curves += probability_curves(hex_lattice(2), resolvers=names, ns=[n], ps=qs, lost=True,
                                     sample=None if n == 2 else sample)
    draw_curves(curves, out, lost=True)
    print("\n".join(curves_markdown(curves)).replace("p = ", "q = "))
    print(f"figure: {out}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    a = sub.add_parser("figures")
    a.add_argument("--n", type=int, nargs="+", default=[2, 3, 4, 5])
    b = sub.add_parser("design")
    b.add_argument("--n", type=int, default=3)
    b.add_argument("--out")
    c = sub.add_parser("curve")
    c.add_argument("--n", type=int, nargs="+", default=[2, 3, 4])
    c.add_argument("--sample", type=int, default=150, help="configurations per N above 2 (seeded; default 150)")
    c.add_argument("--out", default="docs/mixed/p-los-vs-q.png")
    args = ap.parse_args()
    kernel.ensure_compiled()
    if args.what == "figures":
        figures(args.n)
    elif args.what == "curve":
        curve(args.n, args.sample, args.out)
    else:
        design(args.n, args.out)


if __name__ == "__main__":
    main()
