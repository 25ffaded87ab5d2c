"""``prove-margin``: the continuous margin lattice separation guarantees (proofs/margin.py).

Enumerates every one-step geometry of two aircraft on the triangular lattice (relative
positions within 3 edges, each aircraft flying one of its 6 edges or staying put), keeps
those that keep lattice separation, and computes each one's exact closest approach; a
bound covers the rest.  ``--z3`` re-checks every case with Z3 over the reals.
"""

from __future__ import annotations

import argparse
import sys

from checkers.api import MarginProof, prove_margin
from checkers.cli.common import Parser, emit, entry_point
from checkers.cli.proofs_common import proof_exit

__all__ = ["main", "build_parser"]

EPILOG = """\
exit status: 0 proved (the margin is half an edge), 1 not proved (a bug), 2 usage error.

Consequence: a lattice of spacing s keeps aircraft at least s/2 apart, so choose
s >= 2 x the separation minimum (docs/margins.md).
"""


def build_parser() -> Parser:
    p = Parser(prog="prove-margin", description=__doc__.split("\n\n")[0].replace("``", "").rstrip(".") + ".", epilog=EPILOG,
               formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--z3", action="store_true", help="also check every case with Z3 over the reals (a few seconds)")
    p.add_argument("--json", action="store_true", help="print the proof's figures as JSON")
    return p


def _format(report: MarginProof) -> str:
    doc = report.to_dict()
    lines = [f"prove-margin: {doc['cases_checked']:,} lattice-separated one-step geometries checked exactly"
             + (f", {doc['z3_cases_checked']:,} by Z3" if report.z3 else "")
             + "; relative positions beyond 3 edges bounded (>= 2*sqrt(3) - 2 > 1/2)"]
    for level in doc["levels"]:
        kinds = ", ".join(f"{k} ({v})" for k, v in sorted(level["geometries"].items()))
        lines.append(f"  {level['min_distance']:.4f} edge (squared {level['min_distance_squared']}): {kinds}")
    lines.append(("PROVED" if report.proved else "NOT PROVED")
                 + f": two aircraft that keep lattice separation stay >= {doc['margin']:g} edge apart "
                 "(reached only when following with headings 120 degrees apart)")
    return "\n".join(lines)


def _prove(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    report = prove_margin(z3=args.z3)
    emit(report.to_json() if args.json else _format(report))
    return proof_exit(report.verdict)


main = entry_point("prove-margin", _prove)

if __name__ == "__main__":
    sys.exit(main())
