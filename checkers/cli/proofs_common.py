"""What the prove-* commands share: where (lattice or plane), rules, SMT-LIB output."""

from __future__ import annotations

import argparse

from proofs.smtlib import Obligation

from checkers.api import check_proof_outputs, proof_lattice
from checkers.api import write_smt2 as api_write_smt2
from checkers.cli import FLAGS
from checkers.cli.common import EXIT_INCONCLUSIVE

__all__ = ["proof_exit", "add_where", "where", "write_smt2", "reachability_lines"]


def proof_exit(status: str, *, proved: str, refuted: str, proved_holds: bool = True) -> int:
    """The exit status of a proof: 0 ``proved`` (when ``proved_holds``), 1 ``refuted``, 3 anything else.

    ``proved`` / ``refuted`` are :mod:`proofs.verdicts` constants: ``refuted`` is
    ``COUNTEREXAMPLE`` for an obligation over all states, ``REFUTED`` for prove-safety."""
    from checkers.cli.common import EXIT_HOLDS, EXIT_VIOLATION

    if status == proved and proved_holds:
        return EXIT_HOLDS
    return EXIT_VIOLATION if status == refuted else EXIT_INCONCLUSIVE  # unknown, a timeout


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


def where(args):
    """The lattice (``None``: the plane), after every output was checked: none may be an
    input, each must be writable (:func:`checkers.api.check_proof_outputs`)."""
    check_proof_outputs(timeout=args.timeout, trace_out=getattr(args, "trace_out", None),
                        smt2=getattr(args, "smt2", None), rules=args.rules, lattice=args.lattice, spelling=FLAGS)
    return proof_lattice(args.lattice, args.unbounded)


def write_smt2(directory: str | None, obligations: list[Obligation]) -> list[str]:
    return api_write_smt2(directory, obligations, FLAGS)


def reachability_lines(r) -> list[str]:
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
