"""The kernel's inputs: the lattice, navigation, rules and configuration space as arrays.

Every table is read from its one source of truth — :class:`models.lattice.Lattice`
(neighbours, distances), :mod:`models.navigation` (``nav_table``, ``initial_table``),
:meth:`resolvers.rules.RightOfWay.gives_way` and the manoeuvre fields, and
:class:`models.traffic.ConfigurationSpace` (plans, origin groups, completion counts) — so
a rules file, a ``para:`` lattice or a lattice with obstacles reaches the kernel unchanged.
Nothing about the paper's table or ``hex:2`` is written here.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from models.lattice import Lattice
from models.navigation import initial_table, nav_table
from models.state import HOLD
from models.traffic import ConfigurationSpace
from resolvers.rules import RightOfWay

__all__ = ["KernelTables", "build_tables", "MAX_STEPS", "MAX_SPACE"]

#: From this many configurations on, indices and completion counts do not fit the kernel's
#: int64: it takes plan rows unranked in Python (:meth:`ConfigurationSpace.plan_ids`) instead.
MAX_SPACE = 1 << 62

#: Steps of one run the kernel keeps for the repetition check; a run that is still going
#: after this many (never seen on hex:2 or hex:3) is re-run by the reference simulator.
MAX_STEPS = 4096


@dataclass(frozen=True, eq=False)
class KernelTables:
    """Everything :func:`~checkers.explore.kernel.nominal.fly_rows` reads, as arrays."""

    n: int
    V: int
    prio: np.ndarray  # (n,) int64: aircraft k's rank, 0 highest
    nbrs: np.ndarray  # (V*6,) int64
    nav: np.ndarray  # ((V*6)*V,) int8: nav[(p*6+h)*V+dest]
    init: np.ndarray  # (V*V,) int8
    gw: np.ndarray  # (6, 6, 6) uint8: [a_i, a_j, h_i] -> ownship i gives way
    turn: int  # give-way turn, 0..5 (60° steps, CCW); HOLD (6): m1 is a hold (hold = "give_way", SPEC §11)
    rech: np.ndarray  # re-choice turns, 0..5
    fb: np.ndarray  # fallback turns, 0..5; [HOLD]: no free re-choice holds (hold = "fallback" or "give_way")
    ways: np.ndarray  # (n+1, G+1) int64 completion counts
    gstart: np.ndarray  # (G,) first plan index of each origin group
    glen: np.ndarray  # (G,) plans per group
    plan_o: np.ndarray  # (P,) origins of the canonical plans
    plan_d: np.ndarray  # (P,) destinations
    plan_len: np.ndarray  # (P,) dist(origin, destination)
    per_word: int  # aircraft per packed state word
    bits: int  # bits per aircraft in a packed state
    words: int  # packed words per collective state
    max_steps: int = MAX_STEPS
    mode: int = 0  # 0 implicit, 1 collaborative, 2 collaborative without backtracking, 3 mixed (SPEC §13)
    copt: np.ndarray | None = None  # ((V*6)*V, 6) int8: ranked option directions (collaborative)
    ccnt: np.ndarray | None = None  # ((V*6)*V,) int8: number of options
    look: int = 0  # 1: the implicit rules' lookahead = 2 (second nominal moves give way now)
    emask: int = 0  # mode 3: bit k set when aircraft k is equipped (SPEC §13)
    #: Beyond int64 (a space of 2**62 configurations or more): ``ways`` is empty and this
    #: (a weak reference to :meth:`ConfigurationSpace.plan_ids`) unranks an index into plan ids in Python.
    plan_ids: Callable[[], Callable[[int], list[int]]] | None = None

    def rules_args(self, fuel: int) -> tuple:
        """The arguments of ``fly_rows`` between ``plan_d`` and the outputs."""
        return (self.n, self.prio, fuel, self.V, self.nbrs, self.nav, self.init, self.gw, self.turn, self.rech,
                self.fb, self.per_word, self.bits, self.words, self.max_steps, self.mode, self.copt, self.ccnt,
                self.look)


#: Resolver name -> kernel mode (the decision compiled in fly_rows).
MODES = {"implicit": 0, "collaborative": 1, "collaborative-greedy": 2, "mixed": 3}


def collaborative_options(lattice: Lattice) -> tuple[np.ndarray, np.ndarray]:
    """``copt``, ``ccnt`` from :func:`resolvers.collaborative.ranked_options` (the one ranking)."""
    from resolvers.collaborative import ranked_options

    V = lattice.size
    copt = np.zeros((V * 6 * V, 6), dtype=np.int8)
    ccnt = np.zeros(V * 6 * V, dtype=np.int8)
    for p in range(V):
        for a in range(6):
            for dest in range(V):
                if p == dest:
                    continue
                opts = ranked_options(lattice, p, a, dest)
                row = (p * 6 + a) * V + dest
                ccnt[row] = len(opts)
                copt[row, : len(opts)] = [d for d, _ in opts]
    return copt, ccnt


def build_tables(
    space: ConfigurationSpace | None,
    rules: RightOfWay,
    *,
    mode: int = 0,
    lattice: Lattice | None = None,
    n: int | None = None,
    priorities: Sequence[int] | None = None,
    max_steps: int | None = None,
    emask: int = 0,
) -> KernelTables:
    """The kernel's tables for ``space`` under ``rules``.  Complexity :math:`O(36·V^2 + n·G)`.

    With ``space=None`` (give ``lattice`` and ``n``) there is nothing to unrank: plan id
    ``o·V + d`` stands for ``o → d``, so configurations built by hand can be flown.
    ``priorities[k]`` is aircraft ``k``'s rank (default: ``k``, SPEC §2's canonical order).
    """
    if space is not None:
        lattice, n = space.lattice, space.n
    V = lattice.size
    prio = np.arange(n, dtype=np.int64) if priorities is None else np.asarray(priorities, dtype=np.int64)
    gw = np.zeros((6, 6, 6), dtype=np.uint8)
    for ai in range(6):
        for aj in range(6):
            for hi in range(6):
                gw[ai, aj, hi] = rules.gives_way(ai, aj, hi)
    if space is not None:
        starts, first = [], 0
        for group in space.groups:
            starts.append(first)
            first += len(group)
        huge = space.count >= MAX_SPACE  # completion counts beyond int64
        ways = (np.zeros((n + 1, len(space.groups) + 1), dtype=np.int64) if huge
                else np.asarray(space.completions, dtype=np.int64))
        gstart = np.asarray(starts, dtype=np.int64)
        glen = np.asarray([len(g) for g in space.groups], dtype=np.int64)
        pairs = [(p.origin, p.destination) for p in space.plans]
    else:
        huge = False
        ways = np.zeros((n + 1, 1), dtype=np.int64)
        gstart = glen = np.zeros(0, dtype=np.int64)
        pairs = [(o, d) for o in range(V) for d in range(V)]
    bits = (6 * V).bit_length()  # a slot holds 0 (landed) or p*6 + h + 1 <= 6V
    per_word = 63 // bits
    return KernelTables(
        n=n,
        V=V,
        prio=prio,
        nbrs=np.asarray(lattice.neighbours, dtype=np.int64),
        nav=np.asarray(nav_table(lattice), dtype=np.int8),
        init=np.asarray(initial_table(lattice), dtype=np.int8),
        gw=gw,
        # Holds (SPEC §11) ride on the manoeuvre fields, so every compiled caller's signature
        # stays as it was: a give-way "turn" of HOLD is a hold as m1, a fallback of [HOLD] the
        # hold that replaces "keep m1" and the fallback list.
        turn=HOLD if rules.hold == "give_way" else rules.give_way_turn % 6,
        rech=np.asarray([s % 6 for s in rules.rechoice], dtype=np.int64),
        fb=np.asarray([HOLD] if rules.hold != "never" else [s % 6 for s in rules.fallback], dtype=np.int64),
        ways=ways,
        gstart=gstart,
        glen=glen,
        plan_o=np.asarray([o for o, _ in pairs], dtype=np.int64),
        plan_d=np.asarray([d for _, d in pairs], dtype=np.int64),
        plan_len=np.asarray([lattice.dist(o, d) for o, d in pairs], dtype=np.int64),
        per_word=per_word,
        bits=bits,
        words=-(-n // per_word),
        max_steps=MAX_STEPS if max_steps is None else max_steps,
        mode=mode,
        emask=emask,
        look=int(mode in (0, 3) and rules.lookahead == 2),  # 3: the unequipped of a mixed fleet
        plan_ids=weakref.WeakMethod(space.plan_ids) if huge else None,  # weak: the tables are cached per space
        **dict(zip(("copt", "ccnt"), collaborative_options(lattice) if mode else
                   (np.zeros((1, 6), dtype=np.int8), np.zeros(1, dtype=np.int8)))),
    )
