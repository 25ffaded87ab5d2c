"""Decision records of a run and their explanation in plain words (``show-trace --explain``).

:func:`run_decisions` asks the resolver, at every state of a run, *why* it makes its
moves (the resolver's ``decision_recorder``, see :mod:`resolvers.implicit`,
:mod:`resolvers.collaborative`, :mod:`resolvers.strategic`) and returns the optional
``"decisions"`` key of ``aam-trace/1``.  :func:`explain` turns a trace with those records
into the causal chain, step by step up to the violation.  The records are recomputed by
re-simulating (:func:`with_decisions`): a trace without them gets them, a trace with them
has them checked, so the words never explain a record the resolver did not make.  The same sentences label the interactive
viewer (:mod:`checkers.traces.html`): :func:`aircraft_text` and :func:`step_text`.

Everything here reads the trace document only (coordinates, direction indices 0..5,
angles in degrees), so an explanation is as reproducible as the trace itself.
"""

from __future__ import annotations

from typing import Any

from models.errors import TraceError
from models.lattice import DIRECTION_NAMES
from models.state import HOLD

__all__ = ["aircraft_text", "delays_at", "disturbance_lines", "disturbance_text", "explain", "explain_document",
           "noncompliant_aircraft", "plain_words", "run_decisions", "step_text", "turn_name", "violation_lines",
           "with_decisions"]


from checkers.traces.decisions import run_decisions  # noqa: E402,F401  (re-exported: part of this module's API)


def with_decisions(trace) -> dict:
    """The trace document with its ``"decisions"``, recomputed by re-simulating and checked.

    A trace without decisions gets them; a trace with decisions keeps them only if they
    are exactly what the resolver records (a tampered record would explain something the
    resolver never did, and a malformed one could not be put into words).

    Raises
    ------
    TraceError
        When the re-simulation does not reproduce the trace's steps or its decisions
        (``check-trace`` says where), or the run cannot be re-simulated.
    """
    from checkers.traces.format import first_difference, rerun, run_to_trace, trace_resolver

    doc = trace.document
    resolver = trace_resolver(trace)
    try:
        run = rerun(trace, resolver)
        fresh = run_to_trace(run, resolver=doc["resolver"], rules=doc.get("rules"), min_len=doc.get("min_len"),
                             options=doc.get("resolver_options") or {}, decisions=resolver)
    except RuntimeError as exc:  # InvalidMoveError or a record that disagrees with the run
        raise TraceError(f"the trace cannot be re-simulated to explain it: {exc}") from None
    except TraceError as exc:  # a delay the run cannot have (a tampered schedule)
        raise TraceError(f"the trace's disturbance does not replay (check-trace says where): {exc}") from None
    if [(s["positions"], s["headings"]) for s in fresh["steps"]] != [(s.get("positions"), s.get("headings")) for s in doc["steps"]]:
        raise TraceError("the trace does not replay (check-trace says where), so its decisions cannot be recomputed")
    if doc.get("decisions") is not None:
        diff = first_difference(doc["decisions"], fresh["decisions"], "decisions")
        if diff is not None:
            raise TraceError(f"the trace's decisions do not replay: {diff}")
    return {**doc, "decisions": fresh["decisions"]}


# -- words --------------------------------------------------------------------------
_TURNS = {0: "straight on", -60: "right 60°", -120: "right 120°", 60: "left 60°", 120: "left 120°", 180: "U-turn",
          -180: "U-turn"}


def turn_name(degrees: int) -> str:
    """``-60`` → ``"right 60°"`` (negative turns are to the right)."""
    return _TURNS.get(degrees, f"{degrees}°")


def _p(xy) -> str:
    return "(outside)" if xy is None else f"({xy[0]},{xy[1]})"


def _d(direction: int | None) -> str:
    """A move's name: a direction, ``hold`` (SPEC §11), ``-`` for none."""
    return "-" if direction is None else "hold" if direction == HOLD else DIRECTION_NAMES[direction]


def _target(xy, direction: int) -> list[int]:
    from models.lattice import DIRECTIONS

    if direction == HOLD:  # a hold's target is its own vertex
        return list(xy)
    dq, dr = DIRECTIONS[direction]
    return [xy[0] + dq, xy[1] + dr]


def _first_order_target(rec: dict) -> list[int] | None:
    d = rec.get("first_order", rec["move"])
    return _target(rec["at"], d)


def _lands(doc: dict, k: int, xy) -> bool:
    return xy is not None and list(doc["aircraft"][k]["destination"]) == list(xy)


def _blocker(doc: dict, entry: dict, b: dict, to) -> str:
    j, kind = b["aircraft"], b["kind"]
    other = entry["aircraft"][j]
    there = _first_order_target(other)
    landing = " (to land there)" if _lands(doc, j, there) else ""
    if kind == "edge":
        return f"it would swap with aircraft {j}, flying {_p(other['at'])} → {_p(there)}{landing}"
    return f"it meets aircraft {j} at {_p(to)}{landing}"


def _head_on(c: dict, rules: dict | None) -> str:
    ho = c.get("head_on") or {}
    ref = "nominal direction" if ho.get("reference", "nominal") == "nominal" else "last-flown heading"
    heads = (rules or {}).get("head_on", {}).get("give_way_headings")
    which = "" if heads is None else " (" + ", ".join(DIRECTION_NAMES[(h // 60) % 6] for h in heads) + ")"
    verdict = "is" if c["gives_way"] else "is not"
    return f"head-on: its {ref} {_d(ho.get('direction'))} {verdict} a give-way heading{which}"


def _implicit_lines(doc: dict, entry: dict, k: int) -> list[str]:
    rec = entry["aircraft"][k]
    rules = doc.get("rules")
    out = []
    for c in rec.get("conflicts", []):
        read = _head_on(c, rules) if c["action"] == "head_on" else c["action"].replace("_", " ")
        verdict = "give way" if c["gives_way"] else "stand on"
        ahead = " (second nominal moves, look-ahead)" if c.get("lookahead") else ""
        reading = f"{read}: {verdict}" if c["action"] == "head_on" else verdict
        out.append(f"aircraft {k} (nominal {_d(rec['nominal'])}) sees aircraft {c['with']} at θ = {c['theta']}°{ahead}: {reading}")
    for m in rec.get("tried", []):
        what = "hold" if m["direction"] == HOLD else f"{turn_name(m['turn'])} {_d(m['direction'])}"
        if m["role"] == "give_way":
            where = " at" if m["direction"] == HOLD else " to"
            head = f"aircraft {k} gives way: {what}" + ("" if m["to"] is None else f"{where} {_p(m['to'])}")
        elif m["role"] == "rechoice":
            head = f"  re-choice {what}"
        else:
            head = f"  fallback {what}"
        if m["to"] is None:
            out.append(f"{head}: leaves the lattice")
            continue
        if m["role"] != "give_way":
            head += f" to {_p(m['to'])}"
        blocks = "; ".join(_blocker(doc, entry, b, m["to"]) for b in m["blocked_by"])
        if m["role"] == "fallback":
            out.append(f"{head}: flown" + (f", although {blocks}" if blocks else ""))
        elif m["chosen"]:
            out.append(f"{head}: free, taken")
        else:
            out.append(f"{head}: blocked, {blocks}")
    outcome = rec.get("outcome")
    if outcome == "kept":
        out.append(f"  every re-choice is blocked: aircraft {k} keeps the give-way move {_d(rec['move'])}")
    elif outcome == "fallback":
        out.append(f"  the give-way move leaves the lattice and every re-choice is blocked: aircraft {k} flies the fallback {_d(rec['move'])}")
    elif outcome == "hold":
        out.append(f"  every re-choice is blocked: aircraft {k} holds at {_p(rec['at'])} (hold = "
                   f"{(doc.get('rules') or {}).get('hold', 'fallback')!r}, SPEC §11)")
    return out


def _collaborative_lines(doc: dict, entry: dict) -> list[str]:
    rnd = entry["round"]
    recs = entry["aircraft"]
    interesting = any(e["event"] != "claim" or e.get("blocked_by") for e in rnd["events"])
    if not interesting:
        return []
    out = [f"negotiation in priority order {', '.join(map(str, rnd['order']))}:"]
    for e in rnd["events"]:
        k = e.get("aircraft")
        if e["event"] == "claim":
            what = f"option {e['rank']} ({_d(e['direction'])} to {_p(e['to'])})"
            if e["blocked_by"]:
                out.append(f"  aircraft {k} claims {what}: blocked by aircraft {', '.join(map(str, e['blocked_by']))}")
            else:
                out.append(f"  aircraft {k} claims {what}: granted")
        elif e["event"] == "no_free_option":
            out.append(f"  aircraft {k} has no free option left")
        elif e["event"] == "concede":
            out.append(f"  aircraft {k} concedes option {e['rank']} ({_d(e['direction'])} to {_p(e['to'])})")
        elif e["event"] == "fallback":
            out.append("  no conflict-free joint move exists: the round falls back to serial allocation")
        elif e["event"] == "keeps_first":
            out.append(f"  aircraft {k} has no free option and keeps its first, {_d(e['direction'])} to {_p(e['to'])}")
    if rnd.get("truncated"):
        out.append(f"  … ({rnd['truncated']} events in all)")
    moved = [f"aircraft {k} option {r['rank']} {_d(r['move'])}" for k, r in enumerate(recs)
             if r is not None and r.get("rank")]  # an unequipped aircraft (SPEC §13) has no rank
    if moved:
        out.append("  result: " + ", ".join(moved) + ("" if rnd["conflict_free"] else "; the joint move is NOT conflict-free"))
    return out


def aircraft_text(doc: dict, t: int, k: int) -> str:
    """Aircraft ``k``'s decision at step ``t → t+1`` in words (the viewer's panel)."""
    entry = doc["decisions"][t]
    rec = entry["aircraft"][k]
    if rec is None:
        return f"t = {t}: aircraft {k} has landed"
    to = _target(rec["at"], rec["move"])
    head = f"t = {t}: aircraft {k} at {_p(rec['at'])}, heading {_d(rec['heading'])}"
    if "nominal" in rec:
        head += f", nominal {_d(rec['nominal'])}"
    lines = [head]
    rnd = entry.get("round") or {}
    if "conflicts" in rec:
        lines += [line.strip() for line in _implicit_lines(doc, entry, k)]
        if not rec["conflicts"]:
            lines.append("no conflict")
    elif rnd.get("kind") == "collaborative":
        opts = " ".join(f"{x}:{_d(o[0])}" for x, o in enumerate(rec["options"]))
        lines.append(f"options (best first) {opts}; gets option {rec['rank']}")
        blocked = [e for e in rnd["events"] if e.get("aircraft") == k and e["event"] == "claim" and e["blocked_by"]]
        for e in blocked:
            lines.append(f"option {e['rank']} {_d(e['direction'])} blocked by aircraft {', '.join(map(str, e['blocked_by']))}")
        if any(e["event"] == "keeps_first" and e.get("aircraft") == k for e in rnd["events"]):
            lines.append("no option is free: keeps its first, whatever it meets")
        if rnd.get("fallback"):
            lines.append("the round fell back to serial allocation")
    elif rnd.get("kind") == "strategic":
        plan = rnd["plan"]
        lines.append(f"plan {plan['which']} (status {plan['status']}, by {plan['method']}), total {plan['flown']}")
        if rec.get("path"):
            lines.append("path " + " → ".join(_p(v) for v in rec["path"]))
    if rec["move"] == HOLD:
        lines.append(f"holds at {_p(to)}")
    else:
        lines.append(f"moves {_d(rec['move'])} to {_p(to)}" + (" and lands" if _lands(doc, k, to) else ""))
    return "\n".join(lines)


def _is_plain(entry: dict) -> bool:
    """No conflict, no deviation from the nominal direction, nothing negotiated."""
    rnd = entry.get("round") or {}
    if rnd.get("kind") == "collaborative":
        return not any(e["event"] != "claim" or e.get("blocked_by") for e in rnd["events"])
    if rnd.get("kind") == "strategic":
        return all(r is None or r["move"] == r.get("nominal", r["move"]) for r in entry["aircraft"])
    return all(r is None or (not r.get("conflicts") and r["move"] == r.get("nominal", r["move"])) for r in entry["aircraft"])


def _conflict_sentence(entry: dict, i: int, j: int, kind: str) -> str:
    a, b = entry["aircraft"][i], entry["aircraft"][j]
    ti, tj = _target(a["at"], a["nominal"]), _target(b["at"], b["nominal"])
    if kind == "vertex":
        return f"aircraft {i} at {_p(a['at'])} and aircraft {j} at {_p(b['at'])} both head for {_p(ti)}"
    return f"aircraft {i} at {_p(a['at'])} and aircraft {j} at {_p(b['at'])} would swap along {_p(ti)}–{_p(tj)}"


# -- disturbances (SPEC §10) -----------------------------------------------------------
def lost_at(doc: dict, t: int) -> list[int]:
    """The equipped aircraft whose coordination round is lost in the step ``t → t+1`` (SPEC §13)."""
    dist = doc.get("disturbance") or {}
    return [i for tt, i in dist.get("schedule", ()) if tt == t] if dist.get("kind") == "lost" else []


def equipage_lines(doc: dict) -> list[str]:
    """Who is equipped in a mixed fleet's trace (SPEC §13), in one line (none for other traces)."""
    eq = (doc.get("equipage") or {}).get("equipped")
    if eq is None:
        return []
    n = len(doc["aircraft"])
    plain = [k for k in range(n) if k not in eq]
    return [f"  equipage: aircraft {', '.join(map(str, eq)) or 'none'} equipped (collaborative round); "
            f"{'aircraft ' + ', '.join(map(str, plain)) if plain else 'nobody'} unequipped (implicit rules)"]


def _why_mixed(doc: dict) -> list[str]:
    """Why a mixed fleet lost separation (SPEC §13): each aircraft of the pair, equipped or not,
    and what it counted on the other to do."""
    v = doc["violation"]
    entry = doc["decisions"][v["t"] - 1]
    recs = entry["aircraft"]
    pair = v["aircraft"]
    lost = set(lost_at(doc, v["t"] - 1))
    said = []
    for k in pair:
        r = recs[k]
        other = pair[1] if k == pair[0] else pair[0]
        to = _p(_target(r["at"], r["move"]))
        if not r.get("equipped"):
            how = "unequipped" if k not in lost else "equipped but its round lost, so deciding as unequipped"
            if r.get("outcome") == "give_way":
                turn = next((m["turn"] for m in r.get("tried", []) if m["role"] == "give_way"), None)
                what = f"gives way {turn_name(turn) if turn is not None else ''} ({_d(r['move'])}) into {to}"
            elif r.get("outcome") in ("nominal", "stand_on"):
                what = f"flies its nominal {_d(r['move'])} into {to}"
            else:
                what = f"{_VERBS.get(r.get('outcome'), 'moves')} {_d(r['move'])} into {to}"
            said.append(f"aircraft {k}, {how}, {what.replace('  ', ' ')}")
            continue
        o = recs[other]
        if not o.get("equipped") and r.get("rank"):
            claim = _p(_target(o["at"], o["nominal"]))
            said.append(f"aircraft {k}, equipped, avoided aircraft {other}'s predicted move (its nominal "
                        f"{_d(o['nominal'])} into {claim}) and took {_d(r['move'])} into {to}")
        else:
            said.append(f"aircraft {k}, equipped, took option {r.get('rank', 0)} of its round, {_d(r['move'])} into {to}")
    unequipped_moved = any(not recs[k].get("equipped") and recs[k]["move"] != recs[k].get("nominal") for k in pair)
    tail = (": the equipped aircraft predicted the unequipped one's nominal move, which it did not fly"
            if unequipped_moved and any(recs[k].get("equipped") for k in pair) else "")
    return ["why (mixed equipage): " + "; ".join(said) + tail]


def delays_at(doc: dict, t: int) -> list[int]:
    """The aircraft a witness trace delays in the step ``t → t+1`` (none for other traces)."""
    dist = doc.get("disturbance") or {}
    return [i for tt, i in dist.get("schedule", ()) if tt == t] if dist.get("kind") == "delay" else []


def noncompliant_aircraft(doc: dict) -> int | None:
    """The non-compliant aircraft of a witness trace, or ``None``."""
    dist = doc.get("disturbance") or {}
    return dist.get("aircraft") if dist.get("kind") == "noncompliant" else None


def _disobeys(doc: dict, t: int) -> tuple[int, int] | None:
    """``(flown, decided)`` of the non-compliant aircraft in step ``t → t+1`` when they differ."""
    i = noncompliant_aircraft(doc)
    rec = None if i is None else doc["decisions"][t]["aircraft"][i]
    if rec is None:
        return None
    flown = doc["steps"][t + 1]["headings"][i]
    return None if flown == rec["move"] else (flown, rec["move"])


def disturbance_text(doc: dict, t: int) -> list[str]:
    """What the disturbance does in step ``t → t+1``, in words (empty if nothing)."""
    out = []
    pos, heads = doc["steps"][t]["positions"], doc["steps"][t]["headings"]
    for i in delays_at(doc, t):
        out.append(f"aircraft {i} is delayed at {_p(pos[i])}: it stays there (heading {_d(heads[i])}), "
                   f"not flying its decided move {_d(doc['decisions'][t]['aircraft'][i]['move'])}")
    bad = _disobeys(doc, t)
    if bad is not None:
        i = noncompliant_aircraft(doc)
        out.append(f"aircraft {i} does not comply: it flies its nominal {_d(bad[0])}, not the decided {_d(bad[1])}")
    for i in lost_at(doc, t):
        out.append(f"aircraft {i}'s coordination messages are lost: it takes no part in the round, decides by the "
                   "implicit rules, and the others see only its nominal move")
    return out


def disturbance_lines(doc: dict) -> list[str]:
    """The disturbance of a witness trace in one line (none for other traces)."""
    dist = doc.get("disturbance")
    if not dist:
        return []
    if dist["kind"] == "noncompliant":
        return [f"  disturbance: aircraft {dist['aircraft']} does not comply: it flies its nominal moves "
                "whatever its resolver decides; the others are not told"]
    if not dist["schedule"]:
        return ["  disturbance: none needed (the undisturbed run already fails)"]
    said = ", ".join(f"aircraft {i} in step {t} → {t + 1}" for t, i in dist["schedule"])
    what = "lost round" if dist["kind"] == "lost" else "delay"
    return [f"  disturbance: {len(dist['schedule'])} {what}{'s' if len(dist['schedule']) > 1 else ''}: {said}"]


def _why_disturbed(doc: dict) -> list[str] | None:
    """Why a witness trace's loss of separation happened, or ``None`` to use the decisions alone."""
    v = doc["violation"]
    t = v["t"] - 1
    late = delays_at(doc, t)
    pos = doc["steps"][t]["positions"]
    if v.get("conflict") == "vertex":
        for j in v["aircraft"]:
            if j in late and pos[j] == v["vertex"]:
                i = v["aircraft"][1] if j == v["aircraft"][0] else v["aircraft"][0]
                return [f"why: aircraft {j} is delayed at {_p(pos[j])}; aircraft {i}, following it, enters its vertex"]
    i = noncompliant_aircraft(doc)
    bad = _disobeys(doc, t)
    if i is not None and i in v["aircraft"] and bad is not None:
        j = v["aircraft"][1] if i == v["aircraft"][0] else v["aircraft"][0]
        where = _p(v["vertex"]) if v.get("conflict") == "vertex" else "the edge " + "–".join(map(_p, v["edge"]))
        return [f"why: aircraft {i} does not comply: it flies its nominal {_d(bad[0])} instead of the decided "
                f"{_d(bad[1])} and meets aircraft {j} at {where}: aircraft {j} flew its own decided move, "
                f"counting on aircraft {i} to comply"]
    schedule = (doc.get("disturbance") or {}).get("schedule", ())
    if schedule and doc["disturbance"]["kind"] == "lost":
        said = ", ".join(f"aircraft {a} at t = {tt}" for tt, a in schedule)
        return [f"why: the lost round{'s' if len(schedule) > 1 else ''} ({said}) made a negotiating aircraft decide "
                "alone; the last decisions:"]
    if schedule:
        late = sorted({a for _, a in schedule})
        said = ", ".join(f"aircraft {a} at t = {tt}" for tt, a in schedule)
        behind = " and ".join(f"aircraft {a}" for a in late)
        return [f"why: the delay{'s' if len(schedule) > 1 else ''} ({said}) left {behind} behind {'its' if len(late) == 1 else 'their'} "
                "undisturbed path, into a conflict that was not resolved; the last decisions:"]
    if i is not None:
        return [f"why: aircraft {i}'s earlier non-compliance changed the run; the last decisions:"]
    return None


def _why_late(doc: dict) -> list[str]:
    """Why a witness trace ends in a fuel emergency: who lost steps to the disturbance."""
    v = doc["violation"]
    dist = doc["disturbance"]
    if dist["kind"] == "noncompliant":
        return [f"why: aircraft {dist['aircraft']} does not comply, and the others' detours do not fit in the fuel "
                f"({v['t']} steps)"]
    late = [f"aircraft {i} at t = {t}" for t, i in dist["schedule"]]
    if not late:
        return []
    return [f"why: the delays ({', '.join(late)}) each cost a step: aircraft {', '.join(map(str, v['aircraft']))} "
            f"{'is' if len(v['aircraft']) == 1 else 'are'} still airborne when the fuel runs out at t = {v['t']}"]


def step_text(doc: dict, t: int) -> list[str]:
    """The decisions of step ``t → t+1`` that are not plain nominal flight, in words."""
    entry = doc["decisions"][t]
    rnd = entry.get("round") or {}
    out: list[str] = disturbance_text(doc, t)
    if rnd.get("kind") == "collaborative":
        out += _collaborative_lines(doc, entry)
    elif rnd.get("kind") == "strategic":
        if t == 0:
            plan = rnd["plan"]
            out.append(f"the strategic plan ({plan['which']}; optimum status {plan['status']}, proved by {plan['method']}): "
                       f"total {plan['flown']} (optimum {plan['optimum']}, lower bound {plan['lower_bound']})")
            for k, r in enumerate(entry["aircraft"]):
                if r is not None and r.get("path"):
                    out.append(f"  aircraft {k}: " + " → ".join(_p(v) for v in r["path"]))
        return out
    recs = entry["aircraft"]
    pairs = []
    for i, r in enumerate(recs):
        for c in (r or {}).get("conflicts", []):
            if c["kind"] == "follow":  # one-sided (rules with following = "give_way", SPEC §5)
                out.append(f"aircraft {i}'s nominal move enters the vertex of aircraft {c['with']} "
                           f"(no following): aircraft {i} gives way")
            elif c["with"] > i:
                pairs.append((i, c["with"], c["kind"], c.get("lookahead", False)))
    for i, j, kind, ahead in pairs:
        sentence = _conflict_sentence(entry, i, j, kind)
        out.append(sentence + (" on their second moves" if ahead else "") + f" ({kind} conflict)")
        for x in (i, j):
            if "conflicts" not in recs[x]:  # an equipped aircraft of a mixed fleet: its round says why
                continue
            c = next(c for c in recs[x]["conflicts"] if c["with"] == (j if x == i else i) and c["kind"] != "follow")
            read = _head_on(c, doc.get("rules")) + ": " if c["action"] == "head_on" else ""
            out.append(f"  aircraft {x} (nominal {_d(recs[x]['nominal'])}) sees θ = {c['theta']}°: "
                       f"{read}{'give way' if c['gives_way'] else 'stand on'}")
    for k, r in enumerate(recs):
        if r is not None and r.get("tried"):
            out += ["  " + line for line in _implicit_lines(doc, entry, k) if not line.startswith(f"aircraft {k} (nominal")]
    return out


def violation_lines(doc: dict) -> list[str]:
    """The violation of a trace in words (the last line of :func:`explain` before "why")."""
    v = doc.get("violation")
    if v is None:
        return ["no violation: everyone lands"]
    if v["kind"] == "loss_of_separation":
        i, j = v["aircraft"]
        if v.get("conflict") == "vertex":
            return [f"t = {v['t']}: LOSS OF SEPARATION: aircraft {i} and {j} both at {_p(v['vertex'])}"]
        if v.get("conflict") == "distance":  # check-safety --min-distance
            (a0, a1), (b0, b1) = v["segments"]
            rule = (doc.get("separation") or {}).get("min_distance")
            return [f"t = {v['t']}: LOSS OF SEPARATION: aircraft {i} ({_p(a0)}–{_p(a1)}) and {j} ({_p(b0)}–{_p(b1)}) "
                    f"come {v['distance']:.3f} edge apart" + (f", closer than the rule's {rule:g}" if rule else "")]
        a, b = v["edge"]
        return [f"t = {v['t']}: LOSS OF SEPARATION: aircraft {i} and {j} swap along {_p(a)}–{_p(b)}"]
    if v["kind"] == "invalid_move":  # written by checkers.testing.properties.assert_moves_are_edges
        return [f"t = {v['t']}: INVALID MOVE: {v.get('problem')}"]
    if v["kind"] == "livelock":
        return [(f"t = {v['t']}: LIVELOCK: the collective state is that of t = {v['cycle_start']}, "
                 f"so the same decisions repeat forever; aircraft {', '.join(map(str, v['aircraft']))} never land")]
    sub = f" ({v['subkind']})" if v.get("subkind") else ""
    return [f"t = {v['t']}: FUEL EMERGENCY{sub}: aircraft {', '.join(map(str, v['aircraft']))} still airborne"]


def _why_loss(doc: dict) -> list[str]:
    """The last decisions of the pair that lost separation: who deviated and why."""
    v = doc["violation"]
    t = v["t"] - 1
    entry = doc["decisions"][t]
    out = []
    rnd = entry.get("round") or {}
    if rnd.get("kind") == "collaborative":
        kept = [e for e in rnd["events"] if e["event"] == "keeps_first"]
        if rnd.get("fallback"):
            out.append("the round found no conflict-free joint move and fell back to serial allocation")
        for e in kept:
            out.append(f"aircraft {e['aircraft']} had no free option and kept its first, {_d(e['direction'])} to {_p(e['to'])}")
    for k in v["aircraft"]:
        r = entry["aircraft"][k]
        if r is None or "outcome" not in r:
            continue
        other = v["aircraft"][1] if k == v["aircraft"][0] else v["aircraft"][0]
        gave = [c for c in r["conflicts"] if c["gives_way"]]
        if r["outcome"] in ("nominal", "stand_on"):
            out.append(f"aircraft {k} flew its nominal direction {_d(r['move'])}"
                       + (" (standing on)" if r["outcome"] == "stand_on" else ""))
            continue
        blockers = sorted({b["aircraft"] for m in r["tried"] for b in m["blocked_by"] if not m["chosen"]})
        edges = list(dict.fromkeys(turn_name(m["turn"]) for m in r["tried"] if m["to"] is None))
        said = f"aircraft {k} gave way to aircraft {', '.join(str(c['with']) for c in gave)} (θ = {', '.join(str(c['theta']) + '°' for c in gave)})"
        if r["move"] == HOLD:  # SPEC §11: it stayed, and aircraft {other} entered its vertex
            why = "its give-way move is a hold" if r["outcome"] == "give_way" else "every re-choice was blocked"
            said += f"; {why}, so it held on its vertex, where aircraft {other} arrived"
        elif r["outcome"] in ("kept", "fallback"):
            blocked = []
            if blockers:
                blocked.append(f"aircraft {', '.join(map(str, blockers))}")
            if edges:
                blocked.append(f"the edge of the lattice ({', '.join(edges)})")
            how = "kept its blocked give-way move" if r["outcome"] == "kept" else "flew its fallback"
            said += f"; its moves were blocked by {' and '.join(blocked)}, so it {how} {_d(r['move'])} into aircraft {other}'s path"
        else:
            how = "flew its give-way move" if r["outcome"] == "give_way" else "re-chose"
            said += f" and {how} {_d(r['move'])} into aircraft {other}'s path"
            o = entry["aircraft"][other]
            if o is not None and "first_order" in o and o["move"] != o["first_order"]:
                # Candidates are judged against the others' first-order moves, not their final ones.
                off = " (off the lattice)" if o.get("tried") and o["tried"][0]["to"] is None else ""
                said += (f" — free of aircraft {other}'s first-order move {_d(o['first_order'])}{off}, "
                         f"but aircraft {other} did not fly it")
        out.append(said)
    if out and all(entry["aircraft"][k] is not None and entry["aircraft"][k].get("outcome") in ("nominal", "stand_on")
                   for k in v["aircraft"]):
        out.append("neither gives way")
    return ["why: " + "; ".join(out)] if out else []


def explain(trace) -> str:
    """The causal chain of a trace in plain words, step by step up to its violation.

    ``trace`` is a parsed :class:`~checkers.traces.format.Trace`; its decisions are used
    once checked against a re-simulation, or recomputed when it has none.  Steps with no conflict and no
    deviation are summed up in one line.  For a livelock, the cycle is named and its
    steps' decisions are the ones that close it.  Complexity :math:`O(T·N^2)`.
    """
    return explain_document(with_decisions(trace))


def explain_document(doc: dict) -> str:
    """:func:`explain` of a trace document whose ``decisions`` are already checked."""
    aircraft = doc["aircraft"]
    rules = doc.get("rules") or {}
    what = doc.get("outcome") + (f" ({doc['subkind']})" if doc.get("subkind") else "")
    prop = doc.get("property") if isinstance(doc.get("property"), dict) else None
    name = f"configuration {doc['index']}" if doc.get("index") is not None else "a run"
    head = f"{name} on {doc['lattice']}, resolver {doc['resolver']}"
    if rules.get("name"):
        head += f" (rules {rules['name']!r})"
    lines = [head + f", fuel {doc['fuel']}: {what}"]
    if prop is not None and prop.get("claim"):
        lines.append(f"  refutes: {prop['claim']}")
    if doc.get("start") is not None:
        lines.append("  (the run starts from a given state, not from the origins)")
    for a in aircraft:
        lines.append(f"  aircraft {a['id']} (priority {a.get('priority', a['id'])}): {_p(a['origin'])} → {_p(a['destination'])}")
    lines += equipage_lines(doc) + disturbance_lines(doc)
    v = doc.get("violation") or {}
    cycle = v.get("cycle_start") if v.get("kind") == "livelock" else None
    plain_from = None
    decisions = doc["decisions"]
    words = plain_words(doc)
    for t, entry in enumerate(decisions):
        if cycle is not None and t == cycle:
            if plain_from is not None:
                lines.append(_plain(plain_from, t - 1, words))
                plain_from = None
            lines.append(f"--- the cycle starts: the state at t = {t} comes back at t = {v['t']} ---")
        said = step_text(doc, t)
        if not said:
            plain_from = t if plain_from is None else plain_from
            continue
        if plain_from is not None:
            lines.append(_plain(plain_from, t - 1, words))
            plain_from = None
        lines.append(f"t = {t}: " + said[0])
        lines += ["  " + s if not s.startswith("  ") else s for s in said[1:]]
    if plain_from is not None:
        lines.append(_plain(plain_from, len(decisions) - 1, words))
    lines += violation_lines(doc)
    if v.get("kind") == "loss_of_separation" and doc.get("equipage"):
        lines += _why_mixed(doc)
    elif v.get("kind") == "loss_of_separation":
        disturbed = _why_disturbed(doc) if doc.get("disturbance") else None
        if disturbed is None or not disturbed[0].endswith("the last decisions:"):
            lines += disturbed or _why_loss(doc)
        else:
            last = _why_loss(doc)  # empty for a resolver that records no reasons
            lines += disturbed + ["  " + s for s in last] if last else [disturbed[0][: -len("; the last decisions:")]]
    elif cycle is not None:
        lines += _why_cycle(doc, cycle)
    elif v.get("kind") == "fuel_emergency" and doc.get("disturbance"):
        lines += _why_late(doc)
    return "\n".join(lines)


def _plain(t0: int, t1: int, what: str = "no conflict; everyone flies its nominal direction") -> str:
    when = f"t = {t0}" if t0 == t1 else f"t = {t0}–{t1}"
    return f"{when}: {what}"


def plain_words(doc: dict) -> str:
    """How to say "nothing happened" for this resolver's records."""
    first = doc["decisions"][0] if doc["decisions"] else {"round": None, "aircraft": []}
    kind = (first.get("round") or {}).get("kind")
    if kind == "strategic":
        return "everyone follows the plan"
    if kind is None and all(r is None or "nominal" not in r for r in first["aircraft"]):
        return f"moves only (resolver {doc['resolver']} records no reasons)"
    return "no conflict; everyone flies its nominal direction"


_VERBS = {"give_way": "gives way", "rechoice": "re-chooses", "kept": "keeps its blocked give-way move",
          "fallback": "falls back to", "stand_on": "stands on", "nominal": "flies on"}


def _why_cycle(doc: dict, cycle: int) -> list[str]:
    """The repeated state and, lap by lap, the decisions that bring it back."""
    steps = doc["steps"]
    state = steps[cycle]
    where = ", ".join(f"aircraft {k} at {_p(p)} {_d(h)}" for k, (p, h) in enumerate(zip(state["positions"], state["headings"]))
                      if p is not None)
    lines = [f"the repeated state (t = {cycle} and t = {doc['violation']['t']}): {where}"]
    parts = []
    for entry in doc["decisions"][cycle:]:
        said = []
        for k, r in enumerate(entry["aircraft"]):
            if r is not None and r["move"] != r.get("nominal", r["move"]):
                to = ", ".join(str(c["with"]) for c in r.get("conflicts", []) if c["gives_way"])
                verb = "holds" if r["move"] == HOLD else f"{_VERBS.get(r.get('outcome'), 'is allocated')} {_d(r['move'])}"
                said.append(f"aircraft {k} {verb}" + (f" (yielding to {to})" if to else ""))
        if said:
            parts.append(f"t = {entry['t']}: " + ", ".join(said))
    if not parts:
        return lines + ["why: every aircraft flies its nominal direction inside the cycle"]
    return lines + ["why: every lap, these deviations from the nominal directions close the cycle:"] + ["  " + p for p in parts]


def _check(doc: Any) -> None:  # pragma: no cover - defensive, used by the CLI
    if not isinstance(doc, dict) or "decisions" not in doc:
        raise TraceError("trace has no decisions")
