"""Configurations checked under a disturbance: undisturbed results plus robustness, as a stream.

:func:`robust_stream` is what the ``explicit`` engine runs for a request with a
``disturbance`` (SPEC §10; :mod:`checkers.engines._robust` makes the engine's
report of it).  Per configuration it computes the undisturbed result (the explicit-state
explorer of :mod:`checkers.explore.scenarios`, so the ``outcomes`` tally is the one
``check-safety`` always gives) and the :class:`~models.disturbance.RobustResult` (the
vectorised search where the resolver has a batch decision, else the plain one), and
yields them as one :class:`~checkers.results.ConfigResult` (``robust`` set).
Configurations are taken in chunks so that memory does not grow with the space.  Also
here: the ``--results`` keys (:func:`robust_record`) and the readable lines of the figures.
"""

from __future__ import annotations

import time
from dataclasses import replace
from itertools import islice

from models.disturbance import RobustResult
from models.dynamics import FUEL_EMERGENCY, LOSS_OF_SEPARATION

from checkers.results import RobustTally  # noqa: F401  (re-exported: it was defined here)
from checkers.robustness.search import RobustSearch

__all__ = ["RobustTally", "robust_stream", "CHUNK", "robust_record", "robust_lines", "robust_headline", "robust_interrupted",
           "disturbance_words"]

#: Configurations per chunk (one undisturbed exploration, then their searches).
CHUNK = 20_000
def robust_record(robust: RobustResult | None) -> dict:
    """The keys a ``--results`` record adds under a disturbance: ``"witness"`` (delays or lost
    rounds: the canonical schedules ``[[t, i], ...]`` or null per kind), ``"noncompliant"``
    (one outcome per aircraft, null for one not tried) or ``"by_set"`` (mixed equipage: one
    outcome per equipped set, in the order of ``robustness.by_set``); nothing without one."""
    if robust is None:
        return {}
    if robust.by_set is not None:  # mixed equipage (SPEC §13): the outcome per equipped set
        return {"by_set": list(robust.by_set)}
    if robust.witnesses is not None:
        w = robust.witnesses
        return {"witness": {LOSS_OF_SEPARATION: _pairs(w.loss_of_separation), FUEL_EMERGENCY: _pairs(w.fuel_emergency)}}
    return {"noncompliant": list(robust.noncompliant)}


def _pairs(schedule) -> list | None:
    return None if schedule is None else [list(d) for d in schedule]


class _Searches:
    """The searches of one run: the vectorised one when the resolver has a batch decision."""

    def __init__(self, lattice, resolver, disturbance, *, fuel: int, n: int) -> None:
        from checkers.robustness.vector import VectorSearch, vector_batch

        batch = vector_batch(lattice, resolver, n, getattr(disturbance, "budget", 1), fuel)
        self.disturbance = disturbance
        self.plain = RobustSearch(lattice, resolver, fuel=fuel)
        self.vector = None if batch is None else VectorSearch(lattice, batch, fuel=fuel, n=n)

    def results(self, chunk: list) -> list[RobustResult]:
        start = time.perf_counter()
        if self.vector is not None:
            out = self.vector.results(chunk, self.disturbance)
        else:
            out = []
            for conf in chunk:
                out.append(self.plain.result(conf, self.disturbance))
                self.plain.bound_memory()
        self.plain.stats.seconds += time.perf_counter() - start
        return out

    def stats(self, configurations: int) -> dict:
        figures = self.plain.stats.as_dict()
        if self.vector is not None:
            figures.update(self.vector.stats, configurations=configurations)
        figures["path"] = "vectorised" if self.vector is not None else "generic"
        return figures


def robust_stream(lattice, resolver, configurations, disturbance, *, fuel: int, n: int, explorer=None,
                  searches: _Searches | None = None):
    """One :class:`~checkers.results.ConfigResult` per configuration, in order: the
    undisturbed result (the explicit-state explorer) with ``robust`` set, chunk by chunk
    (:data:`CHUNK` configurations: memory does not grow with the space)."""
    from checkers.explore.scenarios import explicit_engine

    searches = searches or _Searches(lattice, resolver, disturbance, fuel=fuel, n=n)
    confs = iter(configurations)
    while chunk := list(islice(confs, CHUNK)):
        undisturbed = explicit_engine(lattice=lattice, configurations=chunk, resolver=resolver, fuel=fuel,
                                      stats=explorer)
        for result, robust in zip(undisturbed, searches.results(chunk)):
            yield replace(result, robust=robust)


def _set_text(equipped: list[int]) -> str:
    return "{" + ", ".join(map(str, equipped)) + "}"


def disturbance_words(d: dict) -> str:
    """A disturbance (``stats["disturbance"]``) of SPEC §13 in words, for summaries."""
    if d["kind"] == "lost":
        return f"at most {d['budget']} lost round{'s' if d['budget'] > 1 else ''}"
    return "every mixed equipage (each non-empty proper equipped set)"


def _what(d: dict) -> str:
    """What the verdict line says the configurations are (not) robust to."""
    if d["kind"] == "delay":
        return f"{d['budget']} delay{'s' if d['budget'] > 1 else ''}"
    if d["kind"] == "lost":
        return f"{d['budget']} lost round{'s' if d['budget'] > 1 else ''}"
    if d["kind"] == "equipage":
        return "mixed equipage"
    return "one non-compliant aircraft" + ("" if d["aircraft"] == "any" else f" ({d['aircraft']})")


def robust_lines(stats: dict) -> list[str]:
    """The readable summary's lines for the figures of :func:`run_robust`."""
    d, r = stats["disturbance"], stats["robustness"]
    n = r["configurations"]

    def pct(k: int) -> str:
        return f"{100 * k / n:8.3f} %" if n else ""

    if d["kind"] == "delay":
        head = f"  under at most {d['budget']} delay{'s' if d['budget'] > 1 else ''} (worst case, SPEC §10):"
    elif d["kind"] in ("lost", "equipage"):
        head = f"  {disturbance_words(d)} (worst case, SPEC §13):"
    else:
        who = "each aircraft in turn" if d["aircraft"] == "any" else f"aircraft {d['aircraft']}"
        head = f"  with one non-compliant aircraft ({who}, SPEC §10):"
    lines = [head,
             f"    robust             {r['robust']:>10,}  {pct(r['robust'])}",
             f"    loss of separation {r[LOSS_OF_SEPARATION]:>10,}  {pct(r[LOSS_OF_SEPARATION])}",
             f"    fuel emergency     {r[FUEL_EMERGENCY]:>10,}  {pct(r[FUEL_EMERGENCY])}"]
    for i, x in enumerate(r.get("by_aircraft") or ()):
        if x is not None:
            lines.append(f"    aircraft {i} non-compliant: {x[LOSS_OF_SEPARATION]:,} loss of separation, "
                         f"{x[FUEL_EMERGENCY]:,} fuel emergency")
    for x in r.get("by_set") or ():
        lines.append(f"    equipped {_set_text(x['equipped'])}: {x[LOSS_OF_SEPARATION]:,} loss of separation, "
                     f"{x[FUEL_EMERGENCY]:,} fuel emergency")
    s = stats.get("robust_search")
    if s and d["kind"] != "equipage":  # mixed equipage flies one run per set: no branching search
        work = (f"{s['children']:,} children, {s['continuation_states']:,} continuation states"
                if s.get("path") == "vectorised" else f"{s['steps']:,} steps, {s['decisions']:,} decisions")
        lines.append(f"    search             {s['nodes']:>10,}  nodes, {work}, {s['search_seconds']:.2f} s "
                     f"({s.get('path', 'generic')} path)")
    return lines


def robust_interrupted(stats: dict, total: int) -> str:
    """The last line of an interrupted run under a disturbance: what each pass covered.

    The undisturbed pass (the table above it) and the robustness search run one after the
    other, so an interrupt leaves them at different counts: the line says both, and how
    many of the configurations searched are not robust, never "no violation" while the
    table shows losses (a configuration that fails undisturbed is not robust, its witness
    the empty schedule, once the search reaches it).
    """
    d, r = stats["disturbance"], stats["robustness"]
    what = _what(d)
    outcomes = stats.get("outcomes") or {}
    undisturbed = stats.get("configurations", 0)
    failed = outcomes.get(LOSS_OF_SEPARATION, 0) + outcomes.get(FUEL_EMERGENCY, 0)
    bad = r["configurations"] - r["robust"]
    return (f"INTERRUPTED: robustness to {what} checked for {r['configurations']:,} of {total:,} configurations "
            f"({bad:,} not robust); the undisturbed pass covered {undisturbed:,} ({failed:,} with a loss of "
            "separation or a fuel emergency); no verdict")


def robust_headline(stats: dict, first: int | None) -> str:
    """The verdict line under a disturbance."""
    d, r = stats["disturbance"], stats["robustness"]
    what = _what(d)
    bad = r["configurations"] - r["robust"]
    if bad:
        return (f"VIOLATION: {bad:,} of {r['configurations']:,} configurations are not robust to {what} "
                f"({r[LOSS_OF_SEPARATION]:,} loss of separation, {r[FUEL_EMERGENCY]:,} fuel emergency); "
                f"first at configuration {first}")
    return f"HOLDS: every configuration checked is robust to {what}"
