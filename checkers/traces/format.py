"""Counterexample traces, format ``aam-trace/1`` (SPEC §9): build, write, read, replay.

A trace holds everything needed to replay a run: the lattice (spec and vertices), the
resolver and its rule table, fuel, the configuration with priorities, every time step's
position and heading per aircraft (``null`` once landed; an aircraft is shown at its
destination at its landing time) and the violation.  Replaying means simulating the
configuration again with the executable resolver and requiring every step and the
violation to be identical.

A run that starts from a state other than the initial one (a property test's drawn
state, a solver's state) carries an optional ``"start"`` key,
``{"positions": [[q, r] | null, ...], "headings": [h | null, ...]}``; replay then
starts there instead of at the origins.  Traces without it are unchanged.

A trace may carry an optional ``"decisions"`` key (written with ``run_to_trace(...,
decisions=True)``): one entry per step ``t → t+1`` of the run,
``{"t": t, "round": {...} | null, "aircraft": [record | null, ...]}``, each airborne
aircraft's record saying why it made its move (the resolver's decision record: for the
implicit rules the nominal direction, the conflicts seen with their angle and the
table's action, the first-order move, each re-choice or fallback tried and what blocked
it, the final ``move``; for the collaborative round the claims, concessions and fallback
in ``round``; for the strategic plan its status and each aircraft's path).  Replay
recomputes the records and requires them identical (see :mod:`checkers.traces.explain`).

A *witness* trace of SPEC §10 (``check-safety --delays K`` or ``--noncompliant``) carries
``"disturbance"``: ``{"kind": "delay", "schedule": [[t, i], ...]}`` (aircraft ``i`` is a
step late in the step ``t → t+1``; sorted, distinct) or ``{"kind": "noncompliant",
"aircraft": i}`` (aircraft ``i`` flies its nominal moves whatever was decided), or under
SPEC §13 ``{"kind": "lost", "schedule": [[t, i], ...]}`` (equipped aircraft ``i`` lost its
coordination round of the step ``t → t+1``).  A mixed fleet's trace (resolver ``mixed``)
carries ``"equipage": {"equipped": [i, ...]}``, the set of its ``resolver_options``.  Replay
then flies it with :func:`models.disturbance.fly` (strict: every delay must name an
aircraft airborne at its time, before the run ended), so a tampered schedule does not
replay.  Under a disturbance there is no livelock/late split (SPEC §10): a fuel
emergency's violation has ``"t": F`` and the aircraft still airborne, nothing more.  A
decision record of a disturbed step is what the resolver *decided*; the steps hold what
was *flown* (a delayed aircraft stays put, a non-compliant one flies its nominal move).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from models import jsontext
from models.disturbance import DisturbedRun, fly
from models.dynamics import FUEL_EMERGENCY, LIVELOCK, LOSS_OF_SEPARATION, Run, simulate
from models.errors import AAMError, TraceError
from models.lattice import MAX_VERTICES, Lattice, parse_lattice
from models.state import HOLD, Scenario, State, initial_state
from models.traffic import Configuration, FlightPlan

from checkers.atomic import write_text
from checkers.limits import MAX_FUEL

__all__ = ["FORMAT", "run_to_trace", "write_trace", "load_trace", "Trace", "replay", "rerun", "trace_filename",
           "trace_resolver", "first_difference", "disturbance_json", "witness_filename"]

FORMAT = "aam-trace/1"


def _xy(lattice: Lattice, v: int | None) -> list[int] | None:
    return None if v is None else list(lattice.coords[v])


def los_json(lattice: Lattice, los) -> dict:
    """The loss-of-separation record shared by traces and ``--results`` lines."""
    out: dict[str, Any] = {"t": los.t, "aircraft": list(los.aircraft), "kind": los.kind}
    if los.kind == "vertex":
        out["vertex"] = _xy(lattice, los.vertex)
    elif los.kind == "distance":  # the min-distance rule: how close, along which two segments
        out["distance"] = los.distance
        out["segments"] = [[_xy(lattice, a), _xy(lattice, b)] for a, b in los.segments]
    else:
        out["edge"] = [_xy(lattice, los.edge[0]), _xy(lattice, los.edge[1])]
    return out


def violation_json(run: Run | DisturbedRun) -> dict | None:
    """The ``violation`` object of a trace for ``run`` (None for a safe run)."""
    lat = run.scenario.lattice
    if run.outcome == LOSS_OF_SEPARATION:
        v = los_json(lat, run.los)
        v["conflict"] = v.pop("kind")
        v = {"kind": LOSS_OF_SEPARATION, **v}
        v["all"] = [los_json(lat, x) for x in run.losses]
        return v
    if run.outcome == FUEL_EMERGENCY and isinstance(run, DisturbedRun):  # no livelock/late split (SPEC §10)
        return {"kind": FUEL_EMERGENCY, "t": run.fuel, "aircraft": list(run.states[run.end_t].airborne)}
    if run.outcome == FUEL_EMERGENCY:
        if run.subkind == LIVELOCK:
            return {
                "kind": LIVELOCK,
                "t": run.end_t,
                "cycle_start": run.cycle_start,
                "aircraft": list(run.states[run.end_t].airborne),
            }
        state = run.states[min(run.fuel, run.end_t)]
        return {
            "kind": FUEL_EMERGENCY,
            "subkind": run.subkind,
            "t": run.fuel,
            "aircraft": list(state.airborne),
            "continuation_end": run.end_t,
        }
    return None


def disturbance_json(run: DisturbedRun) -> dict:
    """The ``"disturbance"`` key of a witness trace: its delay schedule, its non-compliant
    aircraft, or its lost rounds (SPEC §13, ``{"kind": "lost", "schedule": [[t, i], ...]}``)."""
    if run.coordinated:
        return {"kind": "lost", "schedule": [list(d) for d in run.lost]}
    if run.noncompliant is not None:
        return {"kind": "noncompliant", "aircraft": run.noncompliant}
    return {"kind": "delay", "schedule": [list(d) for d in run.schedule]}


def run_to_trace(
    run: Run | DisturbedRun,
    *,
    resolver: str,
    rules: dict | None,
    min_len: int | None = None,
    options: dict | None = None,
    decisions: Any = False,
    start: bool = False,
) -> dict:
    """The ``aam-trace/1`` document of a run (with ``"start"`` if it did not start at t = 0).

    ``start=True`` writes ``"start"`` whatever the state: a proof's counterexample is a
    state the solver chose, which may happen to be the t = 0 state of its plans, and its
    trace names it either way (the document's shape must not depend on the solver's model).
    A :class:`~models.disturbance.DisturbedRun` (a witness of SPEC §10) adds ``"disturbance"``.

    ``decisions``: ``True`` adds the ``"decisions"`` key, recorded by the resolver built
    from ``resolver``, ``rules`` and ``options`` (the one ``check-trace`` replays with);
    a :class:`~resolvers.base.Resolver` instance records with that resolver instead
    (for resolvers outside the registry).  Recording re-runs the resolver once per step.
    """
    sc = run.scenario
    lat = sc.lattice
    first = run.states[0]
    extra = {} if first == initial_state(sc) and not start else {
        "start": {"positions": [_xy(lat, v) for v in first.positions], "headings": list(first.headings)}
    }
    return {
        "format": FORMAT,
        "lattice": lat.spec,
        "vertices": [list(c) for c in lat.coords],
        "resolver": resolver,
        "rules": rules,
        "fuel": run.fuel,
        "min_len": min_len,
        "index": sc.configuration.index,
        "outcome": run.outcome,
        "subkind": getattr(run, "subkind", None),
        "aircraft": [
            {"id": k, "origin": _xy(lat, p.origin), "destination": _xy(lat, p.destination), "priority": sc.priorities[k]}
            for k, p in enumerate(sc.configuration.plans)
        ],
        "steps": [
            {"t": t, "positions": [_xy(lat, v) for v in pos], "headings": list(heads)}
            for t, (pos, heads) in enumerate(zip(run.arrivals, run.arrival_headings))
        ],
        "violation": violation_json(run),
        **({"separation": {"min_distance": rule}} if (rule := getattr(run, "min_distance_rule", None)) is not None
           else {}),
        **({"resolver_options": options} if options else {}),
        **extra,
        **({"disturbance": disturbance_json(run)} if isinstance(run, DisturbedRun) else {}),
        **({"equipage": {"equipped": list(options["equipped"])}} if resolver == "mixed" and options else {}),
        **({"decisions": _decisions(run, decisions, resolver, rules, options)} if decisions else {}),
    }


def _decisions(run: Run | DisturbedRun, decisions: Any, name: str, rules: dict | None, options: dict | None) -> list[dict]:
    from resolvers.base import Resolver

    from checkers.traces.decisions import run_decisions

    resolver = decisions if isinstance(decisions, Resolver) else _make_resolver(name, rules, options or {})
    return run_decisions(run, resolver)


def trace_filename(kind: str, index: int | None, priorities: tuple[int, ...] | None = None) -> str:
    name = f"{kind}-{index:08d}" if index is not None else kind
    if priorities is not None and list(priorities) != sorted(priorities):
        name += "-p" + "".join(map(str, priorities))
    return name + ".json"


def witness_filename(kind: str, index: int | None, disturbance: dict) -> str:
    """``KIND-INDEX-delay.json``, ``KIND-INDEX-ncI.json``, ``KIND-INDEX-lost.json`` or (a mixed
    fleet's run, ``{"kind": "equipage", "equipped": [...]}``) ``KIND-INDEX-eq0_2.json``."""
    tag = (disturbance["kind"] if disturbance["kind"] in ("delay", "lost") else
           "eq" + "_".join(map(str, disturbance["equipped"])) if disturbance["kind"] == "equipage"
           else f"nc{disturbance['aircraft']}")
    return trace_filename(kind, index)[: -len(".json")] + f"-{tag}.json"


def write_trace(path: str | Path, trace: dict) -> Path:
    """Write ``trace`` to ``path`` whole or not at all (:func:`checkers.atomic.write_text`:
    a temporary file renamed into place; ``/dev/stdout`` or a FIFO written in place)."""
    return write_text(path, json.dumps(trace, indent=1) + "\n")


@dataclass(frozen=True)
class Trace:
    """A parsed trace: the document plus the objects needed to replay it."""

    document: dict
    lattice: Lattice
    scenario: Scenario
    fuel: int
    start: State | None = None
    #: The delay schedule of a witness trace (sorted ``(t, i)`` pairs), else ``None``.
    schedule: tuple[tuple[int, int], ...] | None = None
    #: The non-compliant aircraft of a witness trace, else ``None``.
    noncompliant: int | None = None
    #: The lost rounds of a witness trace of SPEC §13 (sorted ``(t, i)`` pairs), else ``None``.
    lost: tuple[tuple[int, int], ...] | None = None

    @property
    def disturbed(self) -> bool:
        return self.schedule is not None or self.noncompliant is not None or self.lost is not None


def _need(doc: dict, key: str, kind: type | tuple[type, ...], source: str):
    if key not in doc:
        raise TraceError(f"{source}: missing key {key!r}")
    val = doc[key]
    if not isinstance(val, kind) or isinstance(val, bool):
        raise TraceError(f"{source}: key {key!r} has the wrong type ({type(val).__name__})")
    return val


#: Violation kinds a trace may carry (``invalid_move``: checkers.testing.properties, proofs.bmc).
VIOLATION_KINDS = (LOSS_OF_SEPARATION, LIVELOCK, FUEL_EMERGENCY, "invalid_move")
#: A trace file larger than this is refused unread (``/dev/zero`` would never end).
MAX_TRACE_BYTES = 64 * 1024 * 1024


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _type(v: Any) -> str:
    return "null" if v is None else type(v).__name__


def _optional(doc: dict, key: str, kind: type | tuple[type, ...], source: str) -> None:
    """``doc[key]`` is absent, null or of ``kind`` (never a bool standing for an int)."""
    val = doc.get(key)
    if val is not None and (not isinstance(val, kind) or isinstance(val, bool)):
        raise TraceError(f"{source}: key {key!r} has the wrong type ({_type(val)})")


def _count(doc: dict, key: str, source: str, *, minimum: int, optional: bool = False) -> None:
    """``doc[key]`` is an integer ``≥ minimum`` (or absent/null when ``optional``)."""
    val = doc.get(key)
    if val is None and optional:
        return
    if not _is_int(val) or val < minimum:
        raise TraceError(f"{source}: {key!r} must be an integer ≥ {minimum}, got {val!r}")


def _coord(v: Any) -> bool:
    return isinstance(v, list) and len(v) == 2 and _is_int(v[0]) and _is_int(v[1])


def _check_steps(steps: list, n: int, lattice: Lattice, source: str) -> None:
    """Every step ``{"t": k, "positions": [...n], "headings": [...n]}``: ``t`` its own index,
    a position a lattice vertex or null, a heading a direction 0..5 or null."""
    if not steps:
        raise TraceError(f"{source}: 'steps' is empty")
    for k, s in enumerate(steps):
        if not isinstance(s, dict) or not isinstance(s.get("positions"), list) or not isinstance(s.get("headings"), list):
            raise TraceError(f"{source}: every step needs 'positions' and 'headings' lists")
        if not _is_int(s.get("t")) or s["t"] != k:
            raise TraceError(f"{source}: step {k}: 't' must be {k}, got {s.get('t')!r}")
        pos, heads = s["positions"], s["headings"]
        if len(pos) != n or len(heads) != n:
            raise TraceError(f"{source}: step {k}: {len(pos)} positions and {len(heads)} headings for {n} aircraft")
        for a, (p, h) in enumerate(zip(pos, heads)):
            if p is not None and not (_coord(p) and lattice.has(*p)):
                raise TraceError(f"{source}: step {k}, aircraft {a}: position {p!r} is not a vertex of {lattice.spec}")
            if h is not None and not (_is_int(h) and 0 <= h < 6):
                raise TraceError(f"{source}: step {k}, aircraft {a}: heading {h!r} is not a direction 0..5")


def _check_violation(v: Any, n: int, source: str) -> None:
    """The fields a reader (check-trace, show-trace) relies on, per kind."""
    if v is None:
        return
    where = f"{source}: violation"
    if not isinstance(v, dict):
        raise TraceError(f"{where} must be an object or null, got {_type(v)}")
    if v.get("kind") not in VIOLATION_KINDS:
        raise TraceError(f"{where}: kind {v.get('kind')!r} is not one of {', '.join(VIOLATION_KINDS)}")
    _count(v, "t", where, minimum=0)
    aircraft = v.get("aircraft", [] if v["kind"] == "invalid_move" else None)
    if not isinstance(aircraft, list) or not all(_is_int(a) and 0 <= a < n for a in aircraft):
        raise TraceError(f"{where}: 'aircraft' must list aircraft numbers 0..{n - 1}, got {aircraft!r}")
    kind = v["kind"]
    if kind == LOSS_OF_SEPARATION:
        if len(aircraft) != 2:
            raise TraceError(f"{where}: a loss of separation involves 2 aircraft, got {aircraft!r}")
        if v.get("conflict") == "vertex":
            if not _coord(v.get("vertex")):
                raise TraceError(f"{where}: 'vertex' must be [q, r], got {v.get('vertex')!r}")
        elif v.get("conflict") == "edge":
            edge = v.get("edge")
            if not (isinstance(edge, list) and len(edge) == 2 and all(map(_coord, edge))):
                raise TraceError(f"{where}: 'edge' must be [[q, r], [q, r]], got {edge!r}")
        elif v.get("conflict") == "distance":
            segments, dist = v.get("segments"), v.get("distance")
            if not (isinstance(segments, list) and len(segments) == 2
                    and all(isinstance(s, list) and len(s) == 2 and all(map(_coord, s)) for s in segments)):
                raise TraceError(f"{where}: 'segments' must be [[[q, r], [q, r]], [[q, r], [q, r]]], got {segments!r}")
            if isinstance(dist, bool) or not isinstance(dist, (int, float)) or not dist >= 0:
                raise TraceError(f"{where}: 'distance' must be a number ≥ 0, got {dist!r}")
        else:
            raise TraceError(f"{where}: 'conflict' must be 'vertex', 'edge' or 'distance', got {v.get('conflict')!r}")
        _optional(v, "all", list, where)
    elif kind == LIVELOCK:
        _count(v, "cycle_start", where, minimum=0)
    elif kind == FUEL_EMERGENCY:
        _optional(v, "subkind", str, where)
        _count(v, "continuation_end", where, minimum=0, optional=True)
    else:
        _optional(v, "problem", str, where)
        _optional(v, "moves", list, where)


def separation_rule(doc: dict, source: str = "trace") -> float | None:
    """The trace's min-distance rule (``"separation": {"min_distance": D}``), or ``None``."""
    sep = doc.get("separation")
    if sep is None:
        return None
    if set(sep) - {"min_distance"}:
        raise TraceError(f"{source}: 'separation' knows only 'min_distance', not {sorted(set(sep) - {'min_distance'})}")
    value = sep.get("min_distance")
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value <= 1:
        raise TraceError(f"{source}: separation.min_distance must be a number in (0, 1], got {value!r}")
    return float(value)


def parse_trace(doc: Any, *, source: str = "trace") -> Trace:
    """Validate a trace document; :class:`TraceError` names the first problem.

    Every key a reader uses is checked for type and range (a priority ``"high"``, a
    heading 7, a position off the lattice, a step whose ``t`` is not its index), so
    ``check-trace`` and ``show-trace`` fail with one line instead of a traceback.
    Keys this module does not know are left to their readers.
    """
    if not isinstance(doc, dict):
        raise TraceError(f"{source}: a trace must be a JSON object")
    _no_huge_integers(doc, source)
    if doc.get("format") != FORMAT:
        raise TraceError(f"{source}: format is {doc.get('format')!r}, expected {FORMAT!r}")
    spec = _need(doc, "lattice", str, source)
    try:
        if "vertices" in doc:
            vertices = doc["vertices"]
            if not isinstance(vertices, list) or not all(map(_coord, vertices)):
                raise TraceError(f"{source}: 'vertices' must be a list of [q, r] integer pairs")
            if len(vertices) > MAX_VERTICES:
                raise TraceError(f"{source}: {len(vertices):,} vertices, more than {MAX_VERTICES:,}")
            lattice = Lattice(spec, tuple(tuple(v) for v in vertices))
        else:
            lattice = parse_lattice(spec)
    except TraceError:
        raise
    except AAMError as exc:
        raise TraceError(f"{source}: bad lattice: {exc}") from None
    fuel = _need(doc, "fuel", int, source)
    if not 1 <= fuel <= MAX_FUEL:
        raise TraceError(f"{source}: fuel must be in 1..{MAX_FUEL:,} (docs/hardening.md)")
    _count(doc, "min_len", source, minimum=1, optional=True)
    _count(doc, "index", source, minimum=0, optional=True)
    for key in ("outcome", "subkind"):
        _optional(doc, key, str, source)
    for key in ("rules", "resolver_options", "property", "separation"):
        _optional(doc, key, dict, source)
    separation_rule(doc, source)
    aircraft = _need(doc, "aircraft", list, source)
    if not aircraft:
        raise TraceError(f"{source}: no aircraft")
    plans, prios = [], []
    for k, a in enumerate(aircraft):
        if not isinstance(a, dict):
            raise TraceError(f"{source}: aircraft {k} is not an object")
        if not _is_int(a.get("id")) or a["id"] != k:
            raise TraceError(f"{source}: aircraft {k} has id {a.get('id')!r}, expected {k}")
        o, d = _need(a, "origin", list, source), _need(a, "destination", list, source)
        if not _coord(o) or not _coord(d):
            raise TraceError(f"{source}: aircraft {k}: origin and destination must be [q, r] integer pairs")
        try:
            plans.append(FlightPlan(lattice.vertex(*o), lattice.vertex(*d)))
        except (AAMError, TypeError, ValueError) as exc:
            raise TraceError(f"{source}: aircraft {k}: {exc}") from None
        priority = a.get("priority", k)
        if not _is_int(priority):
            raise TraceError(f"{source}: aircraft {k}: priority must be an integer, got {priority!r}")
        prios.append(priority)
    try:
        configuration = Configuration(tuple(plans), doc.get("index"))
        scenario = Scenario.of(lattice, configuration, prios)
    except (AAMError, ValueError, TypeError) as exc:
        raise TraceError(f"{source}: {exc}") from None
    steps = _need(doc, "steps", list, source)
    _check_steps(steps, len(plans), lattice, source)
    _check_violation(doc.get("violation"), len(plans), source)
    _need(doc, "resolver", str, source)
    start = _parse_start(doc["start"], lattice, len(plans), source) if doc.get("start") is not None else None
    if doc.get("decisions") is not None:
        _parse_decisions(doc["decisions"], len(plans), source)
    schedule, noncompliant = _parse_disturbance(doc.get("disturbance"), len(plans), fuel, source)
    lost = None
    if isinstance(doc.get("disturbance"), dict) and doc["disturbance"].get("kind") == "lost":
        lost, schedule = schedule, None
    _check_equipage(doc, len(plans), source)
    if doc.get("disturbance") is not None and doc.get("separation") is not None:  # docs/formats.md: one of them
        raise TraceError(f"{source}: a trace has 'separation' (a perfect world's margins) or 'disturbance' "
                         "(a witness of SPEC §10), not both")
    if (schedule is not None or noncompliant is not None or lost is not None) and start is not None:
        raise TraceError(f"{source}: a witness trace ('disturbance') starts at the origins: it takes no 'start'")
    return Trace(doc, lattice, scenario, fuel, start, schedule, noncompliant, lost)


def _check_equipage(doc: dict, n: int, source: str) -> None:
    """The optional ``"equipage"`` key (SPEC §13): ``{"equipped": [i, ...]}``, distinct aircraft in
    ascending order, the very set of the ``mixed`` resolver's options (a tampered set does not load).
    Lost rounds need it: only equipped aircraft lose a round."""
    eq = doc.get("equipage")
    lost = isinstance(doc.get("disturbance"), dict) and doc["disturbance"].get("kind") == "lost"
    if eq is None:
        if doc.get("resolver") == "mixed" or lost:
            raise TraceError(f"{source}: a mixed fleet's trace names its equipped aircraft ('equipage')")
        return
    where = f"{source}: equipage"
    if not isinstance(eq, dict) or set(eq) != {"equipped"}:
        raise TraceError(f"{where} must be an object {{\"equipped\": [aircraft, ...]}}")
    listed = eq["equipped"]
    if not isinstance(listed, list) or not all(_is_int(i) and 0 <= i < n for i in listed):
        raise TraceError(f"{where}: 'equipped' must list aircraft numbers 0..{n - 1}, got {listed!r}")
    if listed != sorted(set(listed)):
        raise TraceError(f"{where}: 'equipped' must list distinct aircraft in ascending order, got {listed!r}")
    options = doc.get("resolver_options") or {}
    if doc.get("resolver") != "mixed" or options.get("equipped") != listed:
        raise TraceError(f"{where}: the equipped set {listed} is not the resolver's (resolver {doc.get('resolver')!r}, "
                         f"options {options}): the trace was altered")
    if lost:
        for t, i in doc["disturbance"].get("schedule") or ():
            if i not in listed:
                raise TraceError(f"{source}: disturbance: lost round [{t}, {i}]: aircraft {i} is not equipped")


def _no_huge_integers(doc: Any, source: str) -> None:
    """Refuse an integer Python cannot write as text (more than 4,300 digits): no field of a
    trace holds one (``t < fuel``, ``i < N``), and every message that quoted it would fail.
    A document read from a file cannot have one (:func:`models.jsontext.loads`); a dict
    from the API can.  :math:`O(\text{size of doc})`, iterative (no recursion limit)."""
    stack = [doc]
    while stack:
        node = stack.pop()
        if isinstance(node, dict):
            stack.extend(node.values())
        elif isinstance(node, list):
            stack.extend(node)
        elif isinstance(node, int) and node.bit_length() > 14_000:
            raise TraceError(f"{source}: a number too long to be any field of a trace (more than 4,000 digits)")


def _parse_disturbance(dist: Any, n: int, fuel: int, source: str) -> tuple[tuple | None, int | None]:
    """The optional ``"disturbance"`` key: ``(schedule, None)``, ``(None, aircraft)`` or ``(None, None)``.

    The shape is checked here (pairs of integers, an aircraft of the trace, a time before
    the fuel, sorted and distinct); whether each delayed aircraft is airborne at its time
    is the replay's to check.
    """
    if dist is None:
        return None, None
    where = f"{source}: disturbance"
    if not isinstance(dist, dict):
        raise TraceError(f"{where} must be an object, got {_type(dist)}")
    kind = dist.get("kind")
    known = {"delay": {"kind", "schedule"}, "lost": {"kind", "schedule"},
             "noncompliant": {"kind", "aircraft"}}.get(kind, {"kind"})
    if set(dist) - known:  # as inside 'separation': a key nobody reads is a mistake, not a comment
        raise TraceError(f"{where}: kind {kind!r} knows only {sorted(known)}, not {sorted(set(dist) - known)}")
    if kind == "noncompliant":
        i = dist.get("aircraft")
        if not _is_int(i) or not 0 <= i < n:
            raise TraceError(f"{where}: 'aircraft' must be an aircraft number 0..{n - 1}, got {i!r}")
        return None, i
    if kind not in ("delay", "lost"):
        raise TraceError(f"{where}: kind {kind!r} is not 'delay' or 'noncompliant' (nor 'lost', SPEC §13)")
    schedule = dist.get("schedule")
    if not isinstance(schedule, list):
        raise TraceError(f"{where}: 'schedule' must be a list of [t, aircraft] pairs, got {_type(schedule)}")
    pairs = []
    for d in schedule:
        if not (isinstance(d, list) and len(d) == 2 and _is_int(d[0]) and _is_int(d[1])):
            raise TraceError(f"{where}: a delay is a pair [t, aircraft] of integers, not {d!r}")
        if not 0 <= d[0] < fuel or not 0 <= d[1] < n:
            raise TraceError(f"{where}: delay {d}: t must be in 0..{fuel - 1} and the aircraft in 0..{n - 1}")
        pairs.append((d[0], d[1]))
    if pairs != sorted(set(pairs)):
        raise TraceError(f"{where}: the schedule must list distinct delays in ascending order, got {schedule!r}")
    return tuple(pairs), None


def _parse_decisions(decisions: Any, n: int, source: str) -> None:
    """Check the shape of the optional ``"decisions"`` key (its content is checked by replay).

    One entry per step ``t → t+1`` (``t = 0 … len(steps) − 2``; a count that disagrees with
    the run is a replay difference, exit 1, like a step too many), each an object with
    ``t``, ``round`` (object or null) and ``aircraft`` (``n`` objects or nulls, each
    object with a ``move``: a direction 0..5, or 6 for a hold, SPEC §11).
    """
    if not isinstance(decisions, list):
        raise TraceError(f"{source}: 'decisions' must be a list, not {type(decisions).__name__}")
    for t, entry in enumerate(decisions):
        if not isinstance(entry, dict):
            raise TraceError(f"{source}: decisions[{t}] is not an object")
        if entry.get("t") != t or isinstance(entry.get("t"), bool):
            raise TraceError(f"{source}: decisions[{t}] has t = {entry.get('t')!r}, expected {t}")
        if entry.get("round") is not None and not isinstance(entry["round"], dict):
            raise TraceError(f"{source}: decisions[{t}].round must be an object or null")
        recs = entry.get("aircraft")
        if not isinstance(recs, list) or len(recs) != n:
            raise TraceError(f"{source}: decisions[{t}].aircraft must be a list of {n} records or nulls")
        for k, rec in enumerate(recs):
            if rec is None:
                continue
            if not isinstance(rec, dict):
                raise TraceError(f"{source}: decisions[{t}].aircraft[{k}] is not an object")
            move = rec.get("move")
            if isinstance(move, bool) or not isinstance(move, int) or not 0 <= move <= HOLD:
                raise TraceError(f"{source}: decisions[{t}].aircraft[{k}].move {move!r} is not a direction 0..5 "
                                 "or 6 (hold)")


def _parse_start(start: Any, lattice: Lattice, n: int, source: str) -> State:
    """The optional ``"start"`` state: one position (or null) and heading per aircraft."""
    if not isinstance(start, dict):
        raise TraceError(f"{source}: 'start' must be an object with 'positions' and 'headings'")
    pos, heads = start.get("positions"), start.get("headings")
    if not isinstance(pos, list) or not isinstance(heads, list) or len(pos) != n or len(heads) != n:
        raise TraceError(f"{source}: 'start' needs 'positions' and 'headings' lists of {n} entries")
    positions: list[int | None] = []
    for k, (p, h) in enumerate(zip(pos, heads)):
        if (p is None) != (h is None):
            raise TraceError(f"{source}: start of aircraft {k}: position and heading must both be null or both set")
        if p is None:
            positions.append(None)
            continue
        if isinstance(h, bool) or not isinstance(h, int) or not 0 <= h < 6:
            raise TraceError(f"{source}: start of aircraft {k}: heading {h!r} is not a direction 0..5")
        if not _coord(p):
            raise TraceError(f"{source}: start of aircraft {k}: position {p!r} is not [q, r]")
        try:
            positions.append(lattice.vertex(*p))
        except (AAMError, TypeError) as exc:
            raise TraceError(f"{source}: start of aircraft {k}: {exc}") from None
    return State(tuple(positions), tuple(heads))


def load_trace(path: str | Path) -> Trace:
    """Read and validate a trace file (:class:`TraceError` on any problem)."""
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_TRACE_BYTES + 1)
    except OSError as exc:
        raise TraceError(f"cannot read trace {path}: {exc.strerror}") from None
    if len(data) > MAX_TRACE_BYTES:
        raise TraceError(f"trace {path} is larger than {MAX_TRACE_BYTES // 2**20} MiB: not a trace")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise TraceError(f"trace {path} is not valid JSON: {exc}") from None
    doc = jsontext.loads(text, what=f"trace {path}", kind="trace", error=TraceError)
    return parse_trace(doc, source=str(path))


def replay(trace: Trace) -> list[str]:
    """Re-run the trace with its executable resolver; the differences, first ones first.

    An empty list means the trace reproduces exactly: the same steps, positions,
    headings and violation.
    """
    doc = trace.document
    extra = doc.get("resolver_options") or {}
    resolver = trace_resolver(trace)
    try:
        run = rerun(trace, resolver)
    except TraceError as exc:  # a delay the run cannot have: a tampered schedule
        return [f"the disturbance does not replay: {exc}"]
    fresh = run_to_trace(run, resolver=doc["resolver"], rules=doc.get("rules"), min_len=doc.get("min_len"), options=extra,
                         decisions=resolver if doc.get("decisions") is not None else False)
    problems = []
    if len(fresh["steps"]) != len(doc["steps"]):
        problems.append(f"the trace has {len(doc['steps'])} steps, the replay {len(fresh['steps'])}")
    for mine, theirs in zip(fresh["steps"], doc["steps"]):
        for key in ("t", "positions", "headings"):
            if mine[key] != theirs.get(key):
                problems.append(f"step t={mine['t']}: {key} differ: trace {theirs.get(key)}, replay {mine[key]}")
                break
        if problems:
            break
    if fresh["violation"] != doc.get("violation"):
        problems.append(f"violation differs: trace {doc.get('violation')}, replay {fresh['violation']}")
    if not problems and doc.get("decisions") is not None:
        diff = first_difference(doc["decisions"], fresh["decisions"], "decisions")
        if diff is not None:
            problems.append(diff)
    return problems


def rerun(trace: Trace, resolver=None) -> Run | DisturbedRun:
    """The run a trace records, flown again: :func:`~models.dynamics.simulate`, or for a
    witness trace :func:`models.disturbance.fly` under its disturbance (strict, so a delay
    of an aircraft that is not airborne is a :class:`TraceError`)."""
    resolver = trace_resolver(trace) if resolver is None else resolver
    rule = separation_rule(trace.document)
    if trace.disturbed:  # the policy flown under a disturbance: plan-following for a planner
        if rule is not None:
            raise TraceError("a witness trace is checked on the lattice's separation only: it has no "
                             "'separation' rule (continuous margins are measured in a perfect world)")
        if trace.lost is not None:  # SPEC §13: the round's decision depends on who lost it
            if not hasattr(resolver, "coordinated"):
                raise TraceError(f"lost rounds need the mixed resolver, not {trace.document['resolver']!r}")
            return fly(trace.scenario, resolver.coordinated(trace.scenario), fuel=trace.fuel, lost=trace.lost)
        return fly(trace.scenario, resolver.disturbed_policy(trace.scenario), fuel=trace.fuel,
                   schedule=trace.schedule or (), noncompliant=trace.noncompliant)
    return simulate(trace.scenario, resolver.policy(trace.scenario), fuel=trace.fuel, start=trace.start,
                    min_distance=rule)


def first_difference(mine: Any, theirs: Any, where: str) -> str | None:
    """The first place where the trace's value ``mine`` and the replay's ``theirs`` differ."""
    if isinstance(mine, dict) and isinstance(theirs, dict):
        for key in list(theirs) + [k for k in mine if k not in theirs]:
            if key not in mine:
                return f"{where}: key {key!r} missing from the trace (replay {theirs[key]!r})"
            if key not in theirs:
                return f"{where}: key {key!r} not in the replay (trace {mine[key]!r})"
            diff = first_difference(mine[key], theirs[key], f"{where}.{key}")
            if diff is not None:
                return diff
        return None
    if isinstance(mine, list) and isinstance(theirs, list):
        for x, (a, b) in enumerate(zip(mine, theirs)):
            diff = first_difference(a, b, f"{where}[{x}]")
            if diff is not None:
                return diff
        if len(mine) != len(theirs):
            return f"{where}: the trace has {len(mine)} entries, the replay {len(theirs)}"
        return None
    if mine != theirs or type(mine) is not type(theirs):
        return f"{where} differs: trace {mine!r}, replay {theirs!r}"
    return None


def _make_resolver(name: str, rules: Any, options: Any):
    """The executable resolver of a trace: its name, rule table and constructor options."""
    from resolvers.registry import make_resolver
    from resolvers.rules import RightOfWay

    kwargs = {}
    if rules is not None:
        try:
            kwargs["rules"] = RightOfWay.from_dict(rules, source="trace rules")
        except AAMError as exc:
            raise TraceError(str(exc)) from None
    if not isinstance(options, dict):
        raise TraceError("trace: 'resolver_options' must be an object")
    kwargs.update(options)
    try:
        return make_resolver(name, **kwargs)
    except AAMError as exc:
        raise TraceError(f"trace resolver: {exc}") from None


def trace_resolver(trace: Trace):
    """The resolver that replays ``trace`` (:class:`TraceError` if it cannot be built)."""
    doc = trace.document
    return _make_resolver(doc["resolver"], doc.get("rules"), doc.get("resolver_options") or {})
