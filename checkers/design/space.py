"""A space of right-of-way tables: a union of blocks, each the cross product of its axes.

File format (TOML or JSON, the same keys; see docs/design.md)::

    name = "my-space"
    description = "what this space explores"

    [[block]]
    name = "re-choice orders"
    lookahead = [1]                       # every axis is a list of values to try
    following = ["legal", "give_way"]     # "give_way": the no-following option (SPEC §5)
    hold = ["never", "fallback", "give_way"]  # holds (hover, SPEC §11)
    [block.angles]                        # per angle of conflict: the actions to try
    60  = ["give_way", "stand_on"]
    300 = ["stand_on", "give_way"]
    [block.head_on]
    give_way_headings = [[180, 240, 300], [0, 240, 300]]
    reference = ["nominal"]
    [block.manoeuvre]
    give_way_turn = [-60, 60]
    rechoice = [[-120, 60, 120]]          # explicit lists, or generated:
    rechoice_pool = [-120, 60, 120, 180]  # every ordered choice of distinct turns ...
    rechoice_lengths = [0, 1, 2, 3]       # ... of these lengths (the give-way turn left out)
    fallback = [[-120, 60, 120, 180, 0]]

An axis a block does not name keeps the paper's value (:data:`resolvers.rules.DEFAULT_RULES`).
Values are those of a rules file (degrees); every candidate is parsed by
:meth:`RightOfWay.from_dict`, so a bad value fails with the rules file's message, naming
the block.  Candidates equal as tables (whatever their block) are kept once.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, Mapping, Sequence

from models.errors import RulesError
from resolvers.rules import CONFLICT_ANGLES, DEFAULT_RULES, RightOfWay

__all__ = [
    "Candidate",
    "RuleSpace",
    "rules_key",
    "label_of",
    "load_space",
    "parse_space",
    "default_space",
    "DEFAULT_SPACE",
    "ROBUSTNESS_SPACE",
    "HOLDS_SPACE",
    "BUILTIN_SPACES",
    "builtin_space",
    "LimitedSpace",
]


def rules_key(rules: RightOfWay) -> str:
    """The identity of a table: its rules-file form without the name (canonical JSON)."""
    doc = rules.to_dict()
    doc.pop("name", None)
    doc["lookahead"] = rules.lookahead
    return json.dumps(doc, sort_keys=True, separators=(",", ":"))


def _deg(steps: Sequence[int]) -> str:
    return ",".join(f"{60 * s:+d}" if s else "0" for s in steps) or "none"


def label_of(rules: RightOfWay, base: RightOfWay = DEFAULT_RULES) -> str:
    """A short description of how ``rules`` differs from ``base`` (``"paper table"`` if not)."""
    parts = []
    if rules.actions != base.actions:
        changed = [f"{a}:{act}" for (a, act), (_, b_act) in zip(rules.actions, base.actions) if act != b_act]
        parts.append("angles " + " ".join(changed) if len(rules.actions) == len(base.actions) else "angles changed")
    if rules.head_on_give_way != base.head_on_give_way:
        parts.append("head-on {" + ",".join(str(60 * d) for d in sorted(rules.head_on_give_way)) + "}")
    if rules.head_on_reference != base.head_on_reference:
        parts.append(f"head-on by {rules.head_on_reference}")
    if rules.give_way_turn != base.give_way_turn:
        parts.append(f"turn {60 * rules.give_way_turn:+d}")
    if rules.rechoice != base.rechoice:
        parts.append(f"rechoice [{_deg(rules.rechoice)}]")
    if rules.fallback != base.fallback:
        parts.append(f"fallback [{_deg(rules.fallback)}]")
    if rules.lookahead != base.lookahead:
        parts.append(f"lookahead {rules.lookahead}")
    if rules.following != base.following:
        parts.append("no following" if rules.following == "give_way" else f"following {rules.following}")
    if rules.hold != base.hold:
        parts.append(f"hold {rules.hold}")
    return "; ".join(parts) or "paper table"


@dataclass(frozen=True)
class Candidate:
    """One rule table of the space: ``name`` is derived from its content (stable across runs)."""

    rules: RightOfWay
    key: str
    block: str

    @property
    def name(self) -> str:
        return self.rules.name

    @property
    def label(self) -> str:
        return label_of(self.rules)


def _candidate(doc: Mapping[str, Any], block: str, source: str) -> Candidate:
    rules = RightOfWay.from_dict(doc, source=f"{source} block {block!r}")
    key = rules_key(rules)
    name = "paper-default" if key == rules_key(DEFAULT_RULES) else "r-" + hashlib.sha1(key.encode()).hexdigest()[:8]
    return Candidate(rules.with_(name=name), key, block)


@dataclass(frozen=True)
class RuleSpace:
    """A parsed space: its name, description and blocks (each a mapping of axes to value lists)."""

    name: str
    description: str
    blocks: tuple[tuple[str, dict[str, list]], ...]
    source: str = "space"

    def candidates(self) -> list[Candidate]:
        """Every distinct table, in block order then axis order (the first block naming it wins)."""
        seen: dict[str, Candidate] = {}
        for block, axes in self.blocks:
            for doc in _expand(axes):
                cand = _candidate(doc, block, self.source)
                seen.setdefault(cand.key, cand)
        return list(seen.values())

    def size_by_block(self) -> dict[str, int]:
        return {block: sum(1 for _ in _expand(axes)) for block, axes in self.blocks}


# -- parsing ---------------------------------------------------------------------------
_AXES = {
    "lookahead": ("lookahead",),
    "following": ("following",),
    "hold": ("hold",),
    "angles": tuple(str(a) for a in CONFLICT_ANGLES),
    "head_on": ("give_way_headings", "reference"),
    "manoeuvre": ("give_way_turn", "rechoice", "rechoice_pool", "rechoice_lengths", "fallback"),
}


def _fail(source: str, message: str) -> RulesError:
    return RulesError(f"{source}: {message}")


def _values(value: Any, source: str, where: str) -> list:
    if not isinstance(value, list) or not value:
        raise _fail(source, f"{where} must be a non-empty list of values to try")
    return value


def parse_space(data: Mapping[str, Any], *, source: str = "space") -> RuleSpace:
    """Parse the space-file form; :class:`RulesError` names the first problem."""
    if not isinstance(data, Mapping):
        raise _fail(source, "a rule space must be a table/object")
    unknown = sorted(set(data) - {"name", "description", "block"})
    if unknown:
        raise _fail(source, f"unknown key {unknown[0]!r} at the top level (allowed: block, description, name)")
    raw_blocks = data.get("block")
    if not isinstance(raw_blocks, list) or not raw_blocks:
        raise _fail(source, "a rule space needs at least one [[block]]")
    blocks = []
    for k, raw in enumerate(raw_blocks):
        if not isinstance(raw, Mapping):
            raise _fail(source, f"block {k + 1} must be a table")
        name = raw.get("name", f"block-{k + 1}")
        if not isinstance(name, str):
            raise _fail(source, f"block {k + 1}: name must be a string")
        where = f"block {name!r}"
        unknown = sorted(set(raw) - {"name", *_AXES})
        if unknown:
            raise _fail(source, f"{where}: unknown key {unknown[0]!r} (allowed: {', '.join(['name', *_AXES])})")
        axes: dict[str, list] = {}
        for key in ("lookahead", "following", "hold"):
            if key in raw:
                axes[key] = _values(raw[key], source, f"{where}: {key}")
        for section in ("angles", "head_on", "manoeuvre"):
            if section not in raw:
                continue
            sub = raw[section]
            if not isinstance(sub, Mapping):
                raise _fail(source, f"{where}: [{section}] must be a table of axes")
            for key, value in sub.items():
                key = str(key)
                if key not in _AXES[section]:
                    raise _fail(source, f"{where}: unknown axis {section}.{key} (allowed: {', '.join(_AXES[section])})")
                if key == "rechoice_pool":
                    if not isinstance(value, list):
                        raise _fail(source, f"{where}: manoeuvre.rechoice_pool must be a list of turns in degrees")
                    axes[f"{section}.{key}"] = value
                else:
                    axes[f"{section}.{key}"] = _values(value, source, f"{where}: {section}.{key}")
        pool, lengths = "manoeuvre.rechoice_pool" in axes, "manoeuvre.rechoice_lengths" in axes
        if pool != lengths:
            raise _fail(source, f"{where}: manoeuvre.rechoice_pool and rechoice_lengths go together")
        if pool and "manoeuvre.rechoice" in axes:
            raise _fail(source, f"{where}: give manoeuvre.rechoice or rechoice_pool, not both")
        if lengths:
            for n in axes["manoeuvre.rechoice_lengths"]:
                if isinstance(n, bool) or not isinstance(n, int) or n < 0:
                    raise _fail(source, f"{where}: manoeuvre.rechoice_lengths must be non-negative integers")
        blocks.append((name, axes))
        # Parse every candidate now: a bad value fails before any work is done.
        for doc in _expand(axes):
            RightOfWay.from_dict(doc, source=f"{source} {where}")
    name = data.get("name", Path(source).stem if source != "space" else "space")
    description = data.get("description", "")
    if not isinstance(name, str) or not isinstance(description, str):
        raise _fail(source, "name and description must be strings")
    return RuleSpace(name, description, tuple(blocks), source)


def load_space(path: str | Path) -> RuleSpace:
    """Read a TOML (``.toml``) or JSON space file."""
    p = Path(path)
    try:
        text = p.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise RulesError(f"cannot read space file {path}: {exc.strerror if isinstance(exc, OSError) else exc}") from None
    try:
        data = tomllib.loads(text) if p.suffix.lower() == ".toml" else json.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise RulesError(f"space file {path} is not valid TOML: {exc}") from None
    except json.JSONDecodeError as exc:
        raise RulesError(f"space file {path} is not valid JSON: {exc}") from None
    return parse_space(data, source=str(path))


# -- enumeration -------------------------------------------------------------------------
def _rechoices(pool: Sequence[int], lengths: Sequence[int], give_way_turn: int) -> Iterator[list[int]]:
    """Ordered choices of distinct turns from ``pool`` (the give-way turn left out: it was just blocked)."""
    usable = [t for t in dict.fromkeys(pool) if t != give_way_turn]
    for n in lengths:
        yield from (list(p) for p in itertools.permutations(usable, n))


def _expand(axes: Mapping[str, list]) -> Iterator[dict]:
    """Every rules-file document of one block (the cross product of its axes)."""
    plain = [k for k in axes if k not in ("manoeuvre.rechoice_pool", "manoeuvre.rechoice_lengths")]
    default = DEFAULT_RULES.to_dict()
    for combo in itertools.product(*(axes[k] for k in plain)):
        doc: dict[str, Any] = {"name": "candidate"}
        for key, value in zip(plain, combo):
            if key in ("lookahead", "following", "hold"):
                doc[key] = value
            elif key.startswith("angles."):
                # An angle the block does not name keeps the paper's action (a rules file
                # would make it stand on): start from the paper's angle table.
                doc.setdefault("angles", dict(default["angles"]))[key.split(".")[1]] = value
            else:
                section, field = key.split(".")
                doc.setdefault(section, {})[field] = value
        if "manoeuvre.rechoice_pool" in axes:
            turn = doc.get("manoeuvre", {}).get("give_way_turn", default["manoeuvre"]["give_way_turn"])
            for rc in _rechoices(axes["manoeuvre.rechoice_pool"], axes["manoeuvre.rechoice_lengths"], turn):
                d = json.loads(json.dumps(doc))
                d.setdefault("manoeuvre", {})["rechoice"] = rc
                yield d
        else:
            yield doc


# -- the default space ---------------------------------------------------------------------
_PAPER_FALLBACK = [-120, 60, 120, 180, 0]
#: Head-on sets in which exactly one of two opposite headings gives way (the only ones the
#: pairwise give_way obligation can prove), plus two that cannot (to show the pruning).
_HEAD_ON_SETS = [
    [180, 240, 300], [0, 240, 300], [0, 60, 300], [0, 60, 120], [60, 120, 180], [120, 180, 240],
    [0, 120, 240], [60, 180, 300],
    [180, 240], [0, 180, 240, 300],
]

DEFAULT_SPACE: dict = {
    "name": "default",
    "description": (
        "Around the paper's table: the angle actions (pruned by Z3), every head-on set and "
        "reference, then the manoeuvre: give-way turn x every re-choice order of length 0-3 "
        "x two fallbacks, and the two-step look-ahead with five re-choice orders x the two fallbacks."
    ),
    "block": [
        {
            "name": "angle actions",
            "angles": {"60": ["give_way", "stand_on"], "120": ["give_way", "stand_on"],
                       "180": ["head_on", "give_way", "stand_on"],
                       "240": ["stand_on", "give_way"], "300": ["stand_on", "give_way"]},
        },
        {
            "name": "head-on rule",
            "head_on": {"give_way_headings": _HEAD_ON_SETS, "reference": ["nominal", "heading"]},
            "manoeuvre": {"give_way_turn": [-60, 60]},
        },
        {
            "name": "manoeuvre",
            "manoeuvre": {
                "give_way_turn": [-60, 60, -120, 120],
                "rechoice_pool": [-120, -60, 60, 120, 180],
                "rechoice_lengths": [0, 1, 2, 3],
                "fallback": [_PAPER_FALLBACK, [0]],
            },
        },
        {
            "name": "mirrored table",
            "angles": {"60": ["stand_on"], "120": ["stand_on"], "240": ["give_way"], "300": ["give_way"]},
            "head_on": {"give_way_headings": [[180, 240, 300], [0, 60, 120]]},
            "manoeuvre": {
                "give_way_turn": [60, -60],
                "rechoice_pool": [-120, -60, 60, 120, 180],
                "rechoice_lengths": [3],
            },
        },
        {
            "name": "look-ahead",
            "lookahead": [2],
            "manoeuvre": {
                "give_way_turn": [-60],
                "rechoice": [[-120, 60, 120], [60, -120, 120], [120, 60, -120], [-120, 120, 60], [60, 120, -120]],
                "fallback": [_PAPER_FALLBACK, [0]],
            },
        },
    ],
}


def default_space() -> RuleSpace:
    """The space ``design-rules`` searches when no ``--space`` is given."""
    return parse_space(DEFAULT_SPACE, source="default space")


_ROTATIONS = [[-120, 60, 120], [60, -120, 120], [120, 60, -120], [-120, 120, 60], [60, 120, -120], [120, -120, 60]]

#: Tables meant to tolerate delays (SPEC §10), for ``design-rules --space builtin:robustness
#: --robustness``: the paper's table and the no-following option of SPEC §5 crossed with
#: give-way turns, re-choice orders, head-on sets and the mirrored angle table.
ROBUSTNESS_SPACE: dict = {
    "name": "robustness",
    "description": (
        "Tables that may tolerate a delay: following legal (the paper's) or not (SPEC §5 'no following'), "
        "x give-way turn x six re-choice orders x two fallbacks; no following with the eight head-on sets; "
        "no following with the mirrored angle table."
    ),
    "block": [
        {
            "name": "following x manoeuvre",
            "following": ["legal", "give_way"],
            "manoeuvre": {"give_way_turn": [-60, 60, -120], "rechoice": _ROTATIONS,
                          "fallback": [_PAPER_FALLBACK, [0]]},
        },
        {
            "name": "no following x head-on",
            "following": ["give_way"],
            "head_on": {"give_way_headings": _HEAD_ON_SETS[:8], "reference": ["nominal", "heading"]},
        },
        {
            "name": "no following, mirrored",
            "following": ["give_way"],
            "angles": {"60": ["stand_on"], "120": ["stand_on"], "240": ["give_way"], "300": ["give_way"]},
            "head_on": {"give_way_headings": [[180, 240, 300], [0, 60, 120]]},
            "manoeuvre": {"give_way_turn": [60, -60]},
        },
    ],
}

_HOLDS = ["fallback", "give_way"]

#: Tables with holds (SPEC §11), for ``design-rules --space builtin:holds``: each hold option
#: crossed with the rest of the table (manoeuvre, head-on rule and no following, angle actions,
#: look-ahead), so the search answers whether some table with holds beats every table without.
HOLDS_SPACE: dict = {
    "name": "holds",
    "description": (
        "Holds (SPEC §11): hold = fallback or give_way x give-way turn x six re-choice orders x two fallbacks; "
        "x following legal or not x the eight head-on sets x both references; x the angle actions; x look-ahead 2 "
        "with five re-choice orders."
    ),
    "block": [
        {
            "name": "hold x manoeuvre",
            "hold": _HOLDS,
            "manoeuvre": {"give_way_turn": [-60, 60, -120], "rechoice": _ROTATIONS,
                          "fallback": [_PAPER_FALLBACK, [0]]},
        },
        {
            "name": "hold x following x head-on",
            "hold": _HOLDS,
            "following": ["legal", "give_way"],
            "head_on": {"give_way_headings": _HEAD_ON_SETS[:8], "reference": ["nominal", "heading"]},
        },
        {
            "name": "hold x angle actions",
            "hold": _HOLDS,
            "angles": {"60": ["give_way", "stand_on"], "120": ["give_way", "stand_on"],
                       "180": ["head_on", "give_way", "stand_on"],
                       "240": ["stand_on", "give_way"], "300": ["stand_on", "give_way"]},
        },
        {
            "name": "hold x look-ahead",
            "hold": _HOLDS,
            "lookahead": [2],
            "manoeuvre": {"rechoice": _ROTATIONS[:5]},
        },
    ],
}

#: Spaces ``--space builtin:NAME`` selects.
BUILTIN_SPACES = {"default": DEFAULT_SPACE, "robustness": ROBUSTNESS_SPACE, "holds": HOLDS_SPACE}


def builtin_space(name: str) -> RuleSpace:
    """A built-in space by name; :class:`RulesError` naming the available ones."""
    try:
        data = BUILTIN_SPACES[name]
    except KeyError:
        raise RulesError(f"no built-in space {name!r} (available: {', '.join(sorted(BUILTIN_SPACES))})") from None
    return parse_space(data, source=f"{name} space")


class LimitedSpace:
    """A space cut to some of its candidates (``design-rules --limit``): same name, description
    and source, the blocks counted over the candidates kept."""

    def __init__(self, space: RuleSpace, cands: Sequence[Candidate]) -> None:
        self._space, self._cands = space, list(cands)
        self.name, self.description, self.source = space.name, space.description, space.source

    def candidates(self) -> list[Candidate]:
        return list(self._cands)

    def size_by_block(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for c in self._cands:
            out[c.block] = out.get(c.block, 0) + 1
        return out
