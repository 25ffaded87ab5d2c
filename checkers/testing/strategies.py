"""Hypothesis strategies for the world and the rules: the public testing kit, part 1.

Rule designers write their own property-based suites with these, the way
``hypothesis.extra.numpy`` is used for arrays; the project's own property tests use the
same ones (one set of generators).  Every strategy shrinks towards *small*: fewer
aircraft, the smallest lattice, the lowest vertex ids, no obstacles, the default rule
table.

Overview
--------
=========================================  ===============================================
strategy                                   draws
=========================================  ===============================================
:func:`lattices`                           a :class:`~models.lattice.Lattice` (hex:R,
                                           para:WxH, optionally with obstacles)
:func:`flight_plans` (lattice)             a :class:`~models.traffic.FlightPlan` (SPEC §2)
:func:`configurations` (lattice, n)        a canonical :class:`~models.traffic.Configuration`
:func:`scenarios` (lattice, n)             a :class:`~models.state.Scenario` (lattice varies)
:func:`states` (lattice, n)                ``(Scenario, State)``: an *arbitrary* airborne
                                           state, not necessarily reachable
:func:`reachable_states` (resolver, ...)   ``(Scenario, State)`` reached by a resolver
:func:`rule_tables`                        a :class:`~resolvers.rules.RightOfWay` variant
:func:`conflicts`                          a pairwise :class:`~checkers.testing.properties.Conflict`
:func:`conflicting_configurations`         a configuration whose nominal paths meet (biased
                                           towards conflicts: where rare faults live)
=========================================  ===============================================

``lattice`` may be a :class:`Lattice` or a strategy of lattices wherever the result
carries its lattice (scenarios, states); plans and configurations are vertex ids, which
mean something only on one fixed lattice, so those two take a :class:`Lattice`.

Example
-------
>>> from hypothesis import given
>>> from checkers.strategies import states
>>> from models.lattice import hex_lattice
>>> @given(states(hex_lattice(2), 2))
... def test_two_aircraft(pair):
...     scenario, state = pair
"""

from __future__ import annotations

from functools import lru_cache
from typing import Sequence

from hypothesis import reject
from hypothesis import strategies as st
from hypothesis.strategies import SearchStrategy

from models.dynamics import simulate
from models.errors import ConfigurationError, LatticeError
from models.lattice import Lattice, hex_lattice, para_lattice
from models.state import Scenario, State
from models.traffic import Configuration, ConfigurationSpace, FlightPlan
from resolvers.base import Resolver
from resolvers.registry import as_resolver
from resolvers.rules import DEFAULT_RULES, GIVE_WAY, HEAD_ON, HOLD_OPTIONS, STAND_ON, RightOfWay

from checkers.testing.properties import Conflict

__all__ = [
    "lattices",
    "flight_plans",
    "configurations",
    "scenarios",
    "states",
    "reachable_states",
    "rule_tables",
    "conflicts",
    "plan_groups",
    "nominal_path",
    "conflicting_configurations",
]

LatticeArg = "Lattice | SearchStrategy[Lattice]"
#: How many aircraft: an int, a ``(min, max)`` pair / ``range`` (shrinks best: hypothesis
#: deletes whole aircraft), or any strategy of ints.
CountArg = "int | tuple[int, int] | range | SearchStrategy[int]"


# -- lattices -------------------------------------------------------------------------
@lru_cache(maxsize=512)
def _lattice(spec: str, coords: tuple[tuple[int, int], ...]) -> Lattice:
    # Memoised so that a lattice drawn again (hypothesis redraws the same few many
    # times) keeps its distance and navigation tables: construction is O(V^2).
    return Lattice(spec, coords)


@lru_cache(maxsize=64)
def _shape(kind: str, a: int, b: int) -> Lattice:
    return hex_lattice(a) if kind == "hex" else para_lattice(a, b)


@lru_cache(maxsize=512)
def plan_groups(lattice: Lattice, min_len: int) -> tuple[tuple[FlightPlan, ...], ...]:
    """The flight plans of ``lattice`` grouped by origin, in canonical order (memoised).

    ``len(plan_groups(L, m))`` is the largest ``N`` a configuration can have.
    Complexity :math:`O(V^2)` the first time per lattice, then :math:`O(1)`.
    """
    groups: dict[int, list[FlightPlan]] = {}
    V = lattice.size
    for o in range(V):
        for d in range(V):
            if lattice.dist(o, d) >= min_len:
                groups.setdefault(o, []).append(FlightPlan(o, d))
    return tuple(tuple(g) for g in groups.values())


def _with_obstacles(base: Lattice, removals: Sequence[int], min_len: int, min_origins: int) -> Lattice:
    """``base`` minus the drawn vertices, skipping any removal that would disconnect it
    or leave fewer than ``min_origins`` origins with a plan (so no draw is wasted)."""
    coords = list(base.coords)
    removed: list[tuple[int, int]] = []
    current = base
    for r in removals:
        c = base.coords[r % base.size]
        if c not in coords or len(coords) <= 2:
            continue
        trial = [x for x in coords if x != c]
        spec = f"{base.spec}-minus-" + "-".join(f"{q},{s}" for q, s in sorted(removed + [c]))
        try:
            lat = _lattice(spec, tuple(sorted(trial, key=lambda v: (v[1], v[0]))))
        except LatticeError:  # disconnected: keep the vertex
            continue
        if len(plan_groups(lat, min_len)) < min_origins:
            continue
        coords, current = trial, lat
        removed.append(c)
    return current


def lattices(
    *,
    shapes: Sequence[str] = ("hex", "para"),
    max_radius: int = 3,
    max_side: int = 6,
    max_obstacles: int = 0,
    min_len: int = 4,
    min_origins: int = 1,
) -> SearchStrategy[Lattice]:
    """Small connected lattices with at least ``min_origins`` origins having a plan.

    Parameters
    ----------
    shapes : sequence of {"hex", "para"}
        Which shapes to draw; the first shrinks first.
    max_radius : int
        Largest ``R`` of ``hex:R`` (radius 2 is the paper's 19 vertices).
    max_side : int
        Largest ``W`` and ``H`` of ``para:WxH``.
    max_obstacles : int
        Up to this many vertices are removed (0, the default, draws plain shapes).  A
        removal that would disconnect the lattice or leave too few origins is skipped, so
        every drawn lattice is valid; its ``spec`` reads ``hex:2-minus-0,0-1,0`` and its
        vertices travel in traces.
    min_len, min_origins : int
        Every lattice has at least ``min_origins`` vertices with a plan of length
        ``≥ min_len`` (SPEC §2), so ``configurations(L, n)`` can draw ``n ≤ min_origins``.

    Notes
    -----
    Shrinks towards the first shape, the smallest size and no obstacles.  Construction of
    a lattice is :math:`O(V^2)` and memoised.
    """
    options = []
    for shape in shapes:
        if shape == "hex":
            # hex:R has diameter 2R; below that no plan of length min_len exists.
            lo = max(1, (min_len + 1) // 2)
            if lo <= max_radius:
                options.append(st.integers(lo, max_radius).map(lambda r: ("hex", r, 0)))
        elif shape == "para":
            if 2 * max_side - 2 >= min_len:
                options.append(
                    st.tuples(st.integers(1, max_side), st.integers(1, max_side))
                    .filter(lambda wh: wh[0] + wh[1] - 2 >= min_len)  # para diameter W+H-2
                    .map(lambda wh: ("para", wh[0], wh[1]))
                )
        else:
            raise ValueError(f"unknown lattice shape {shape!r} (expected 'hex' or 'para')")
    if not options:
        raise ValueError(f"no lattice of the shapes {tuple(shapes)} within the size limits has a plan of length {min_len}")

    @st.composite
    def draw_lattice(draw) -> Lattice:
        kind, a, b = draw(st.one_of(options))
        base = _shape(kind, a, b)
        if len(plan_groups(base, min_len)) < min_origins:
            reject()
        if max_obstacles:
            removals = draw(st.lists(st.integers(0, base.size - 1), max_size=max_obstacles, unique=True))
            return _with_obstacles(base, removals, min_len, min_origins)
        return base

    return draw_lattice()


def _lattice_strategy(lattice) -> SearchStrategy[Lattice]:
    if isinstance(lattice, Lattice):
        return st.just(lattice)
    if isinstance(lattice, SearchStrategy):
        return lattice
    raise TypeError(f"expected a Lattice or a strategy of lattices, got {type(lattice).__name__}")


def _fixed_lattice(lattice, what: str) -> Lattice:
    if not isinstance(lattice, Lattice):
        raise TypeError(
            f"{what}() draws vertex ids, which mean something only on one fixed Lattice; "
            f"to vary the lattice use scenarios(lattices(), n) or lattices().flatmap(...)"
        )
    return lattice


def _bounds(n) -> tuple[int, int] | None:
    """``(lo, hi)`` for an int, pair or range; ``None`` for a strategy."""
    if isinstance(n, SearchStrategy):
        return None
    if isinstance(n, int) and not isinstance(n, bool):
        return n, n
    if isinstance(n, range) and n.step == 1 and len(n):
        return n.start, n.stop - 1
    if isinstance(n, tuple) and len(n) == 2 and all(isinstance(x, int) for x in n) and n[0] <= n[1]:
        return n
    raise TypeError(f"expected an int, a (min, max) pair, a range or a strategy of ints, got {n!r}")


def _aircraft_lists(draw, element: SearchStrategy, n, available: int, key) -> list:
    """Draw the per-aircraft list, unique by ``key``, of a size given by ``n``.

    With bounds the size is the list's own (so shrinking deletes aircraft); with a
    strategy the size is drawn first.  Sizes above ``available`` are clipped (bounds) or
    rejected (strategy).
    """
    bounds = _bounds(n)
    if bounds is None:
        lo = hi = draw(n)
    else:
        lo, hi = bounds[0], min(bounds[1], available)
    if not 1 <= lo <= hi or lo > available:
        reject()
    return draw(st.lists(element, min_size=lo, max_size=hi, unique_by=key))


# -- plans and configurations ---------------------------------------------------------
def flight_plans(lattice: Lattice, *, min_len: int = 4) -> SearchStrategy[FlightPlan]:
    """A flight plan ``(origin, destination)`` with ``dist ≥ min_len`` on ``lattice``.

    Shrinks towards the lowest origin id, then the lowest destination id.

    Raises
    ------
    ConfigurationError
        If no plan of that length exists on the lattice.
    """
    groups = plan_groups(_fixed_lattice(lattice, "flight_plans"), min_len)
    if not groups:
        raise ConfigurationError(f"lattice {lattice.spec} has no flight plan of length ≥ {min_len}")
    return st.sampled_from(groups).flatmap(st.sampled_from)


@st.composite
def _configuration(draw, lattice: Lattice, n, min_len: int) -> Configuration:
    groups = plan_groups(lattice, min_len)
    plan = st.integers(0, len(groups) - 1).flatmap(lambda g: st.sampled_from(groups[g]))
    plans = _aircraft_lists(draw, plan, n, len(groups), lambda p: p.origin)
    # Canonical order (SPEC §2): aircraft k is the k-th plan by (origin id, destination id).
    ordered = tuple(sorted(plans))
    return Configuration(ordered, _space(lattice, len(ordered), min_len).rank(ordered))


@lru_cache(maxsize=256)
def _space(lattice: Lattice, n: int, min_len: int) -> ConfigurationSpace:
    return ConfigurationSpace(lattice, n, min_len=min_len)


def configurations(lattice: Lattice, n: CountArg = 2, *, min_len: int = 4) -> SearchStrategy[Configuration]:
    """A valid configuration of ``n`` aircraft (SPEC §2), plans in canonical order.

    Parameters
    ----------
    lattice : Lattice
    n : int, (min, max), range or strategy of int
        Number of aircraft.  A pair such as ``(1, 4)`` shrinks best (hypothesis deletes
        aircraft; the maximum is clipped to what the lattice allows); a strategy
        (``st.integers(1, 4)``) also works, its draws above the lattice's limit rejected.
    min_len : int
        Minimum plan length (SPEC default 4).

    Notes
    -----
    The drawn configuration's ``index`` is its canonical index (SPEC §2), so a failure
    can be found again with ``check-safety``; it is written into traces.  Shrinks
    towards fewer aircraft and lower origin and destination ids.

    Raises
    ------
    ConfigurationError
        If an int ``n`` exceeds the number of origins with a plan.
    """
    lat = _fixed_lattice(lattice, "configurations")
    bounds = _bounds(n)
    if bounds is not None and not 1 <= bounds[0] <= len(plan_groups(lat, min_len)):
        raise ConfigurationError(
            f"N={n} is impossible on {lat.spec}: {len(plan_groups(lat, min_len))} vertices have a plan of length ≥ {min_len}"
        )
    return _configuration(lat, n, min_len)


def _priorities(n: int, any_order: bool) -> SearchStrategy[tuple[int, ...]]:
    if not any_order:
        return st.just(tuple(range(n)))
    return st.permutations(range(n)).map(tuple)  # shrinks towards the canonical order


def scenarios(
    lattice=None, n: CountArg = 2, *, min_len: int = 4, any_priorities: bool = False
) -> SearchStrategy[Scenario]:
    """A :class:`Scenario`: a lattice (fixed or drawn), a configuration and priorities.

    ``lattice=None`` draws from ``lattices(min_len=min_len)``.  ``any_priorities`` draws
    any priority order (shrinking to the canonical one) instead of SPEC §2's ``k``.
    """
    lats = _lattice_strategy(lattices(min_len=min_len) if lattice is None else lattice)

    @st.composite
    def draw_scenario(draw) -> Scenario:
        lat = draw(lats)
        conf = draw(_configuration(lat, n, min_len))
        return Scenario.of(lat, conf, draw(_priorities(conf.n, any_priorities)))

    return draw_scenario()


# -- states ---------------------------------------------------------------------------
def states(
    lattice=None, n: CountArg = 2, *, any_priorities: bool = False
) -> SearchStrategy[tuple[Scenario, State]]:
    """An arbitrary airborne state and the scenario it is read in: ``(Scenario, State)``.

    Every one of the ``n`` aircraft is airborne at a distinct vertex with *any* heading
    (0..5) and a destination different from its position; destinations may coincide.
    Such a state need not be reachable from any configuration (that is the point: a rule
    that is only safe on reachable states is fragile), nor respect the minimum plan
    length.  The scenario's plan of aircraft ``k`` is ``(its position, its destination)``
    in canonical order, so ``priorities`` default to ``k`` as in SPEC §2, and a trace
    written from the state starts there (``"start"``, see :mod:`checkers.traces`).

    ``n`` is as in :func:`configurations` (the limit is ``lattice.size`` aircraft).
    Shrinks towards fewer aircraft, low vertex ids and heading 0 (East).
    """
    lats = _lattice_strategy(lattices(min_len=1) if lattice is None else lattice)

    @st.composite
    def draw_state(draw) -> tuple[Scenario, State]:
        lat = draw(lats)
        V = lat.size
        if V == 1:
            reject()
        # (position, destination offset, heading); the offset keeps dest != position.
        one = st.tuples(st.integers(0, V - 1), st.integers(1, V - 1), st.integers(0, 5))
        drawn = _aircraft_lists(draw, one, n, V, lambda a: a[0])
        aircraft = sorted((FlightPlan(p, (p + off) % V), h) for p, off, h in drawn)
        k = len(aircraft)
        conf = Configuration(tuple(plan for plan, _ in aircraft))
        scenario = Scenario.of(lat, conf, draw(_priorities(k, any_priorities)))
        state = State(tuple(p.origin for p, _ in aircraft), tuple(h for _, h in aircraft))
        return scenario, state

    return draw_state()


def reachable_states(
    resolver: Resolver,
    lattice=None,
    n: CountArg = 2,
    *,
    min_len: int = 4,
    fuel: int = 20,
    any_priorities: bool = False,
) -> SearchStrategy[tuple[Scenario, State]]:
    """A state the resolver reaches: ``(Scenario, State)`` at a drawn time of its run.

    Draws a scenario (:func:`scenarios`), flies it with ``resolver`` from ``t = 0``
    (:func:`models.dynamics.simulate`) and picks one of the states before the run ends,
    i.e. ``run.states[t]`` for ``0 ≤ t < run.end_t`` (at least one aircraft airborne, no
    loss of separation yet).  ``t`` shrinks towards 0, the initial state.
    Cost: one simulation per draw, :math:`O(T·N^2)`.
    """
    resolver = as_resolver(resolver)  # a name, a plug-in spec or instance too (SPEC §12)
    scen = scenarios(lattice, n, min_len=min_len, any_priorities=any_priorities)

    @st.composite
    def draw_reached(draw) -> tuple[Scenario, State]:
        scenario = draw(scen)
        run = simulate(scenario, resolver.policy(scenario), fuel=fuel)
        t = draw(st.integers(0, max(run.end_t - 1, 0)))
        return scenario, run.states[t]

    return draw_reached()


# -- rules ----------------------------------------------------------------------------
_ACTION_ORDER = (GIVE_WAY, STAND_ON, HEAD_ON)
_TURNS = (-2, -1, 1, 2, 3)


def _first(default, values):
    """``values`` with ``default`` first, so that sampled_from shrinks to the default."""
    return (default, *[v for v in values if v != default])


def rule_tables(*, vary_manoeuvre: bool = True, name: str = "variant", holds: bool = False) -> SearchStrategy[RightOfWay]:
    """Variants of the right-of-way table, shrinking towards the paper's default.

    ``holds`` also varies the ``hold`` option (SPEC §11: ``never``, ``fallback``,
    ``give_way``, shrinking to ``never``); off by default, since the pairwise and
    liveness proofs refuse holds (tests that feed them draw tables without them).

    Each angle of conflict gets any action, the head-on give-way headings any subset,
    the head-on reference either value and, if ``vary_manoeuvre``, the give-way turn and
    the re-choice order any turns.  The fallback always ends with ``0`` (the nominal
    move, always in the lattice), as the resolver requires.  A failing table shrinks to
    the smallest change from :data:`~resolvers.rules.DEFAULT_RULES`.
    """
    default = dict(DEFAULT_RULES.actions)
    per_angle = [
        st.sampled_from(_first(default[angle], _ACTION_ORDER)).map(lambda act, a=angle: (a, act))
        for angle in sorted(default)
    ]
    heading_sets = st.sets(st.integers(0, 5)).map(
        lambda s: DEFAULT_RULES.head_on_give_way ^ frozenset(s)  # empty set = default
    )
    manoeuvres = (
        st.tuples(
            st.sampled_from(_first(DEFAULT_RULES.give_way_turn, _TURNS)),
            st.permutations(DEFAULT_RULES.rechoice).map(tuple),
            st.lists(st.sampled_from(_TURNS), max_size=4, unique=True).map(lambda fb: (*fb, 0)),
        )
        if vary_manoeuvre
        else st.just((DEFAULT_RULES.give_way_turn, DEFAULT_RULES.rechoice, DEFAULT_RULES.fallback))
    )

    @st.composite
    def draw_rules(draw) -> RightOfWay:
        actions = tuple(draw(s) for s in per_angle)
        turn, rechoice, fallback = draw(manoeuvres)
        if fallback == (0,):
            fallback = DEFAULT_RULES.fallback
        hold = draw(st.sampled_from(HOLD_OPTIONS)) if holds else DEFAULT_RULES.hold
        return RightOfWay(
            actions=actions,
            head_on_give_way=draw(heading_sets),
            head_on_reference=draw(st.sampled_from(("nominal", "heading"))),
            give_way_turn=turn,
            rechoice=rechoice,
            fallback=fallback,
            name=name,
            hold=hold,
        )

    return draw_rules()


def conflicts() -> SearchStrategy[Conflict]:
    """A pairwise conflict geometry: nominal directions, headings and kind.

    Any two different nominal directions can meet at a vertex; opposite ones can also
    swap along an edge (θ = 0° never conflicts, SPEC §5).  Headings are arbitrary: they
    matter only to a table whose head-on reference is ``"heading"``.
    """

    @st.composite
    def draw_conflict(draw) -> Conflict:
        a_i = draw(st.integers(0, 5))
        a_j = (a_i + draw(st.integers(1, 5))) % 6
        kind = draw(st.sampled_from(("vertex", "edge"))) if (a_j - a_i) % 6 == 3 else "vertex"
        return Conflict(
            nominal=(a_i, a_j),
            headings=(draw(st.integers(0, 5)), draw(st.integers(0, 5))),
            kind=kind,
        )

    return draw_conflict()


# -- biased towards conflicts -----------------------------------------------------------
def nominal_path(lattice: Lattice, plan: FlightPlan) -> tuple[int, ...]:
    """Where the aircraft of ``plan`` is at t = 0, 1, ... flying alone (its nominal moves),
    its destination last (at its landing time): :func:`models.navigation.nominal_path`."""
    from models.navigation import nominal_path as free_flight

    return free_flight(lattice, plan.origin, plan.destination)


def _paths_meet(a: tuple[int, ...], b: tuple[int, ...], slack: int) -> bool:
    """Same vertex at times at most ``slack`` apart, or a swap along an edge in one step."""
    times: dict[int, list[int]] = {}
    for t, v in enumerate(b):
        times.setdefault(v, []).append(t)
    for t, v in enumerate(a):
        if any(abs(t - u) <= slack for u in times.get(v, ())):
            return True
    return any(a[t - 1] == b[t] and b[t - 1] == a[t] for t in range(1, min(len(a), len(b))))


@lru_cache(maxsize=64)
def _meeting_plans(lattice: Lattice, min_len: int, slack: int):
    plans = tuple(p for g in plan_groups(lattice, min_len) for p in g)
    paths = [nominal_path(lattice, p) for p in plans]
    meets: list[list[int]] = [[] for _ in plans]
    pairs = []
    for i in range(len(plans)):
        for j in range(i + 1, len(plans)):
            if plans[i].origin != plans[j].origin and _paths_meet(paths[i], paths[j], slack):
                meets[i].append(j)
                meets[j].append(i)
                pairs.append((i, j))
    return plans, tuple(tuple(m) for m in meets), tuple(pairs)


def conflicting_configurations(
    lattice: Lattice, n: CountArg = (2, 3), *, min_len: int = 4, slack: int = 0
) -> SearchStrategy[Configuration]:
    """A configuration in which every aircraft's nominal path meets another's.

    Uniform configurations rarely conflict (most aircraft on ``hex:2`` fly past each other),
    so a rule fault that needs two or three aircraft to meet is rarely drawn.  Here a
    meeting pair is drawn first, then each further aircraft among the plans whose nominal
    path (:func:`nominal_path`, flying alone) meets one already drawn — a chain of
    conflicts, the shape of the three-aircraft faults the kit's mutants have.  Paths
    *meet* when they are at the same vertex at times at most ``slack`` apart (0: the same
    time, a nominal conflict; 1 also catches the near misses a give-way turn can turn
    into conflicts) or swap along an edge.  If no meeting plan has a free origin, any
    plan does (the configuration still has its meeting pair).

    ``n`` as in :func:`configurations`, at least 2.  Shrinks towards two aircraft and the
    first meeting pair (lowest plan ids).  The result is canonical, with its index.

    Raises
    ------
    ConfigurationError
        If no two plans of the lattice meet, or ``n`` is impossible on it.
    """
    lat = _fixed_lattice(lattice, "conflicting_configurations")
    bounds = _bounds(n)
    if bounds is not None and bounds[0] < 2:
        raise ConfigurationError(f"conflicting_configurations needs at least 2 aircraft, not {bounds[0]}")
    plans, meets, pairs = _meeting_plans(lat, min_len, slack)
    if not pairs:
        raise ConfigurationError(f"no two nominal paths meet on {lat.spec} (plans of length ≥ {min_len}, slack {slack})")
    origins = len(plan_groups(lat, min_len))
    if bounds is not None and bounds[0] > origins:
        raise ConfigurationError(f"N={bounds[0]} is impossible on {lat.spec}: {origins} vertices have a plan")

    @st.composite
    def draw_conflicting(draw) -> Configuration:
        if bounds is None:
            k = draw(n)
            if not 2 <= k <= origins:
                reject()
        else:
            k = draw(st.integers(bounds[0], min(bounds[1], origins)))
        i, j = draw(st.sampled_from(pairs))
        chosen = [i, j]
        used = {plans[i].origin, plans[j].origin}
        while len(chosen) < k:
            near = sorted({m for c in chosen for m in meets[c] if plans[m].origin not in used})
            pool = near or [m for m in range(len(plans)) if plans[m].origin not in used]
            m = draw(st.sampled_from(pool))
            chosen.append(m)
            used.add(plans[m].origin)
        ordered = tuple(sorted(plans[c] for c in chosen))
        return Configuration(ordered, _space(lat, len(ordered), min_len).rank(ordered))

    return draw_conflicting()
