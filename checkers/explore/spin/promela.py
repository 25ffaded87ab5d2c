"""The implicit resolver's transition system written out in Promela (SPEC §3-§5).

One model, two checks, chosen with the C preprocessor that SPIN runs on every model:

* **safety** (default): the state holds the time ``t``; a loss of separation and a fuel
  emergency (someone airborne at ``t = FUEL``) are assertions.  An assertion violation is
  exactly a configuration the explorer classifies ``loss_of_separation`` or
  ``fuel_emergency``;
* **livelock** (``spin -DLIVELOCK``): no time in the state, no fuel; the run continues
  until everyone has landed or two aircraft lose separation.  The decision is a
  function of the state, so any cycle of the state graph is a repeated collective
  state: a *non-progress cycle* (``gcc -DNP``, ``pan -l``) is a livelock (SPEC §8).

Everything is generated from the project's single sources of truth: the lattice's
neighbour table, :func:`models.navigation.nav_table`, :func:`models.navigation.initial_table`,
the :class:`~resolvers.rules.RightOfWay` fields and :class:`models.traffic.ConfigurationSpace`.
Nothing here re-derives a rule; the step is :func:`resolvers.implicit.implicit_decision`
transcribed (nominal moves, conflicts, angles, head-on, give-way turn, re-choice, fallback),
followed by :func:`models.dynamics.step` (move, separation, landing) and the fuel rule.

The replay of a trail (``spin -t``) prints one ``CONFIGURATION`` line and one ``STEP``
line per time step; :mod:`checkers.explore.spin.trail` reads them back.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from models.disturbance import Delays, NonCompliance
from models.errors import OptionError
from models.lattice import DIRECTION_NAMES, NO_VERTEX, Lattice
from models.navigation import initial_table, nav_table
from models.traffic import Configuration, ConfigurationSpace
from resolvers.rules import FOLLOW_GIVE_WAY, HOLD_OPTIONS, STAND_ON, RightOfWay

__all__ = ["LIVELOCK_MACRO", "NONE", "PER_CONFIGURATION_MACRO", "REPORT_MACRO", "PromelaModel", "promela_model"]

#: The "no vertex" byte (off the lattice, or landed); Promela bytes are 0..255.
NONE = 255
#: The preprocessor symbol that selects the livelock check.
LIVELOCK_MACRO = "LIVELOCK"
#: The preprocessor symbol that keeps configurations apart (for counting violations).
PER_CONFIGURATION_MACRO = "PER_CONFIGURATION"
#: The preprocessor symbol that prints a ``VIOLATION`` line (with the plans) at every
#: loss of separation and fuel emergency, for pan's printing search (``-DPRINTF``).
REPORT_MACRO = "REPORT_VIOLATIONS"
#: Statements per d_step when filling a table (SPIN bounds a d_step's length).
_TABLE_CHUNK = 1200


@dataclass(frozen=True, kw_only=True)
class PromelaModel:
    """A generated model and what it was generated from."""

    text: str
    lattice: Lattice
    n: int
    rules: RightOfWay
    fuel: int
    min_len: int
    #: The configurations the initial choice ranges over (canonical indices, ascending),
    #: or ``None`` for all of them.
    indices: tuple[int, ...] | None
    #: How many configurations the initial choice ranges over.
    configurations: int
    #: The disturbance encoded (SPEC §10): ``None`` (a perfect world),
    #: :class:`models.disturbance.Delays` or :class:`models.disturbance.NonCompliance`.
    disturbance: object = None


def promela_model(
    *,
    lattice: Lattice,
    n: int,
    rules: RightOfWay,
    fuel: int,
    min_len: int = 4,
    indices: Sequence[int] | None = None,
    command: str | None = None,
    disturbance: Delays | NonCompliance | None = None,
) -> PromelaModel:
    """The Promela model of ``n`` aircraft under ``rules`` on ``lattice``.

    ``indices`` restricts the initial choice to those configurations (one, or a sample:
    one branch each); ``None`` chooses among all of them structurally (one branch per
    flight plan and aircraft).  ``command`` is written into the header (how the file was
    made).  ``disturbance`` (SPEC §10) adds nondeterminism: with :class:`Delays` a budget
    counter ``left`` and, before every step, an ``if :: delay :: no delay fi`` choice per
    airborne aircraft while ``left > 0``; with :class:`NonCompliance` a ``rogue`` aircraft
    (fixed, or chosen nondeterministically at the start for ``any``) that flies its
    nominal move.  Disturbed models have the safety check only (no livelock split under
    disturbances, SPEC §10).  Complexity: :math:`O(36·V^2)` lines of
    table set-up, :math:`O(N·P)` lines of initial choice for ``P`` flight plans.

    Raises
    ------
    OptionError
        For rules with ``lookahead = 2`` (not encoded), more than 254 vertices (a vertex
        is a byte), or a fuel above 254 (the time is a byte).
    ConfigurationError
        For an ``n`` the lattice cannot hold or an index out of range.
    """
    if rules.lookahead != 1:
        raise OptionError("the Promela model encodes lookahead = 1 only; rules with lookahead = 2 are not supported")
    if lattice.size >= NONE:
        raise OptionError(f"the Promela model holds a vertex in a byte: at most {NONE - 1} vertices, not {lattice.size}")
    if not 1 <= fuel < NONE:
        raise OptionError(f"the Promela model holds the time in a byte: fuel must be in 1..{NONE - 1}, not {fuel}")
    if isinstance(disturbance, Delays) and disturbance.budget >= NONE:
        raise OptionError(f"the Promela model holds the delay budget in a byte: at most {NONE - 1}")
    if isinstance(disturbance, NonCompliance) and disturbance.aircraft is not None and disturbance.aircraft >= n:
        raise OptionError(f"non-compliant aircraft {disturbance.aircraft} is not one of the {n} aircraft")
    space = ConfigurationSpace(lattice, n, min_len=min_len)
    if indices is not None:
        indices = tuple(sorted({int(i) for i in indices}))
        if not indices:
            raise OptionError("the Promela model needs at least one configuration")
    chosen = None if indices is None else [space.unrank(i) for i in indices]
    tables = _tables(lattice=lattice, rules=rules)
    choice = _choice(space=space, chosen=chosen)
    parts = [
        _header(lattice=lattice, n=n, rules=rules, fuel=fuel, min_len=min_len, indices=indices, count=len(space),
                command=command),
        _constants(lattice=lattice, n=n, rules=rules, fuel=fuel),
        _disturbance_constants(n, disturbance),
        _state(n),
        tables[0],
        _decision(n),
        _step(n),
        choice[0],
        _process(n, tables=tables[1] + choice[2], choice=choice[1]),
    ]
    return PromelaModel(
        text="\n".join(parts),
        lattice=lattice,
        n=n,
        rules=rules,
        fuel=fuel,
        min_len=min_len,
        indices=indices,
        configurations=len(space) if indices is None else len(indices),
        disturbance=disturbance,
    )


# -- sections -------------------------------------------------------------------------


def _header(*, lattice, n, rules, fuel, min_len, indices, count, command) -> str:
    if indices is None:
        which = f"all {count:,} configurations (nondeterministic initial choice)"
    elif len(indices) == 1:
        which = f"configuration {indices[0]} only (of {count:,})"
    else:
        which = f"{len(indices):,} of the {count:,} configurations (nondeterministic initial choice)"
    made = f" * Made by: {command}\n" if command else ""
    return f"""\
/*
 * aam-verify: the implicit resolver (DAA right-of-way rules, SPEC §5) in Promela.
 *
 * Lattice {lattice.spec} ({lattice.size} vertices), N = {n} aircraft, fuel {fuel},
 * flight plans of at least {min_len} edges, rules "{rules.name}", {which}.
{made} *
 * Two checks of one model (SPIN runs the C preprocessor on it):
 *   safety, loss of separation and fuel emergency as assertions:
 *     spin -a model.pml && gcc -O2 -DSAFETY -o pan pan.c && ./pan
 *   livelock as a non-progress cycle (no time, no fuel in the state):
 *     spin -D{LIVELOCK_MACRO} -a model.pml && gcc -O2 -DNP -o pan pan.c && ./pan -l
 *   replay a trail:  spin -t model.pml   (add -D{LIVELOCK_MACRO} for a livelock trail)
 *   count violating configurations: add -D{PER_CONFIGURATION_MACRO} to spin and -c0 to pan
 *     (configurations then share no state: more states, one error per configuration)
 *
 * Generated from the same data as every other encoding of the project: the lattice,
 * models/navigation.py (navigation tables), resolvers/rules.py (the RightOfWay table)
 * and models/traffic.py (configurations in canonical order).  Edit the rules file and
 * regenerate rather than editing this file.
 */
"""


def _constants(*, lattice: Lattice, n: int, rules: RightOfWay, fuel: int) -> str:
    dirs = ", ".join(f"{d} {name}" for d, name in enumerate(DIRECTION_NAMES))
    angles = []
    for step in range(6):
        action = rules.action(step) if step else STAND_ON
        note = " (same heading: never a conflict)" if step == 0 else ""
        angles.append(f"    ACTION[{step}] = {action.upper()};   /* θ = {60 * step:3d}°{note} */")
    head_on = []
    for d in range(6):
        gives = d in rules.head_on_give_way
        head_on.append(f"    HEAD_ON_GIVES_WAY[{d}] = {int(gives)};   "
                       f"/* heading {60 * d:3d}° {DIRECTION_NAMES[d]}: {'gives way' if gives else 'stands on'} */")
    rechoice = [f"    RECHOICE[{k}] = {s % 6};   /* {_turn_text(s)} */" for k, s in enumerate(rules.rechoice)]
    fallback = [f"    FALLBACK[{k}] = {s % 6};   /* {_turn_text(s)} */" for k, s in enumerate(rules.fallback)]
    return f"""\
/* ---- Constants ------------------------------------------------------------------ */

#define N        {n}        /* aircraft; aircraft k flies the k-th plan, priority k (0 highest) */
#define V        {lattice.size}       /* vertices, ids 0..V-1 sorted by (r, q) */
#define NONE     {NONE}      /* no vertex: a move off the lattice, or a landed aircraft */
#define FUEL     {fuel}       /* edges an aircraft may fly */

/* Directions d = 0..5, heading 60·d degrees counter-clockwise from East: {dirs}.
 * A turn by s steps is (d + s) % 6; right 60° is s = 5, left 60° is s = 1. */

/* Right-of-way table "{rules.name}": ownship's action by the angle of conflict
 * θ = 60·((a_j − a_i) mod 6), the intruder's nominal direction relative to ownship's. */
#define STAND_ON 0
#define GIVE_WAY 1
#define HEAD_ON  2   /* give way iff ownship's \
{'nominal direction' if rules.head_on_reference == 'nominal' else 'last-flown heading'} is in HEAD_ON_GIVES_WAY */
#define HEAD_ON_BY_HEADING {int(rules.head_on_reference == 'heading')}   /* 0: judge head-on by the nominal direction a_i, 1: by the heading h_i */
#define GIVE_WAY_TURN {rules.give_way_turn % 6}   /* the first-order give-way move: {_turn_text(rules.give_way_turn)} of a_i */
#define RECHOICE_LEN  {len(rules.rechoice)}   /* alternatives when the give-way move is blocked */
#define FALLBACK_LEN  {len(rules.fallback)}   /* last resort when nothing is free and the give-way move leaves the lattice */
#define NO_FOLLOWING  {int(rules.following == FOLLOW_GIVE_WAY)}   /* SPEC §5 option "no following": a follower gives way, \
a give-way candidate entering an occupied vertex is blocked */
#define HOLD_OPTION   {HOLD_OPTIONS.index(rules.hold)}   /* SPEC §11 holds ({rules.hold}): 0 never, 1 fallback (no free \
re-choice: hold), 2 give_way (m1 is a hold) */
#define HOLD          6   /* the hold move: the aircraft stays on its vertex and keeps its heading */

hidden byte ACTION[6];
hidden byte HEAD_ON_GIVES_WAY[6];
hidden byte RECHOICE[{max(1, len(rules.rechoice))}];   /* at least one entry: Promela has no empty arrays */
hidden byte FALLBACK[FALLBACK_LEN];

inline init_rules() {{
{chr(10).join(angles)}
{chr(10).join(head_on)}
{chr(10).join(rechoice)}
{chr(10).join(fallback)}
}}
"""


def _turn_text(steps: int) -> str:
    if steps == 0:
        return "straight on"
    if steps in (3, -3):
        return "180°"
    side = "left" if steps > 0 else "right"
    return f"{side} {60 * abs(steps)}°"


def _state(n: int) -> str:
    return f"""\
/* ---- The state ------------------------------------------------------------------ *
 * The collective state of SPEC §5 (who is airborne, where, heading where) plus the
 * destinations; a landed aircraft is (NONE, 0, NONE) so that equal collective states
 * are equal state vectors.  Everything "hidden" is scratch or a constant table and is
 * not part of the state vector. */

byte pos[N];      /* vertex, NONE once landed */
byte head[N];     /* direction of the edge last flown (at t = 0: the first nominal move) */
byte dest[N];     /* destination vertex, NONE once landed */
bit  lost;        /* the last step lost separation (ends the run) */
#ifndef {LIVELOCK_MACRO}
byte t;           /* time; the fuel rule needs it (the livelock check leaves it out) */
#endif
#ifdef {PER_CONFIGURATION_MACRO}
byte origin[N];   /* the flight plans, kept all run long: no state is shared between */
byte goal[N];     /* configurations, so pan -c0 counts one error per violating one (costs states) */
#endif
bit  late[N];     /* delayed in the coming step (SPEC §10); always 0 between steps */
#ifdef DELAYS
byte left;        /* delays left of the budget */
#endif
#ifdef NONCOMPLIANCE
byte rogue;       /* the non-compliant aircraft */
#endif
hidden byte clock;  /* time for the printed trail only (not in the state) */
hidden byte fuel_emergency;  /* scratch of the fuel assertion (safety check only) */

#define AIRBORNE(k) (pos[k] != NONE)
#define ANY_AIRBORNE ({' || '.join(f'AIRBORNE({k})' for k in range(n))})
/* The run goes on while someone is airborne and separation holds (and, in the safety
 * check, fuel remains: the step that empties it is the last one). */
#ifndef {LIVELOCK_MACRO}
#define RUNNING (ANY_AIRBORNE && !lost && t < FUEL && PLANS_READ)
#else
#define RUNNING (ANY_AIRBORNE && !lost && PLANS_READ)
#endif
#ifdef {PER_CONFIGURATION_MACRO}
/* Always true; it reads the plans in every step so that SPIN's dead-variable
 * elimination keeps them in the state. */
#define PLANS_READ ({' + '.join(f'origin[{k}] + goal[{k}]' for k in range(n))} >= 0)
#else
#define PLANS_READ true
#endif

/* Moves p_i -> u_i and p_j -> u_j conflict: same arrival vertex, or a swap along an
 * edge.  A move off the lattice (NONE) conflicts with nothing (models.dynamics.pair_conflict). */
#define CONFLICT(pi, ui, pj, uj) ((ui) != NONE && (uj) != NONE && ((ui) == (uj) || ((ui) == (pj) && (uj) == (pi))))

/* Ownship (nominal direction own, heading hd) gives way to an intruder flying intr. */
#define ANGLE(own, intr) (((intr) + 6 - (own)) % 6)
#define HEAD_ON_REF(own, hd) (HEAD_ON_BY_HEADING -> (hd) : (own))
#define GIVES_WAY(own, intr, hd) (ACTION[ANGLE(own, intr)] == GIVE_WAY || \\
                                  (ACTION[ANGLE(own, intr)] == HEAD_ON && HEAD_ON_GIVES_WAY[HEAD_ON_REF(own, hd)]))
"""


def _tables(*, lattice: Lattice, rules: RightOfWay) -> tuple[str, str]:
    """The lattice and navigation tables: declarations, and the statements that fill them."""
    V = lattice.size
    nav = nav_table(lattice)
    nb_lines = []
    for v in range(V):
        row = " ".join(f"NEIGHBOUR[{v * 6 + d}] = {_byte(lattice.neighbours[v * 6 + d])};" for d in range(6))
        nb_lines.append(f"        {row}   /* {v}: {lattice.coords[v]} */")
    nav_lines = []
    for p in range(V):
        # One d_step per vertex: SPIN bounds the length of a d_step sequence.
        nav_lines.append(f"    d_step {{   /* from vertex {p} {lattice.coords[p]}: one line per heading h */")
        for h in range(6):
            base = (p * 6 + h) * V
            # Zero (East) entries and the diagonal are left at Promela's initial 0.
            row = " ".join(f"NAV[{base + d}] = {nav[base + d]};" for d in range(V) if nav[base + d] > 0)
            nav_lines.append(f"        /* h = {h} {DIRECTION_NAMES[h]} */ {row}")
        nav_lines.append("    };")
    decls = """\
/* ---- The lattice and navigation (models/lattice.py, models/navigation.py) -------- *
 * Filled at the start of the process (Promela has no array initialisers; SPIN bounds
 * the length of an inline, so the statements are written into the process itself). */

hidden byte NEIGHBOUR[V * 6];   /* NEIGHBOUR[v * 6 + d]: vertex one edge from v in direction d, or NONE */
hidden byte NAV[V * 6 * V];     /* NAV[(p * 6 + h) * V + dest]: the nominal move nav(p, h, dest) of SPEC §4;
                                   entries not set are 0 (East) */
"""
    code = (
        "    /* The lattice: NEIGHBOUR[v * 6 + d] for d = E, NE, NW, W, SW, SE. */\n"
        "    d_step {\n" + "\n".join(nb_lines) + "\n    };\n"
        "    /* Navigation: NAV[(p * 6 + h) * V + dest]. */\n" + "\n".join(nav_lines) + "\n"
    )
    return decls, code


def _byte(v: int) -> int:
    return NONE if v == NO_VERTEX else v


def _decision(n: int) -> str:
    return """\
/* ---- The implicit decision (resolvers/implicit.py, SPEC §5) --------------------- */

hidden byte i, j, s, d, u;
hidden byte nominal[N];        /* a: nominal direction */
hidden byte target[N];         /* vertex the nominal move reaches (NONE if landed) */
hidden byte give[N];           /* i is in G: gives way in at least one conflict */
hidden byte first[N];          /* m1: first-order move */
hidden byte first_target[N];   /* vertex m1 reaches, NONE if off the lattice or landed */
hidden byte move[N];           /* final move */
hidden byte blocked, found, clash;

inline decide() {
    /* 1. Nominal moves. */
    for (i : 0 .. N - 1) {
        give[i] = 0;
        if
        :: AIRBORNE(i) ->
            nominal[i] = NAV[(pos[i] * 6 + head[i]) * V + dest[i]];
            target[i] = NEIGHBOUR[pos[i] * 6 + nominal[i]]
        :: else ->
            nominal[i] = 0; target[i] = NONE
        fi
    }
    /* 2-3. Conflicts of nominal moves, judged by the right-of-way table from both sides. */
    for (i : 0 .. N - 2) {
        for (j : i + 1 .. N - 1) {
            if
            :: AIRBORNE(i) && AIRBORNE(j) && CONFLICT(pos[i], target[i], pos[j], target[j]) ->
                if
                :: GIVES_WAY(nominal[i], nominal[j], head[i]) -> give[i] = 1
                :: else -> skip
                fi;
                if
                :: GIVES_WAY(nominal[j], nominal[i], head[j]) -> give[j] = 1
                :: else -> skip
                fi
            :: else -> skip
            fi
        }
    }
    /* No following (SPEC §5 option): the follower of a pair that does not swap gives way. */
    for (i : 0 .. N - 1) {
        for (j : 0 .. N - 1) {
            if
            :: NO_FOLLOWING && i != j && AIRBORNE(i) && AIRBORNE(j) && target[i] == pos[j] && target[j] != pos[i] ->
                give[i] = 1
            :: else -> skip
            fi
        }
    }
    /* 4. First-order moves m1: the give-way turn for G, the nominal move otherwise. */
    for (i : 0 .. N - 1) {
        if
        :: give[i] && HOLD_OPTION == 2 -> first[i] = HOLD   /* give way by holding (SPEC §11) */
        :: give[i] && HOLD_OPTION != 2 -> first[i] = (nominal[i] + GIVE_WAY_TURN) % 6
        :: else -> first[i] = nominal[i]
        fi;
        if
        :: AIRBORNE(i) && first[i] == HOLD -> first_target[i] = pos[i]   /* a hold's target: its own vertex */
        :: AIRBORNE(i) && first[i] != HOLD -> first_target[i] = NEIGHBOUR[pos[i] * 6 + first[i]]
        :: else -> first_target[i] = NONE
        fi;
        move[i] = first[i]
    }
    /* 5. An aircraft of G keeps m1 unless it leaves the lattice or conflicts with the
     *    m1 of an aircraft that does not give way or has higher priority (lower index);
     *    then the first re-choice free of every other m1; if none, m1 if it is in the
     *    lattice, else the first fallback in the lattice.  Others are judged by m1 only. */
    for (i : 0 .. N - 1) {
        if
        :: give[i] ->
            blocked = (first_target[i] == NONE);
            for (j : 0 .. N - 1) {
                if
                :: j != i && AIRBORNE(j) && (((!give[j] || j < i) &&
                   CONFLICT(pos[i], first_target[i], pos[j], first_target[j])) ||
                   (NO_FOLLOWING && first_target[i] == pos[j])) -> blocked = 1
                :: else -> skip
                fi
            }
            if
            :: blocked ->
                found = 0;
                for (s : 0 .. RECHOICE_LEN - 1) {
                    if
                    :: !found ->
                        d = (nominal[i] + RECHOICE[s]) % 6;
                        u = NEIGHBOUR[pos[i] * 6 + d];
                        clash = (u == NONE);
                        for (j : 0 .. N - 1) {
                            if
                            :: j != i && AIRBORNE(j) && (CONFLICT(pos[i], u, pos[j], first_target[j]) ||
                               (NO_FOLLOWING && u == pos[j])) -> clash = 1
                            :: else -> skip
                            fi
                        }
                        if
                        :: !clash -> move[i] = d; found = 1
                        :: else -> skip
                        fi
                    :: else -> skip
                    fi
                }
                if
                :: !found && HOLD_OPTION != 0 -> move[i] = HOLD   /* SPEC §11: neither m1 nor the fallback list */
                :: !found && HOLD_OPTION == 0 && first_target[i] == NONE ->
                    for (s : 0 .. FALLBACK_LEN - 1) {
                        if
                        :: !found ->
                            d = (nominal[i] + FALLBACK[s]) % 6;
                            if
                            :: NEIGHBOUR[pos[i] * 6 + d] != NONE -> move[i] = d; found = 1
                            :: else -> skip
                            fi
                        :: else -> skip
                        fi
                    }
                :: else -> skip   /* keep m1 */
                fi
            :: else -> skip       /* m1 is free */
            fi
        :: else -> skip
        fi
    }
}
"""


def _step(n: int) -> str:
    fields = " ".join(["%d %d"] * n)
    arrivals = ", ".join(f"arrive[{k}], arrive_head[{k}]" for k in range(n))
    return f"""\
/* ---- One synchronous step t -> t+1 (models/dynamics.py step, SPEC §3) ---------- */

hidden byte arrive[N];        /* vertex at t+1 before landing (NONE if landed before) */
hidden byte arrive_head[N];

inline fly() {{
    decide();
#ifdef NONCOMPLIANCE
    /* The non-compliant aircraft flies its nominal move; the others decided as if it complied. */
    if
    :: AIRBORNE(rogue) -> move[rogue] = nominal[rogue]
    :: else -> skip
    fi;
#endif
    for (i : 0 .. N - 1) {{
        if
        :: AIRBORNE(i) && !late[i] && move[i] != HOLD -> arrive[i] = NEIGHBOUR[pos[i] * 6 + move[i]]; arrive_head[i] = move[i]
        /* delayed or holding: stays, keeps its heading */
        :: AIRBORNE(i) && (late[i] || move[i] == HOLD) -> arrive[i] = pos[i]; arrive_head[i] = head[i]
        :: else -> arrive[i] = NONE; arrive_head[i] = NONE
        fi
    }}
    /* Separation: same vertex at t+1 (a landing aircraft counts), or a swap. */
    lost = 0;
    for (i : 0 .. N - 2) {{
        for (j : i + 1 .. N - 1) {{
            if
            :: arrive[i] != NONE && arrive[j] != NONE &&
               (arrive[i] == arrive[j] || (arrive[i] == pos[j] && arrive[j] == pos[i])) -> lost = 1
            :: else -> skip
            fi
        }}
    }}
    clock++;
    printf("STEP %d {fields}\\n", clock, {arrivals});
    /* Landing: an aircraft at its destination leaves the airspace. */
    for (i : 0 .. N - 1) {{
        if
        :: arrive[i] != NONE && arrive[i] == dest[i] -> pos[i] = NONE; head[i] = 0; dest[i] = NONE
        :: arrive[i] != NONE && arrive[i] != dest[i] -> pos[i] = arrive[i]; head[i] = arrive_head[i]
        :: else -> skip
        fi;
        late[i] = 0   /* a delay lasts one step; 0 between steps keeps states canonical */
    }}
#ifndef {LIVELOCK_MACRO}
    t++
#else
    skip   /* a d_step must not end on the exit of a loop */
#endif
}}
"""


def _choice(*, space: ConfigurationSpace, chosen: list[Configuration] | None) -> tuple[str, str, str]:
    """The initial choice: its comment and declarations, its statements, and the
    statements filling its tables (both for the process)."""
    lat = space.lattice
    V = lat.size
    init = initial_table(lat)
    n = space.n

    def take(k: int, plan) -> str:
        o, d = plan.origin, plan.destination
        h = init[o * V + d]
        return (
            f"pos[{k}] = {o}; dest[{k}] = {d}; head[{k}] = {h}"
            f"   /* {lat.coords[o]} -> {lat.coords[d]}, first move {DIRECTION_NAMES[h]} */"
        )

    if chosen is not None and len(chosen) == 1:
        (conf,) = chosen
        body = ";\n".join(f"        {take(k, p)}" for k, p in enumerate(conf.plans))
        return f"/* ---- The configuration: {conf.index} only {'-' * 50} */\n", body + ";\n", ""
    if chosen is not None:
        # A table of plan numbers (K x N) and a counter that stops nondeterministically:
        # one path per configuration, and C code that grows with K only by table entries
        # (one if-branch per configuration compiles a hundred times slower).
        plan_ids = {plan: i for i, plan in enumerate(space.plans)}
        K = len(chosen)
        rows = []
        for c0 in range(0, K, _TABLE_CHUNK // n):
            part = chosen[c0 : c0 + _TABLE_CHUNK // n]
            cells = "\n".join(
                f"        /* {conf.index} */ " + " ".join(
                    f"LISTED[{(c0 + r) * n + k}] = {plan_ids[p]};" for k, p in enumerate(conf.plans))
                for r, conf in enumerate(part)
            )
            rows.append(f"    d_step {{\n{cells}\n    }};")
        plans = "\n".join(
            f"        PLAN_ORIGIN[{i}] = {p.origin}; PLAN_DEST[{i}] = {p.destination}; PLAN_HEAD[{i}] = {init[p.origin * V + p.destination]};"
            f"   /* {lat.coords[p.origin]} -> {lat.coords[p.destination]} */"
            for i, p in enumerate(space.plans)
        )
        head = f"""\
/* ---- The configurations: {K:,} given by index ---------------------------------- *
 * LISTED[c * N + k] is the plan of aircraft k in the c-th listed configuration; the
 * initial choice picks c nondeterministically. */

#define LISTED_COUNT {K}
#define PLANS {len(space.plans)}
hidden byte PLAN_ORIGIN[PLANS];
hidden byte PLAN_DEST[PLANS];
hidden byte PLAN_HEAD[PLANS];   /* the first nominal move (models/navigation.py initial_table) */
hidden {'byte' if len(space.plans) < 256 else 'short'} LISTED[LISTED_COUNT * N];
int listed;   /* the listed configuration chosen; reset to 0 after the choice */
"""
        fill = "    d_step {\n" + plans + "\n    };\n" + "\n".join(rows) + "\n"
        code = """\
        listed = 0;
        do
        :: listed < LISTED_COUNT - 1 -> listed++
        :: break
        od;
        for (i : 0 .. N - 1) {
            pos[i] = PLAN_ORIGIN[LISTED[listed * N + i]];
            dest[i] = PLAN_DEST[LISTED[listed * N + i]];
            head[i] = PLAN_HEAD[LISTED[listed * N + i]]
        };
        listed = 0;
"""
        return head, code, fill
    G = len(space.groups)
    blocks = []
    for k in range(n):
        branches = []
        # Aircraft k's plan comes from origin group g with k <= g <= G - N + k, so that
        # every choice can be completed (no dead end in the initial choice), and from a
        # later group than aircraft k-1's: plans sorted by origin, origins distinct.
        for g in range(k, G - n + k + 1):
            guard = "true" if k == 0 else f"group < {g}"
            for plan in space.groups[g]:
                branches.append(f"        :: {guard} -> {take(k, plan)}; group = {g}")
        blocks.append(f"        /* aircraft {k} */\n        if\n" + "\n".join(branches) + "\n        fi;")
    head = f"""\
/* ---- The configurations: every set of N plans with distinct origins, each once --- *
 * Plans in canonical order (origin id, destination id); aircraft k takes a plan from a
 * later origin group than aircraft k-1 (SPEC §2), so each configuration is chosen by
 * exactly one path.  {len(space):,} configurations. */

byte group;   /* origin group of the last plan chosen; reset to 0 after the choice */
"""
    return head, "\n".join(blocks) + "\n        group = 0;\n", ""


def _disturbance_constants(n: int, disturbance) -> str:
    """The ``#define`` lines selecting the disturbance (SPEC §10); empty for a perfect world."""
    if disturbance is None:
        return ""
    if isinstance(disturbance, Delays):
        return f"""\
/* ---- Disturbance: at most {disturbance.budget} delay(s) (SPEC §10) ------------------------------ *
 * Before every step each airborne aircraft is delayed or not, nondeterministically,
 * while delays are left: SPIN explores every schedule of at most BUDGET delays. */
#define DELAYS
#define BUDGET {disturbance.budget}
"""
    if isinstance(disturbance, NonCompliance):
        which = ("#define ROGUE_ANY   /* chosen nondeterministically at the start */" if disturbance.aircraft is None
                 else f"#define ROGUE {disturbance.aircraft}")
        return f"""\
/* ---- Disturbance: one non-compliant aircraft (SPEC §10) -------------------------- *
 * It flies its nominal move in every step; the others decide as if it complied. */
#define NONCOMPLIANCE
{which}
"""
    raise TypeError(f"not a disturbance: {disturbance!r}")


def _process(n: int, *, tables: str, choice: str) -> str:
    fields = " ".join(["%d %d"] * n)
    conf = ", ".join(f"pos[{k}], dest[{k}]" for k in range(n))
    plans = ", ".join(f"origin[{k}], goal[{k}]" for k in range(n))
    rogues = " ".join(f":: rogue = {k}" for k in range(n))
    starts = ", ".join(f"pos[{k}], head[{k}]" for k in range(n))
    return f"""\
/* ---- The airspace ---------------------------------------------------------------- */

active proctype airspace() {{
    d_step {{ init_rules() }};
{tables}    atomic {{   /* the initial choice: intermediate states are not stored */
{choice}#ifdef {PER_CONFIGURATION_MACRO}
        for (i : 0 .. N - 1) {{ origin[i] = pos[i]; goal[i] = dest[i] }};
#endif
        clock = 0;
#ifdef DELAYS
        left = BUDGET;
#endif
#ifdef NONCOMPLIANCE
#ifdef ROGUE_ANY
        if {rogues} fi;
#else
        rogue = ROGUE;
#endif
        printf("NONCOMPLIANT %d\\n", rogue);
#endif
        printf("CONFIGURATION {fields}\\n", {conf});
        printf("STEP 0 {fields}\\n", {starts})
    }};
    do
    :: RUNNING ->
#ifdef DELAYS
        atomic {{   /* SPEC §10: each airborne aircraft may be delayed while delays are left */
            for (i : 0 .. N - 1) {{
                if
                :: AIRBORNE(i) && left > 0 -> late[i] = 1; left--; printf("DELAY %d %d\\n", clock, i)
                :: true -> skip
                fi
            }}
        }};
#endif
        d_step {{   /* one step is one transition: no intermediate states */
            fly();
#ifndef {LIVELOCK_MACRO}
            fuel_emergency = (ANY_AIRBORNE && t >= FUEL);
#ifdef {REPORT_MACRO}
            if
            :: lost -> printf("VIOLATION loss_of_separation {fields}\\n", {plans})
            :: !lost && fuel_emergency -> printf("VIOLATION fuel_emergency {fields}\\n", {plans})
            :: else -> skip
            fi;
#endif
            assert(!lost);                /* loss of separation */
            assert(!fuel_emergency)       /* someone still airborne after FUEL steps */
#endif
        }}
    :: else -> break   /* everyone landed, or the run ended (after an assertion, or in the livelock check) */
    od
}}
"""
