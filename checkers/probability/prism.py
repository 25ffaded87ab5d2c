"""One configuration's DTMC under random delays in the PRISM language (``export-model --format prism``).

Written from the same chain every probability engine reads
(:func:`checkers.probability.chain.compiled_chain` / ``reference_chain``), so PRISM or
Storm run on the file compute what ``check-probability`` computes.  The model is meant
to be read: its variables are the state itself (time, each aircraft's vertex and
heading, how the run ended), each command is one state of the chain with the resolver's
decided moves in a comment, and each probabilistic branch is a set of delayed aircraft
with its probability written in ``p``.  Branches that reach the same state are merged
(their probabilities added: PRISM would add them too).  Labels: ``"los"``, ``"fuel"``,
``"safe"``.  There is one initial state and no undefined constant, unless ``p`` is left
undefined (the parametric model).
"""

from __future__ import annotations

from collections import Counter, defaultdict
from fractions import Fraction

from models.lattice import Lattice

from checkers.probability.chain import FUEL, LOS, SAFE_END, Chain

__all__ = ["prism_model", "HEADINGS"]

HEADINGS = ("E", "NE", "NW", "W", "SW", "SE")
#: A decided move's name: a heading, or ``hold`` (SPEC §11, move 6).
MOVES = (*HEADINGS, "hold")
_END = {LOS: 1, SAFE_END: 2, FUEL: 3}


def _weight(k: int, m: int) -> str:
    """``p^k (1-p)^(m-k)`` in PRISM syntax."""
    parts = []
    if k:
        parts.append("p" if k == 1 else f"pow(p,{k})")
    if m - k:
        parts.append("(1-p)" if m - k == 1 else f"pow(1-p,{m - k})")
    return "*".join(parts) or "1"


def _probability(counts: Counter, m: int) -> str:
    terms = []
    for k in sorted(counts):
        w = _weight(k, m)
        terms.append(w if counts[k] == 1 else f"{counts[k]}*{w}")
    return " + ".join(terms) if len(terms) == 1 else "(" + " + ".join(terms) + ")"


def _LOST_TEXT(equipped) -> list[str]:
    """The header of a lost-round model (SPEC §13)."""
    return [f"// Aircraft {', '.join(map(str, equipped)) or 'none'} are equipped (they negotiate); the others follow the "
            "implicit rules.",
            "// In every step t -> t+1 with t < F each equipped airborne aircraft loses its coordination round with",
            "// probability p, independently: it then decides, and is treated, as unequipped for that step.  The",
            "// moves written beside each command are the decisions with no round lost; each branch is decided anew."]


def prism_model(chain: Chain, p: Fraction | None, *, lattice: Lattice, index: int | None, resolver_name: str,
                command: str) -> str:
    """The PRISM text of ``chain`` with the delay probability ``p`` as a constant.

    ``p = None``: ``p`` is an undefined constant (a parametric DTMC: Storm's
    ``build_model[RationalFunction]``, ``check-probability --engine storm --parametric``).

    Complexity: linear in the chain's branches.
    """
    sc = chain.scenario
    n, V, F = sc.n, lattice.size, chain.fuel
    coords = lattice.coords

    def where(v: int) -> str:
        return "landed" if v < 0 else f"({coords[v][0]},{coords[v][1]})"

    planned = chain.progress is not None  # plan-following: each aircraft's progress is state too
    what = "delayed" if chain.equipped is None else "(equipped and) cut off from its coordination round"
    late_word = "late" if chain.equipped is None else "lost"

    def values(s: int | None, end: int = 0) -> list[tuple[str, int]]:
        if s is None:  # an absorbing outcome: every other variable to a fixed value, so each is one state
            out = [("end", end), ("t", 0)] + [(f"{x}{k}", -1) for k in range(n) for x in "xh"]
            return out + ([(f"c{k}", 0) for k in range(n)] if planned else [])
        out = [("t", int(chain.t[s]))]
        for k in range(n):
            out += [(f"x{k}", int(chain.positions[s, k])), (f"h{k}", int(chain.headings[s, k]))]
            if planned:
                out.append((f"c{k}", int(chain.progress[s, k])))
        return out

    def assign(s: int | None, end: int = 0) -> str:
        return " & ".join(f"({name}'={value})" for name, value in values(s, end))

    def guard(s: int) -> str:
        return " & ".join(["end=0"] + [f"{name}={value}" for name, value in values(s)])

    out = [
        f"// {command}",
        "// aam-verify: one traffic configuration under random delays (SPEC §10, \"Probabilistic\"), as a DTMC.",
        f"// Configuration {index if index is not None else '(given)'} of N = {n} on {lattice.spec} ({V} vertices), "
        f"resolver {resolver_name}, fuel F = {F}:",
    ]
    for k in range(n):
        o, d = sc.origins[k], sc.destinations[k]
        out.append(f"//   aircraft {k}: {where(o)} -> {where(d)}, priority {sc.priorities[k]} (vertex {o} -> {d})")
    out += [
        *(_LOST_TEXT(chain.equipped) if chain.equipped is not None else [
            "// In every step t -> t+1 with t < F each airborne aircraft is a step late with probability p,",
            "// independently: it stays on its vertex and keeps its heading.  The others fly the move their",
            "// resolver decided from the state at t (written beside each command)."]),
        "// The run ends at the first",
        "// loss of separation, when every aircraft has landed, or at t = F with someone airborne (fuel emergency).",
        f"// {chain.states:,} states of the chain (merged on (t, state)) + 3 absorbing ones; {chain.branches:,} "
        "delay branches.",
        "// Check:  P=? [F \"los\"]   and   P=? [F \"fuel\"]",
        "",
        "dtmc",
        "",
        (f"const double p = {p.numerator}/{p.denominator}; // probability that an airborne aircraft is {what} in a step"
         if p is not None else
         f"const double p; // undefined (a parameter): the probability that an airborne aircraft is {what} in a step"),
        "",
        "module traffic",
        "  // end: 0 flying, 1 loss of separation, 2 all landed, 3 fuel emergency (1-3 absorbing)",
        "  end : [0..3] init 0;",
        f"  // t: the time step, 0..F-1 while flying (F = {F})",
        f"  t : [0..{F}] init 0;",
    ]
    for k in range(n):
        out.append(f"  // x{k}, h{k}: aircraft {k}'s vertex id (-1 once landed) and heading 0..5 = "
                   f"{' '.join(HEADINGS)} (-1 once landed)")
        out.append(f"  x{k} : [-1..{V - 1}] init {int(chain.positions[0, k])};")
        out.append(f"  h{k} : [-1..5] init {int(chain.headings[0, k])};")
        if planned:
            out.append(f"  // c{k}: aircraft {k}'s progress along its plan (its undelayed steps so far; the plan's "
                       f"c{k}-th move is its next)")
            out.append(f"  c{k} : [0..{F}] init 0;")
    out.append("  // vertex ids: " + ", ".join(f"{v}={where(v)}" for v in range(V)))
    out.append("")
    for s in range(chain.states):
        air = chain.airborne(s)
        # 2^m branches: m airborne aircraft (delays) or m airborne equipped ones (lost rounds, SPEC §13)
        m = (int(chain.first[s + 1]) - int(chain.first[s])).bit_length() - 1
        decided = "; ".join(f"a{k} at {where(int(chain.positions[s, k]))} heading {HEADINGS[int(chain.headings[s, k])]} "
                            f"decides {MOVES[int(chain.moves[s, k])]}" for k in air)
        out.append(f"  // state {s}, t={int(chain.t[s])}: {decided}")
        targets: dict[int, Counter] = defaultdict(Counter)
        late: dict[int, list] = defaultdict(list)
        for e in range(int(chain.first[s]), int(chain.first[s + 1])):
            c = int(chain.child[e])
            delayed = chain.delayed(s, e)
            targets[c][len(delayed)] += 1
            late[c].append("{" + ",".join(f"a{k}" for k in delayed) + "}")
        names = {LOS: "loss of separation", SAFE_END: "all landed", FUEL: "fuel emergency"}
        branches, notes = [], []
        for c in sorted(targets, key=lambda c: (c < 0, c)):
            branches.append(f"{_probability(targets[c], m)} : {assign(None, _END[c]) if c < 0 else assign(c)}")
            notes.append(f"{late_word} {' or '.join(late[c])} -> {names[c] if c < 0 else f'state {c}'}")
        out.append("  //   " + "; ".join(notes))
        out.append(f"  [] {guard(s)} ->\n      " + "\n    + ".join(branches) + ";")
    out += [
        "  // the three outcomes are absorbing",
        "  [] end>0 -> true;",
        "endmodule",
        "",
        'label "los" = end=1;   // loss of separation',
        'label "safe" = end=2;  // every aircraft landed within the fuel',
        'label "fuel" = end=3;  // fuel emergency: someone airborne at t = F',
        "",
    ]
    return "\n".join(out)
