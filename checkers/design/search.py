"""The search of ``design-rules``: prove, evaluate by growing N, rank.

Stages, each on the survivors of the previous one:

1. **pairwise proof** (:func:`proofs.pairwise.prove_pairwise` on the search's lattice): a
   candidate with a counterexample is pruned (two aircraft can lose separation, or a
   conflict has no single give-way aircraft).  The ``give_way`` obligation reads only the
   angle actions and the head-on rule (not the manoeuvre, not the look-ahead), so once a
   table part is refuted every candidate sharing it is pruned without another solver call
   (recorded as ``shared_with``).  ``lookahead = 2`` is outside the Z3 encoding: such a
   candidate is recorded ``not encoded`` and is evaluated, not pruned.
2. **exhaustive N stages** (:func:`checkers.design.evaluate.evaluate_rules`), smallest N first.
   Into each further stage advance the ``keep`` best at the previous N (fewest violations —
   losses of separation + fuel emergencies —, then least inefficiency), so N = 3 prunes
   before the dearer N = 4.  A candidate no fast engine runs (:func:`~checkers.design.evaluate.is_fast`;
   today the no-following tables, ``following = "give_way"``) is evaluated up to
   ``generic_max_n`` only (the reference simulator at N = 5 takes many minutes per table
   here); it is recorded as stopped, not dropped silently.

The ranking orders by violations at each N from the smallest up (a table that fails with
three aircraft is worse than any that does not; not evaluated counts as worst), then by
inefficiency from the largest N down.  Results are cached per (lattice, fuel, minimum length,
table, stage) in an optional SQLite :class:`DesignStore`, so an interrupted search
resumes where it stopped, and a different space reuses every table already evaluated.
"""

from __future__ import annotations

import json
import math
import sqlite3
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

from models.errors import OptionError
from models.lattice import Lattice
from models.traffic import ConfigurationSpace
from proofs.pairwise import COUNTEREXAMPLE, prove_pairwise

from checkers.design.evaluate import (
    DelayRobustness,
    Evaluation,
    MixedFailures,
    evaluate_mixing,
    evaluate_robustness,
    evaluate_rules,
    is_fast,
    refuses_mixing,
)
from checkers.design.space import Candidate, LimitedSpace, RuleSpace
from checkers.progress import progress_bar

__all__ = ["NOT_ENCODED", "CandidateResult", "SearchResult", "DesignStore", "run_search", "rank_key"]

NOT_ENCODED = "not encoded"


@dataclass
class CandidateResult:
    """What the search learnt about one candidate."""

    candidate: Candidate
    proof: dict
    evaluations: dict[int, Evaluation] = field(default_factory=dict)
    stopped: str | None = None  # why it went no further (None: it reached the last stage)
    #: Configurations not robust to one delay (SPEC §10), per N (``--robustness`` only).
    robustness: dict[int, DelayRobustness] = field(default_factory=dict)
    #: Configurations failing under some mix with the collaborative round (SPEC §13), per N
    #: (``--mixing`` only).
    mixing: dict[int, MixedFailures] = field(default_factory=dict)
    #: Why the mixed fleet was not flown, per N (``--mixing``: the kernel refused the table).
    mixing_refused: dict[int, str] = field(default_factory=dict)

    @property
    def pruned(self) -> bool:
        return self.proof["status"] == COUNTEREXAMPLE

    def to_json(self, *, rank: int | None) -> dict:
        doc = {
            "rank": rank,
            "name": self.candidate.name,
            "block": self.candidate.block,
            "label": self.candidate.label,
            "proof": self.proof,
            "evaluations": {str(n): e.to_json() for n, e in sorted(self.evaluations.items())},
            "stopped": self.stopped,
            "robustness": {str(n): e.to_json() for n, e in sorted(self.robustness.items())},
            "rules": self.candidate.rules.to_dict(),
        }
        if self.mixing or self.mixing_refused:  # --mixing only: the records without it are unchanged
            doc["mixing"] = {str(n): e.to_json() for n, e in sorted(self.mixing.items())}
            doc["mixing_not_evaluated"] = {str(n): why for n, why in sorted(self.mixing_refused.items())}
        return doc


@dataclass
class SearchResult:
    space: RuleSpace | LimitedSpace
    lattice: Lattice
    ns: tuple[int, ...]
    fuel: int
    min_len: int
    keep: tuple[int, ...]
    ranked: list[CandidateResult]
    seconds: float
    configurations: dict[int, int]
    from_store: int = 0

    @property
    def best(self) -> CandidateResult | None:
        return next((r for r in self.ranked if not r.pruned and r.evaluations), None)

    def reached(self, n: int) -> list[CandidateResult]:
        return [r for r in self.ranked if n in r.evaluations]

    def most_robust(self) -> list[CandidateResult]:
        """Candidates with a robustness figure, fewest configurations not robust to one delay
        first: compared at the largest N every such candidate was measured at (all of them are
        at the first N), then at the other N from the largest down (not measured: worst),
        then by violations and inefficiency there."""
        return self._ordered_by(lambda r: r.robustness, lambda d: d.fraction)

    def best_mixing(self) -> list[CandidateResult]:
        """Candidates with a mixing figure (``--mixing``), fewest configurations failing under
        some mix first, compared as :meth:`most_robust` compares its figure."""
        return self._ordered_by(lambda r: r.mixing, lambda d: d.fails)

    def _ordered_by(self, figures: Callable[[CandidateResult], dict], value: Callable[[Any], float]
                    ) -> list[CandidateResult]:
        measured = [r for r in self.ranked if figures(r) and not r.pruned]
        if not measured:
            return []
        common = max(n for n in self.ns if all(n in figures(r) for r in measured))
        others = sorted((n for n in self.ns if n != common), reverse=True)

        def key(r: CandidateResult) -> tuple:
            e = r.evaluations.get(common)
            got = figures(r)
            rest = [value(got[n]) if n in got else math.inf for n in others]
            return (value(got[common]), *rest, e.violations if e else math.inf,
                    (e.inefficiency or math.inf) if e else math.inf, r.candidate.name)

        return sorted(measured, key=key)

    def best_at(self, n: int) -> CandidateResult | None:
        """The fewest violations at ``n``, then the least inefficiency (whatever happened at other N)."""
        reached = self.reached(n)
        return min(reached, key=lambda r: (r.evaluations[n].violations, r.evaluations[n].inefficiency or math.inf,
                                           r.candidate.name), default=None)


def _table_key(cand: Candidate) -> str:
    # The following option adds give-way aircraft, a hold changes their moves: tables differing
    # in either never share a refutation.
    r = cand.rules
    return json.dumps([r.actions, sorted(r.head_on_give_way), r.head_on_reference, r.following, r.hold])


class DesignStore:
    """SQLite cache of proof and evaluation records, keyed by setting, table and stage.

    A record is written as soon as it is computed (one transaction each), so killing the
    search loses at most the candidate in flight.
    """

    def __init__(self, path: str | Path) -> None:
        try:
            self._db = sqlite3.connect(str(path))
            self._db.execute(
                "CREATE TABLE IF NOT EXISTS design (setting TEXT, rules TEXT, stage TEXT, doc TEXT, "
                "PRIMARY KEY (setting, rules, stage))"
            )
            self._db.commit()
        except sqlite3.DatabaseError as exc:
            raise OptionError(f"--store {path}: not a usable SQLite file ({exc})") from None

    def get(self, setting: str, rules: str, stage: str) -> dict | None:
        row = self._db.execute(
            "SELECT doc FROM design WHERE setting = ? AND rules = ? AND stage = ?", (setting, rules, stage)
        ).fetchone()
        return None if row is None else json.loads(row[0])

    def put(self, setting: str, rules: str, stage: str, doc: dict) -> None:
        self._db.execute("INSERT OR REPLACE INTO design VALUES (?, ?, ?, ?)", (setting, rules, stage, json.dumps(doc)))
        self._db.commit()

    def close(self) -> None:
        self._db.close()


def rank_key(result: CandidateResult, ns: Sequence[int]) -> tuple:
    """Smaller is better: violations at each N from the smallest up (not evaluated: worst), then
    inefficiency from the largest N evaluated down — safety with fewer aircraft comes first."""
    key: list = [result.pruned]
    for n in sorted(ns):
        e = result.evaluations.get(n)
        key += [math.inf, math.inf] if e is None else [e.violations, e.loss_of_separation]
    for n in sorted(ns, reverse=True):
        e = result.evaluations.get(n)
        key.append(math.inf if e is None or e.inefficiency is None else e.inefficiency)
    return (*key, result.candidate.name)


def _prove(cand: Candidate, lattice: Lattice, refuted_tables: dict[str, str], timeout: float) -> dict:
    if cand.rules.lookahead != 1:
        return {"status": NOT_ENCODED, "obligations": {}, "seconds": 0.0,
                "reason": "the Z3 encoding covers lookahead = 1 only"}
    if cand.rules.hold != "never":
        return {"status": NOT_ENCODED, "obligations": {}, "seconds": 0.0,
                "reason": "the pairwise proof covers hold = 'never' only (SPEC §11)"}
    shared = refuted_tables.get(_table_key(cand))
    if shared is not None:
        return {"status": COUNTEREXAMPLE, "obligations": {"give_way": COUNTEREXAMPLE}, "seconds": 0.0,
                "shared_with": shared}
    result = prove_pairwise(lattice=lattice, rules=cand.rules, timeout=timeout)
    doc = {"status": result.status, "obligations": {o.name: o.status for o in result.obligations},
           "seconds": round(result.seconds, 4)}
    cex = next((o.counterexample for o in result.obligations if o.counterexample is not None), None)
    if cex is not None:
        doc["counterexample"] = cex.to_json()
    return doc


def _robustness_stage(alive: list[CandidateResult], n: int, *, lattice: Lattice, fuel: int, min_len: int,
                      store: DesignStore | None, setting: str, sample: int | None, seed: int, progress: bool) -> int:
    """One delay's robustness at ``n`` for every candidate alive there; returns the store hits."""
    stage = f"delay1,n={n}," + ("all" if sample is None else f"sample={sample},seed={seed}")
    hits = 0
    bar = progress_bar(total=len(alive), enabled=progress, desc=f"N = {n}, one delay, {len(alive)} rule sets")
    for r in alive:
        doc = store.get(setting, r.candidate.key, stage) if store else None
        if doc is not None:
            r.robustness[n] = DelayRobustness.from_json(doc)
            hits += 1
        else:
            r.robustness[n] = evaluate_robustness(r.candidate.rules, lattice=lattice, n=n, fuel=fuel, min_len=min_len,
                                                  sample=sample, seed=seed)
            if store:
                store.put(setting, r.candidate.key, stage, r.robustness[n].to_json())
        bar.update(1)
    bar.close()
    return hits


def _mixing_stage(alive: list[CandidateResult], n: int, *, lattice: Lattice, fuel: int, min_len: int,
                  store: DesignStore | None, setting: str, progress: bool) -> int:
    """The mixed failures at ``n`` of every candidate alive there; returns the store hits.
    A table the kernel refuses is recorded as not evaluated, with the reason."""
    stage = f"mixed,n={n}"
    hits = 0
    bar = progress_bar(total=len(alive), enabled=progress, desc=f"N = {n}, mixed equipage, {len(alive)} rule sets")
    for r in alive:
        why = refuses_mixing(r.candidate.rules, lattice=lattice, n=n, fuel=fuel)
        doc = store.get(setting, r.candidate.key, stage) if store and why is None else None
        if why is not None:
            r.mixing_refused[n] = why
        elif doc is not None:
            r.mixing[n] = MixedFailures.from_json(doc)
            hits += 1
        else:
            r.mixing[n] = evaluate_mixing(r.candidate.rules, lattice=lattice, n=n, fuel=fuel, min_len=min_len)
            if store:
                store.put(setting, r.candidate.key, stage, r.mixing[n].to_json())
        bar.update(1)
    bar.close()
    return hits


def _advancing(results: list[CandidateResult], n: int, keep: int) -> list[CandidateResult]:
    """The ``keep`` best at ``n``: fewest violations, then least inefficiency; with robustness
    figures at ``n`` (``--robustness``) also the ``keep`` fewest not robust to one delay, so
    that a robust table is followed to the next N even when it loses separation undisturbed."""
    evaluated = [r for r in results if n in r.evaluations]
    evaluated.sort(key=lambda r: (r.evaluations[n].violations, r.evaluations[n].inefficiency or math.inf,
                                  r.candidate.name))
    chosen = evaluated[:keep]
    robust = sorted((r for r in evaluated if n in r.robustness),
                    key=lambda r: (r.robustness[n].fraction, r.evaluations[n].violations,
                                   r.evaluations[n].inefficiency or math.inf, r.candidate.name))
    ids = {id(r) for r in chosen}
    return chosen + [r for r in robust[:keep] if id(r) not in ids]


def run_search(
    space: RuleSpace | LimitedSpace,
    *,
    lattice: Lattice,
    ns: Sequence[int],
    fuel: int = 20,
    min_len: int = 4,
    keep: Sequence[int] = (),
    store: DesignStore | None = None,
    progress: bool = False,
    proof_timeout: float = 60.0,
    generic_max_n: int = 4,
    robustness: bool = False,
    robustness_sample: int | None = None,
    robustness_seed: int = 0,
    mixing: bool = False,
) -> SearchResult:
    """Run every stage and return the ranking.

    ``ns`` ascending, distinct; ``keep[i]`` caps the candidates advancing from ``ns[i]`` to
    ``ns[i + 1]`` (missing: no cap).  Complexity: one proof per distinct table part
    refuted plus one per surviving candidate, then one exhaustive exploration per
    (candidate, N) evaluated.  ``robustness``: every candidate evaluated at an N also gets
    its count of configurations not robust to one delay there (SPEC §10; all configurations,
    or a seeded sample of ``robustness_sample``), cached in the store like the evaluations.
    ``mixing``: likewise its count of configurations failing under some mix with the
    collaborative round (SPEC §13, :func:`~checkers.design.evaluate.evaluate_mixing`); it
    does not change which candidates advance.
    """
    start = time.perf_counter()
    ns = tuple(ns)
    setting = json.dumps({"lattice": lattice.spec, "coords": list(lattice.coords), "fuel": fuel, "min_len": min_len})
    candidates = space.candidates()
    from_store = 0

    # -- stage 1: pairwise proofs --------------------------------------------------------
    results: list[CandidateResult] = []
    refuted: dict[str, str] = {}
    bar = progress_bar(total=len(candidates), enabled=progress, desc="pairwise proofs (rule sets)")
    for cand in candidates:
        doc = store.get(setting, cand.key, "proof") if store else None
        if doc is None:
            doc = _prove(cand, lattice, refuted, proof_timeout)
            if store:
                store.put(setting, cand.key, "proof", doc)
        else:
            from_store += 1
        if doc.get("obligations", {}).get("give_way") == COUNTEREXAMPLE and "shared_with" not in doc:
            refuted.setdefault(_table_key(cand), cand.name)
        result = CandidateResult(cand, doc)
        if result.pruned:
            result.stopped = "pairwise counterexample"
        results.append(result)
        bar.update(1)
    bar.close()

    # -- stages 2..: exhaustive evaluation by growing N ------------------------------------
    sizes = {n: len(ConfigurationSpace(lattice, n, min_len=min_len)) for n in ns}
    alive = [r for r in results if not r.pruned]
    for i, n in enumerate(ns):
        slow = {id(r) for r in alive if n > generic_max_n and not is_fast(r.candidate.rules, lattice, n)}
        if i > 0:
            cap = keep[i - 1] if i - 1 < len(keep) else len(alive)
            for r in _advancing(alive, ns[i - 1], cap):
                if id(r) in slow:  # would advance, but only a slow engine can fly it
                    r.stopped = f"not evaluated at N = {n}: no fast engine (--generic-max-n {generic_max_n})"
            advancing = _advancing([r for r in alive if id(r) not in slow], ns[i - 1], cap)
            chosen = {id(r) for r in advancing}
            for r in alive:
                if id(r) not in chosen and r.stopped is None:
                    r.stopped = f"not among the best at N = {ns[i - 1]}"
            alive = advancing
        bar = progress_bar(total=len(alive) * sizes[n], enabled=progress, desc=f"N = {n}, {len(alive)} rule sets")
        for r in alive:
            doc = store.get(setting, r.candidate.key, f"n={n}") if store else None
            if doc is not None:
                r.evaluations[n] = Evaluation.from_json(doc)
                from_store += 1
                bar.update(sizes[n])
                continue
            e = evaluate_rules(r.candidate.rules, lattice=lattice, n=n, fuel=fuel, min_len=min_len)
            bar.update(sizes[n])
            r.evaluations[n] = e
            if store:
                store.put(setting, r.candidate.key, f"n={n}", e.to_json())
        bar.close()
        if robustness:
            from_store += _robustness_stage(alive, n, lattice=lattice, fuel=fuel, min_len=min_len, store=store,
                                            setting=setting, sample=robustness_sample, seed=robustness_seed,
                                            progress=progress)
        if mixing:
            from_store += _mixing_stage(alive, n, lattice=lattice, fuel=fuel, min_len=min_len, store=store,
                                        setting=setting, progress=progress)

    ranked = sorted(results, key=lambda r: rank_key(r, ns))
    return SearchResult(space, lattice, ns, fuel, min_len, tuple(keep), ranked, time.perf_counter() - start,
                        sizes, from_store)
