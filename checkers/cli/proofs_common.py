"""What the prove-* commands share: their common options, the exit status of a verdict, reachability lines."""

from __future__ import annotations

import argparse
from typing import Any

from checkers.cli.common import EXIT_HOLDS, EXIT_INCONCLUSIVE, EXIT_INTERRUPTED, EXIT_VIOLATION
from checkers.vocabulary import HOLDS, INTERRUPTED, VIOLATION

__all__ = ["proof_exit", "add_where", "reachability_lines"]


def proof_exit(verdict: str) -> int:
    """The exit status of a proof's verdict (the report's ``verdict``, :mod:`checkers.vocabulary`):
    0 holds (proved), 1 violation (refuted), 130 interrupted, 3 anything else (unknown, a timeout)."""
    return {HOLDS: EXIT_HOLDS, VIOLATION: EXIT_VIOLATION, INTERRUPTED: EXIT_INTERRUPTED}.get(verdict, EXIT_INCONCLUSIVE)


def add_where(p: argparse.ArgumentParser, *, timeout: float = 600.0, smt2: bool = True) -> None:
    """The options every prove-* command shares: where, which rules, solver time, output."""
    where_ = p.add_mutually_exclusive_group()
    where_.add_argument("--lattice", metavar="SPEC", help="hex:R, para:WxH or a JSON vertex file (default hex:2)")
    where_.add_argument("--unbounded", action="store_true", help="the unbounded plane (integer coordinates, no boundary)")
    p.add_argument("--rules", metavar="FILE", help="right-of-way rules file (TOML or JSON); default the paper's table")
    p.add_argument("--timeout", type=float, default=timeout, metavar="S",
                   help=f"solver time limit per query, seconds (default {timeout:g})")
    if smt2:
        p.add_argument("--smt2", metavar="DIR", help="write every proof obligation as an SMT-LIB 2 file into DIR")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")


def reachability_lines(r: Any) -> list[str]:
    """The lines saying whether a counterexample state is reachable (a ``proofs.reach`` classification)."""
    if r is None:
        return []
    lines = [f"      {r.verdict}: {r.how}"]
    if r.configuration is not None:
        lat = r.lattice
        plans = ", ".join(f"{list(lat.coords[p.origin])}→{list(lat.coords[p.destination])}" for p in r.configuration.plans)
        idx = f"configuration {r.configuration.index} " if r.configuration.index is not None else "configuration "
        lines.append(f"      reached at t = {r.t} by {idx}({plans}) on {lat.spec}; its run: {r.run.outcome}"
                     + (f" at t = {r.run.los.t}" if r.run.los is not None else ""))
    return lines
