"""The right-of-way rules of the implicit resolver, as data (SPEC §5).

:class:`RightOfWay` is the single source of truth: the Python resolver, the explorer (via
the resolver) and the Z3 encoding all read it, and a rules file is parsed into it.

File format (TOML or JSON, the same keys; every section optional, missing ones default)::

    name = "my-variant"
    lookahead = 1            # 2: conflicts of the second nominal moves also give way now
    following = "legal"      # "give_way": no following (SPEC §5, option "no following")
    hold = "never"           # "fallback" | "give_way": holds (hover), SPEC §11

    [angles]                 # angle of conflict θ (degrees) -> action; a missing angle stands on
    60  = "give_way"
    120 = "give_way"
    180 = "head_on"          # give way iff ownship's heading is in [head_on].give_way_headings
    240 = "stand_on"
    300 = "stand_on"

    [head_on]
    give_way_headings = [180, 240, 300]   # absolute headings, degrees CCW from East
    reference = "nominal"                 # or "heading": judge by the last-flown heading

    [manoeuvre]              # turns in degrees relative to the nominal direction;
    give_way_turn = -60      # negative is right (clockwise), positive left
    rechoice = [-120, 60, 120]
    fallback = [-120, 60, 120, 180, 0]

θ is the intruder's nominal direction relative to ownship's, counter-clockwise:
``θ = 60·((a_j − a_i) mod 6)``.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping

from models import jsontext
from models.errors import RulesError

__all__ = [
    "GIVE_WAY", "STAND_ON", "HEAD_ON", "ACTIONS", "FOLLOWING", "FOLLOW_LEGAL", "FOLLOW_GIVE_WAY",
    "HOLD_OPTIONS", "HOLD_NEVER", "HOLD_FALLBACK", "HOLD_GIVE_WAY",
    "RightOfWay", "DEFAULT_RULES", "load_rules",
]

GIVE_WAY = "give_way"
STAND_ON = "stand_on"
HEAD_ON = "head_on"
ACTIONS = (GIVE_WAY, STAND_ON, HEAD_ON)
CONFLICT_ANGLES = (60, 120, 180, 240, 300)
REFERENCES = ("nominal", "heading")
#: Values of the ``following`` option (SPEC §5, "no following"): following is legal (the
#: paper's rules), or entering a vertex another aircraft occupies now is a conflict the
#: follower gives way in, and a give-way candidate that enters one is blocked.
FOLLOW_LEGAL = "legal"
FOLLOW_GIVE_WAY = "give_way"
FOLLOWING = (FOLLOW_LEGAL, FOLLOW_GIVE_WAY)
#: Values of the ``hold`` option (SPEC §11): never hold (the paper's rules); hold when a
#: give-way aircraft finds no free re-choice (instead of keeping ``m1`` or the fallback
#: list); or give way by holding (``m1`` is a hold, not a turn).
HOLD_NEVER = "never"
HOLD_FALLBACK = "fallback"
HOLD_GIVE_WAY = "give_way"
HOLD_OPTIONS = (HOLD_NEVER, HOLD_FALLBACK, HOLD_GIVE_WAY)


@dataclass(frozen=True)
class RightOfWay:
    """A right-of-way rule set.

    Attributes
    ----------
    actions : tuple of (angle, action)
        One action per angle of conflict, sorted by angle; absent angles stand on.
    head_on_give_way : frozenset of int
        Absolute headings (direction indices 0..5) with which ownship gives way in a
        ``head_on`` case.
    head_on_reference : str
        ``"nominal"``: the heading is ownship's nominal direction ``a_i`` (SPEC default);
        ``"heading"``: its last-flown heading ``h_i``.
    give_way_turn : int
        The first-order give-way move, in 60° steps relative to ``a_i`` (-1 is right 60°).
    rechoice : tuple of int
        Alternatives tried, in order, when the give-way move is blocked (60° steps).
    fallback : tuple of int
        Last resort when nothing is conflict-free and ``m1`` leaves the lattice.
    lookahead : int
        ``1`` (SPEC §5, default): only conflicts of the coming nominal moves count.
        ``2``: a pair whose coming moves do not conflict but whose *second* nominal moves
        do (each flying its nominal move now, then its nominal move from there) is also
        judged by the table, at the angle of those second moves; the aircraft that gives
        way turns now.  Read by :mod:`resolvers.implicit` only.
    following : str
        ``"legal"`` (SPEC §5, default): entering the vertex another aircraft is leaving
        is no conflict.  ``"give_way"`` (the "no following" option of SPEC §5): an
        aircraft whose nominal move enters a vertex another airborne aircraft occupies
        now gives way, and a give-way candidate (first-order move or re-choice) that
        enters such a vertex is blocked; so that a delayed aircraft is not run into.
    hold : str
        ``"never"`` (default, the paper's rules), ``"fallback"`` or ``"give_way"``: when a
        give-way aircraft hovers on its vertex for a step (SPEC §11, :data:`HOLD_OPTIONS`).
    """

    actions: tuple[tuple[int, str], ...] = ((60, GIVE_WAY), (120, GIVE_WAY), (180, HEAD_ON), (240, STAND_ON), (300, STAND_ON))
    head_on_give_way: frozenset[int] = frozenset({3, 4, 5})
    head_on_reference: str = "nominal"
    give_way_turn: int = -1
    rechoice: tuple[int, ...] = (-2, 1, 2)
    fallback: tuple[int, ...] = (-2, 1, 2, 3, 0)
    name: str = "paper-default"
    lookahead: int = 1
    following: str = FOLLOW_LEGAL
    hold: str = HOLD_NEVER
    _by_step: tuple[str, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # Every path builds a table here (from_dict, with_, the kit's strategies, a user's
        # code): the checks live here so that no path can make a table the resolver cannot
        # fly (a fallback without 0 once left an aircraft with no move: StopIteration).
        _check_table(self)
        object.__setattr__(self, "actions", tuple(sorted(self.actions)))
        object.__setattr__(self, "head_on_give_way", frozenset(self.head_on_give_way))
        by = [STAND_ON] * 6
        for angle, action in self.actions:
            by[(angle // 60) % 6] = action
        object.__setattr__(self, "_by_step", tuple(by))

    def action(self, theta_steps: int) -> str:
        """The table's action for an angle of ``60·theta_steps`` degrees."""
        return self._by_step[theta_steps % 6]

    def gives_way(self, ownship: int, intruder: int, ownship_heading: int | None = None) -> bool:
        """Whether ownship (nominal direction ``ownship``) gives way to ``intruder``.

        ``ownship_heading`` is only read when ``head_on_reference == "heading"``.
        """
        action = self._by_step[(intruder - ownship) % 6]
        if action == GIVE_WAY:
            return True
        if action == HEAD_ON:
            ref = ownship if self.head_on_reference == "nominal" or ownship_heading is None else ownship_heading
            return ref in self.head_on_give_way
        return False

    def with_(self, **changes: Any) -> "RightOfWay":
        """A copy with some fields changed (for mutants and variants), checked like any table."""
        return replace(self, **changes)

    # -- (de)serialisation --------------------------------------------------------
    def to_dict(self) -> dict:
        """The rules-file form (degrees), as written into traces.

        ``lookahead``, ``following`` and ``hold`` appear only when not the defaults, so that default
        rule documents (and traces written before the field existed) are unchanged.
        """
        extra = {} if self.lookahead == 1 else {"lookahead": self.lookahead}
        if self.following != FOLLOW_LEGAL:
            extra["following"] = self.following
        if self.hold != HOLD_NEVER:
            extra["hold"] = self.hold
        return {
            "name": self.name,
            **extra,
            "angles": {str(a): act for a, act in self.actions},
            "head_on": {
                "give_way_headings": sorted(60 * d for d in self.head_on_give_way),
                "reference": self.head_on_reference,
            },
            "manoeuvre": {
                "give_way_turn": 60 * self.give_way_turn,
                "rechoice": [60 * s for s in self.rechoice],
                "fallback": [60 * s for s in self.fallback],
            },
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, source: str = "rules") -> "RightOfWay":
        """Parse the rules-file form; :class:`RulesError` names the first problem."""
        if not isinstance(data, Mapping):
            raise RulesError(f"{source}: a rules table must be an object/table, not {type(data).__name__}")
        _no_unknown(data, {"name", "angles", "head_on", "manoeuvre", "description", "lookahead", "following",
                                "hold"}, source)
        default = DEFAULT_RULES
        kwargs: dict[str, Any] = {}
        if "name" in data:
            if not isinstance(data["name"], str):
                raise RulesError(f"{source}: name must be a string")
            kwargs["name"] = data["name"]
        elif source != "rules":
            kwargs["name"] = Path(source).stem
        if "lookahead" in data:
            if data["lookahead"] not in (1, 2) or isinstance(data["lookahead"], bool):
                raise RulesError(f"{source}: lookahead must be 1 or 2, not {data['lookahead']!r}")
            kwargs["lookahead"] = data["lookahead"]
        if "following" in data:
            if data["following"] not in FOLLOWING:
                raise RulesError(f"{source}: following must be one of {', '.join(FOLLOWING)}, not {data['following']!r}")
            kwargs["following"] = data["following"]
        if "hold" in data:
            if data["hold"] not in HOLD_OPTIONS:
                raise RulesError(f"{source}: hold must be one of {', '.join(HOLD_OPTIONS)}, not {data['hold']!r}")
            kwargs["hold"] = data["hold"]
        if "angles" in data:
            angles = data["angles"]
            if not isinstance(angles, Mapping):
                raise RulesError(f"{source}: [angles] must map angles in degrees to actions")
            acts = []
            for key, act in angles.items():
                try:
                    angle = int(str(key))
                except ValueError:
                    raise RulesError(f"{source}: angle {key!r} is not an integer number of degrees") from None
                if angle not in CONFLICT_ANGLES:
                    raise RulesError(
                        f"{source}: angle {angle} is not an angle of conflict (expected one of 60, 120, 180, 240, 300)"
                    )
                if act not in ACTIONS:
                    raise RulesError(
                        f"{source}: action {act!r} for angle {angle} is not one of give_way, stand_on, head_on"
                    )
                acts.append((angle, act))
            if len({a for a, _ in acts}) != len(acts):
                raise RulesError(f"{source}: an angle is listed twice")
            kwargs["actions"] = tuple(sorted(acts))
        if "head_on" in data:
            ho = data["head_on"]
            if not isinstance(ho, Mapping):
                raise RulesError(f"{source}: [head_on] must be a table")
            _no_unknown(ho, {"give_way_headings", "reference"}, source, "[head_on]")
            if "give_way_headings" in ho:
                kwargs["head_on_give_way"] = frozenset(
                    _degrees_list(ho["give_way_headings"], source, "head_on.give_way_headings", absolute=True)
                )
            if "reference" in ho:
                if ho["reference"] not in REFERENCES:
                    raise RulesError(f"{source}: head_on.reference must be 'nominal' or 'heading'")
                kwargs["head_on_reference"] = ho["reference"]
        if "manoeuvre" in data:
            mv = data["manoeuvre"]
            if not isinstance(mv, Mapping):
                raise RulesError(f"{source}: [manoeuvre] must be a table")
            _no_unknown(mv, {"give_way_turn", "rechoice", "fallback"}, source, "[manoeuvre]")
            if "give_way_turn" in mv:
                (kwargs["give_way_turn"],) = _degrees_list([mv["give_way_turn"]], source, "manoeuvre.give_way_turn")
                if kwargs["give_way_turn"] == 0:
                    raise RulesError(f"{source}: manoeuvre.give_way_turn must be a turn, not 0")
            for key in ("rechoice", "fallback"):
                if key in mv:
                    kwargs[key] = tuple(_degrees_list(mv[key], source, f"manoeuvre.{key}"))
                    _distinct_directions(kwargs[key], f"{source}: manoeuvre.{key}")
            if not kwargs.get("fallback", default.fallback):
                raise RulesError(f"{source}: manoeuvre.fallback must not be empty")
            if 0 not in kwargs.get("fallback", default.fallback):
                # The last resort must always exist: only straight on (0) is always in the
                # lattice; without it a cornered aircraft has no move (found by the kit).
                raise RulesError(f"{source}: manoeuvre.fallback must include 0 (straight on, always in the lattice)")
        return replace(default, **kwargs)


def _check_table(r: RightOfWay) -> None:
    """:class:`RulesError` naming the first field of ``r`` the resolver could not use (internal units)."""
    where = f"rules {r.name!r}" if isinstance(r.name, str) else "rules"
    if not isinstance(r.name, str):
        raise RulesError("rules: name must be a string")
    try:
        angles = [a for a, _ in r.actions]
        acts = [act for _, act in r.actions]
    except (TypeError, ValueError):
        raise RulesError(f"{where}: actions must be (angle, action) pairs") from None
    for angle, act in zip(angles, acts):
        if angle not in CONFLICT_ANGLES:
            raise RulesError(f"{where}: angle {angle!r} is not an angle of conflict (expected one of 60, 120, 180, 240, 300)")
        if act not in ACTIONS:
            raise RulesError(f"{where}: action {act!r} for angle {angle} is not one of give_way, stand_on, head_on")
    if len(set(angles)) != len(angles):
        raise RulesError(f"{where}: an angle is listed twice")
    if not all(_is_int(d) and 0 <= d <= 5 for d in r.head_on_give_way):
        raise RulesError(f"{where}: head-on give-way headings must be direction indices 0..5")
    if r.head_on_reference not in REFERENCES:
        raise RulesError(f"{where}: head_on.reference must be 'nominal' or 'heading'")
    if not _is_int(r.give_way_turn) or not -3 <= r.give_way_turn <= 3 or r.give_way_turn == 0:
        raise RulesError(f"{where}: manoeuvre.give_way_turn must be a turn of -3..3 steps of 60 degrees, not 0")
    for key in ("rechoice", "fallback"):
        turns = getattr(r, key)
        if not isinstance(turns, tuple) or not all(_is_int(t) and -3 <= t <= 3 for t in turns):
            raise RulesError(f"{where}: manoeuvre.{key} must be a tuple of turns in -3..3 steps of 60 degrees")
        _distinct_directions(turns, f"{where}: manoeuvre.{key}")
    if not r.fallback:
        raise RulesError(f"{where}: manoeuvre.fallback must not be empty")
    if 0 not in r.fallback:
        raise RulesError(f"{where}: manoeuvre.fallback must include 0 (straight on, always in the lattice)")
    if r.lookahead not in (1, 2) or isinstance(r.lookahead, bool):
        raise RulesError(f"{where}: lookahead must be 1 or 2, not {r.lookahead!r}")
    if r.following not in FOLLOWING:
        raise RulesError(f"{where}: following must be one of {', '.join(FOLLOWING)}, not {r.following!r}")
    if not isinstance(r.hold, str) or r.hold not in HOLD_OPTIONS:
        raise RulesError(f"{where}: hold must be one of {', '.join(HOLD_OPTIONS)}, not {r.hold!r}")


def _distinct_directions(turns: tuple[int, ...], what: str) -> None:
    """Refuse a list of turns that names one direction twice (``-180`` and ``180`` are one).

    The resolver tries the turns in order and takes the first free one: a repeat is never
    tried with a different outcome, so it can only be a slip (``[-120, 60, 60]`` for
    ``[-120, 60, 120]``).  Cost: :math:`O(k)`.
    """
    seen: dict[int, int] = {}
    for t in turns:
        if t % 6 in seen:
            first = seen[t % 6]
            same = f"{60 * t}°" if first == t else f"{60 * first}° and {60 * t}°"
            raise RulesError(f"{what} repeats a direction ({same}): each turn may be listed once")
        seen[t % 6] = t


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _no_unknown(data: Mapping, allowed: set[str], source: str, where: str = "the top level") -> None:
    unknown = sorted(set(map(str, data)) - allowed)
    if unknown:
        raise RulesError(f"{source}: unknown key {unknown[0]!r} in {where} (allowed: {', '.join(sorted(allowed))})")


def _degrees_list(values: Any, source: str, what: str, *, absolute: bool = False) -> list[int]:
    if not isinstance(values, list):
        raise RulesError(f"{source}: {what} must be a list of angles in degrees")
    out = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, int) or v % 60:
            raise RulesError(f"{source}: {what}: {v!r} is not a multiple of 60 degrees")
        if absolute and not 0 <= v < 360:
            raise RulesError(f"{source}: {what}: {v} must be in 0..300")
        if not absolute and not -180 <= v <= 180:
            raise RulesError(f"{source}: {what}: {v} must be in -180..180")
        out.append((v // 60) % 6 if absolute else v // 60)
    return out


DEFAULT_RULES = RightOfWay()


def load_rules(path: str | Path | None) -> RightOfWay:
    """Read a TOML (``.toml``) or JSON rules file; ``None`` gives :data:`DEFAULT_RULES`."""
    if path is None:
        return DEFAULT_RULES
    p = Path(path)
    try:
        with open(p, "rb") as f:  # bounded: --rules /dev/zero must not read for ever
            raw = f.read(_MAX_RULES_BYTES + 1)
        if len(raw) > _MAX_RULES_BYTES:
            raise RulesError(f"rules file {path} is larger than {_MAX_RULES_BYTES // 2**20} MiB: not a rules file")
        text = raw.decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise RulesError(f"cannot read rules file {path}: {exc.strerror if isinstance(exc, OSError) else exc}") from None
    if p.suffix.lower() != ".toml":  # duplicate keys refused, as TOML refuses them
        return RightOfWay.from_dict(jsontext.loads(text, what=f"rules file {path}", kind="rules file",
                                                   error=RulesError), source=str(path))
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise RulesError(f"rules file {path} is not valid TOML: {exc}") from None
    except RecursionError:
        raise RulesError(f"rules file {path} is nested too deeply to be a rules file") from None
    except ValueError as exc:  # an integer of more than 4,300 digits
        raise RulesError(f"rules file {path}: a number too long to be any field of a rules file "
                         f"({str(exc).split(';')[0]})") from None
    return RightOfWay.from_dict(data, source=str(path))


_MAX_RULES_BYTES = 1 << 20
