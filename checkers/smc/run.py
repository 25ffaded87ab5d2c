"""``check-safety --smc``: statistical model checking over independent uniform configurations.

The three modes of docs/smc.md, one loop: chunks of samples (:mod:`checkers.smc.sampler`)
are flown here (the kernel's threads), on a Dask cluster (``scheduler``) or read back from a
store (``store``), and consumed **in chunk order**, sample by sample, so a sequential rule
stops at the same sample whatever flew the chunks.

* ``epsilon``: the Okamoto sample size, fixed in advance; ``[p̂ ± ε]`` for P(LoS) and P(FE);
* ``max_p_los``: Wald's SPRT of ``P(LoS) ≤ R`` (indifference ``[R − δ, R + δ]``);
* ``relative_error``: Clopper–Pearson at doubling checkpoints with a union bound, until
  ``hi − lo ≤ 2·Q·p̂``.

Under a disturbance (SPEC §10) the event is "not robust" (a LoS, resp. a fuel emergency,
under some disturbance).  May import: ``models``, ``resolvers``, everything in
``checkers`` listed above ``smc`` in docs/layout.md.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Iterator

from models.dynamics import FUEL_EMERGENCY, LOSS_OF_SEPARATION
from models.errors import OptionError

from checkers.engines.base import HOLDS, UNKNOWN, VIOLATION
from checkers.results import RobustTally, Tally
from checkers.smc import stats
from checkers.smc.sampler import CHUNK, SmcJob, chunk_engine, fly_samples, share_space

__all__ = ["SmcOptions", "smc_engine", "run_smc", "SmcResult", "MODES", "DEFAULT_MAX_SAMPLES"]

MODES = ("epsilon", "max_p_los", "relative_error")
DEFAULT_MAX_SAMPLES = 1_000_000
DEFAULT_CONFIDENCE = 0.95


@dataclass(frozen=True, kw_only=True)
class SmcOptions:
    """The ``--smc`` options, checked (by :func:`checkers.api.resolve_safety`, with every other option)."""

    mode: str
    confidence: float
    epsilon: float | None = None
    max_p_los: float | None = None
    indifference: float | None = None
    relative_error: float | None = None
    max_samples: int = DEFAULT_MAX_SAMPLES

    @property
    def delta(self) -> float:
        return 1 - self.confidence

    def planned(self) -> int:
        """Samples the run may use: the Okamoto size (``epsilon``) or the budget."""
        if self.mode == "epsilon":
            return stats.okamoto_samples(epsilon=self.epsilon, confidence=self.confidence)
        return self.max_samples


# -- one chunk's figures ------------------------------------------------------------------
def _events(result, disturbed: bool) -> tuple[bool, bool]:
    """(LoS, FE) of one sample: undisturbed outcomes, or "not robust" under a disturbance."""
    if disturbed:
        return result.robust.loss_of_separation, result.robust.fuel_emergency
    return result.outcome == LOSS_OF_SEPARATION, result.outcome == FUEL_EMERGENCY


def chunk_figures(results: list, lattice, *, disturbed: bool, coins: list[bool] | None = None) -> dict:
    """A chunk's figures as plain data: its tally, robustness and where its events are (offsets).

    With ``coins`` (importance sampling) an event counts where its coin came up too (``Z``).
    """
    tally = Tally(lattice)
    los, fe = [], []
    robust = {"configurations": 0, LOSS_OF_SEPARATION: 0, FUEL_EMERGENCY: 0, "robust": 0}
    for k, r in enumerate(results):
        tally.add(r)
        a, b = _events(r, disturbed)
        if coins is not None:
            a, b = a and coins[k], False
        if a:
            los.append(k)
        if b:
            fe.append(k)
        if disturbed:
            robust["configurations"] += 1
            robust[LOSS_OF_SEPARATION] += a
            robust[FUEL_EMERGENCY] += b
            robust["robust"] += not (a or b)
    return {"size": len(results), "tally": {"configurations": tally.configurations, "outcomes": dict(tally.outcomes),
                                             "flown_by_dist": {str(d): f for d, f in tally.flown_by_dist.items()},
                                             "aircraft": tally.aircraft, "compute_seconds": tally.compute_seconds},
            "robust": robust if disturbed else None, "los": los, "fe": fe,
            "indices": [r.index for r in results if r.violation is not None or (disturbed and not r.robust.robust)][:5]}


def _flown(job: SmcJob, chunk: int, *, size: int = CHUNK, workers: int = 1) -> tuple[dict, list]:
    """Chunk ``chunk`` flown: its figures and its results."""
    results, coins = fly_samples(job, chunk, size=size, workers=workers)
    return chunk_figures(results, _lattice(job), disturbed=job.disturbance is not None, coins=coins), results


def _chunk_task(job: SmcJob, chunk: int, keep: bool, size: int = CHUNK) -> tuple[dict, list | None]:
    """A Dask task: one chunk flown; its figures, and its results when records or traces are asked for."""
    figures, results = _flown(job, chunk, size=size)
    return figures, (results if keep else None)


# -- the run ------------------------------------------------------------------------------------
@dataclass
class SmcResult:
    """What :func:`run_smc` found: the ``--json`` summary, and the SPRT's decision (``None`` in other modes)."""

    summary: dict
    decision: str | None


def smc_engine(o, *, resolver, lattice, disturbance) -> str:
    """The engine that flies the samples of the checked options ``o``: ``kernel`` or ``simulate``
    (``engine="auto"``: the kernel when it can fly them).

    Raises
    ------
    OptionError
        Another engine, or the kernel asked for where it cannot run.
    """
    engine = o.engine if o.engine != "auto" else chunk_engine(resolver=resolver, lattice=lattice, n=o.n, fuel=o.fuel,
                                                              disturbance=disturbance)
    if engine not in ("kernel", "simulate"):
        raise OptionError(f"{{smc}} flies its samples with the kernel or the simulator: {{engine}} {engine} "
                          "is not one of them")
    if engine == "kernel":
        from checkers.explore import kernel

        why = kernel.unavailable() or kernel.refuses(resolver=resolver, lattice=lattice, n=o.n, fuel=o.fuel)
        if why:
            raise OptionError(f"{{engine}} kernel: {why}")
    return engine


def run_smc(*, options, smc: SmcOptions, engine: str, space, resolver, disturbance, started: float | None = None,
            on_record=None, traces=None) -> SmcResult:
    """Run the statistical check of ``options`` (a checked :class:`~checkers.api.SafetyOptions`)
    with ``engine`` (:func:`smc_engine`'s choice).

    ``on_record(result)`` is called for each sample used, in order (the ``--results`` writer);
    ``traces`` (a :class:`~checkers.traces.writer.TraceWriter`) the first violations.
    """
    from checkers.progress import progress_bar

    started = time.perf_counter() if started is None else started
    o = options
    lattice = space.lattice
    if engine == "kernel":
        from checkers.explore import kernel

        kernel.ensure_compiled()
    importance, why_plain = _importance(smc, space=space, resolver=resolver, disturbance=disturbance)
    job = SmcJob(lattice_spec=lattice.spec, vertices=tuple(lattice.coords), n=o.n, min_len=o.min_len, fuel=o.fuel,
                 resolver=resolver, engine=engine, seed=o.seed, disturbance=disturbance,
                 importance=importance is not None)
    share_space(job, space)
    disturbed = disturbance is not None
    keep = on_record is not None or (traces is not None and traces.folder is not None)
    planned = smc.planned()
    tally = Tally(lattice)
    robust = RobustTally(disturbance, o.n, limit=o.max_traces) if disturbed else None
    rule = _Rule(smc, scale=None if importance is None else importance.mean_conflicts)
    used = los_total = fe_total = 0
    first: int | None = None
    complete = True
    bar = progress_bar(total=planned, enabled=bool(o.progress), desc=f"N={o.n} smc")
    chunks_flown = chunks_stored = 0
    source = _chunks(job, o, planned=planned, keep=keep, workers=o.workers)
    try:
        for chunk, figures, results, stored in source:
            chunks_flown += not stored
            chunks_stored += stored
            take = min(figures["size"], planned - used)
            stop_at = rule.consume(figures["los"], figures["fe"], used, take)
            if stop_at is not None:
                take = stop_at
            if take < figures["size"]:  # the rule stopped inside this chunk: its figures up to there
                figures, results = _flown(job, chunk, size=take, workers=_threads(o.workers))
            _merge(tally, figures["tally"])
            if results is not None:
                for r in results:
                    if robust is not None:
                        robust.add(r.robust)
                    _write(r, on_record, traces, disturbed)
            elif robust is not None:
                _merge_robust(robust, figures["robust"])
            if first is None and figures["indices"]:
                first = figures["indices"][0]
            los_total += len([k for k in figures["los"] if k < take])
            fe_total += len([k for k in figures["fe"] if k < take])
            used += take
            bar.update(take)
            if rule.done or used >= planned:
                break
    except KeyboardInterrupt:
        complete = False
    finally:
        source.close()
        bar.close()
    estimate = rule.estimate(samples=used, los=los_total, fe=fe_total)
    decision = rule.decision if smc.mode == "max_p_los" else None
    if smc.mode == "max_p_los":
        verdict = {stats.ACCEPT: HOLDS, stats.REJECT: VIOLATION}.get(decision, UNKNOWN)
    else:
        verdict = VIOLATION if los_total + fe_total else HOLDS
    summary = {
        "lattice": lattice.spec, "n": o.n, "fuel": o.fuel, "min_len": o.min_len,
        "resolver": o.resolver if isinstance(o.resolver, str) else resolver.name,
        **{k: v for k, v in tally.metrics().items() if k not in ("min_distance", "min_distance_count")},
        "elapsed_seconds": time.perf_counter() - started,
        "vertices": lattice.size, "engine": engine, "verdict": verdict if complete else "interrupted",
        "space": space.count, "sample": None, "seed": o.seed, "first_violation": first,
        "complete": complete,
        "smc": {"mode": smc.mode, "chunk": CHUNK, "chunks_flown": chunks_flown, "chunks_stored": chunks_stored,
                "planned": planned, "scheduler": o.scheduler},
        "estimate": estimate,
    }
    if smc.mode == "relative_error":
        estimate["variance_reduction"] = (
            {"method": "importance sampling over conflicting plan pairs (Karp-Luby-Madras), docs/smc.md",
             "mean_conflicting_pairs": importance.mean_conflicts, "conflicting_weight": str(importance.total),
             "samples_are_uniform": False} if importance is not None else {"method": None, "why_not": why_plain})
    if robust is not None:
        summary["disturbance"] = disturbance.as_dict()
        summary["robustness"] = robust.as_dict()
    return SmcResult(summary, decision)


def _importance(smc: SmcOptions, *, space, resolver, disturbance):
    """``(sampler, None)`` when ``--relative-error``'s importance sampler applies and needs fewer
    samples than plain Monte Carlo (``E[m] < 1``), else ``(None, why not)``."""
    if smc.mode != "relative_error":
        return None, None
    from checkers.smc.conflicts import pair_sampler, refusal

    why = refusal(resolver=resolver, space=space, disturbance=disturbance, min_distance=None)
    if why is not None:
        return None, why
    sampler = pair_sampler(space, resolver)
    if sampler.total == 0:
        return None, "no plan pair conflicts: every configuration flies its nominal paths"
    if sampler.mean_conflicts >= 1:
        return None, (f"E[conflicting pairs] = {sampler.mean_conflicts:.3f} >= 1: importance sampling would need "
                      "more samples than plain Monte Carlo")
    return sampler, None


def _merge(tally: Tally, t: dict) -> None:
    tally.merge(configurations=t["configurations"], outcomes=t["outcomes"],
                flown_by_dist={int(d): f for d, f in t["flown_by_dist"].items()}, aircraft=t["aircraft"],
                compute_seconds=t["compute_seconds"])


def _merge_robust(robust: RobustTally, r: dict) -> None:
    robust.configurations += r["configurations"]
    robust.robust += r["robust"]
    for kind in (LOSS_OF_SEPARATION, FUEL_EMERGENCY):
        robust.counts[kind] += r[kind]


def _write(result, on_record, traces, disturbed: bool) -> None:
    if on_record is not None:
        on_record(result)
    if traces is not None and traces.folder is not None:
        if disturbed:
            if not result.robust.robust:
                kinds = [k for k, hit in ((LOSS_OF_SEPARATION, result.robust.loss_of_separation),
                                          (FUEL_EMERGENCY, result.robust.fuel_emergency)) if hit]
                traces.add_robust({k: [result.robust] for k in kinds}, _SpaceOf(result))
        elif result.violation is not None:
            traces.add(result.violation, result.configuration, run=result.run)


class _SpaceOf:
    """The one configuration of ``result`` as the space :func:`witness_runs` unranks from."""

    def __init__(self, result) -> None:
        self._conf = result.configuration

    def unrank(self, index: int):
        return self._conf


def _chunks(job: SmcJob, o, *, planned: int, keep: bool, workers) -> Iterator[tuple[int, dict, list | None, bool]]:
    """``(chunk, figures, results or None, from the store)`` in chunk order, until the caller stops."""
    count = -(-planned // CHUNK)
    store = None
    if o.store is not None:
        from checkers.smc.store import SmcStore

        store = SmcStore(o.store, job)
    try:
        if o.scheduler is not None:
            yield from _on_dask(job, o.scheduler, count, keep, store, planned)
            return
        for c in range(count):
            got = store.get(c) if store is not None else None
            if got is not None:
                yield c, got, None, True
                continue
            size = min(CHUNK, planned - c * CHUNK)  # the last chunk's draws past the plan are never used
            figures, results = _flown(job, c, size=size, workers=_threads(workers))
            if store is not None:
                store.put(c, figures)
            yield c, figures, results if keep else None, False
    finally:
        if store is not None:
            store.close()


def _lattice(job: SmcJob):
    from checkers.smc.sampler import _space

    return _space(job).lattice


def _threads(workers) -> int:
    from checkers.explore import kernel

    return kernel.thread_count(workers)


def _on_dask(job: SmcJob, address: str, count: int, keep: bool, store, planned: int) -> Iterator[tuple[int, dict, list | None, bool]]:
    """Chunks as Dask tasks, a window of them in flight, yielded in chunk order."""
    from checkers.campaigns.executors import DaskExecutor

    executor = DaskExecutor(address=address)
    client = executor.client
    window = 2 * executor.workers
    pending: dict[int, Any] = {}
    stored: dict[int, dict] = {}
    try:
        nxt = 0

        def fill() -> None:
            nonlocal nxt
            while nxt < count and len(pending) < window:
                got = store.get(nxt) if store is not None else None
                if got is not None:
                    stored[nxt] = got
                else:
                    pending[nxt] = client.submit(_chunk_task, job, nxt, keep, min(CHUNK, planned - nxt * CHUNK),
                                                 pure=False)
                nxt += 1
                if got is not None and len(stored) > window:
                    return

        for c in range(count):
            fill()
            if c in stored:
                yield c, stored.pop(c), None, True
                continue
            figures, results = pending.pop(c).result()
            if store is not None:
                store.put(c, figures)
            yield c, figures, results, False
    finally:
        client.cancel(list(pending.values()))
        executor.close()


class _Rule:
    """The stopping rule and the estimate of one mode, fed the events in sample order."""

    def __init__(self, smc: SmcOptions, *, scale: float | None = None) -> None:
        self.smc = smc
        #: importance sampling: P(LoS) = scale · (the mean of the samples' Z)
        self.scale = scale
        self.decision = stats.UNDECIDED
        self.done = False
        self.los = 0
        self.sprt = None
        if smc.mode == "max_p_los":
            d = 1 - smc.confidence
            self.sprt = stats.Sprt(smc.max_p_los - smc.indifference, smc.max_p_los + smc.indifference, d, d)
        self.checkpoints = (stats.relative_checkpoints(first=CHUNK, delta=smc.delta, budget=smc.max_samples)
                            if smc.mode == "relative_error" else [])
        self.at = 0  # the next checkpoint
        self.level = smc.delta  # the error budget of the interval reported

    def consume(self, los: list[int], fe: list[int], before: int, take: int) -> int | None:
        """Feed samples ``before .. before+take-1`` (events at offsets ``los``); where the rule stopped, if it did."""
        hits = set(k for k in los if k < take)
        if self.sprt is not None:
            for k in range(take):
                if self.sprt.add(k in hits) != stats.UNDECIDED:
                    self.decision, self.done = self.sprt.decision, True
                    return k + 1
            return None
        if self.checkpoints:
            start = self.los
            self.los += len(hits)
            while self.at < len(self.checkpoints) and self.checkpoints[self.at][0] <= before + take:
                n, level = self.checkpoints[self.at]
                k = start + sum(1 for x in hits if before + x < n)
                self.at += 1
                self.level = level
                lo, hi = stats.clopper_pearson(successes=k, samples=n, delta=level)
                if k and hi - lo <= 2 * self.smc.relative_error * k / n:
                    self.done = True
                    self.decision = "reached"
                    self.los = k
                    return n - before
            return None
        return None

    def estimate(self, *, samples: int, los: int, fe: int) -> dict:
        smc = self.smc
        out = {"p_loss_of_separation": los / samples if samples else None, "interval": None,
               "p_fuel_emergency": fe / samples if samples else None, "interval_fe": None,
               "confidence": smc.confidence, "samples": samples}
        if not samples:
            return {**out, "method": smc.mode}
        if smc.mode == "epsilon":
            out["interval"] = list(stats.okamoto_interval(successes=los, samples=samples, epsilon=smc.epsilon))
            out["interval_fe"] = list(stats.okamoto_interval(successes=fe, samples=samples, epsilon=smc.epsilon))
            out["method"] = (f"okamoto: n = ceil(ln(2/(1-C)) / (2 eps^2)) fixed in advance, [p - eps, p + eps] "
                             f"for each of P(LoS) and P(FE), eps = {smc.epsilon}")
            out["epsilon"] = smc.epsilon
        elif smc.mode == "max_p_los":
            s = self.sprt
            out["interval"] = list(stats.clopper_pearson(successes=los, samples=samples, delta=smc.delta))
            out["interval_fe"] = list(stats.clopper_pearson(successes=fe, samples=samples, delta=smc.delta))
            out["method"] = ("sprt: Wald's sequential probability ratio test, alpha = beta = 1 - C; intervals "
                             "Clopper-Pearson at the stopping sample, descriptive (not adjusted for the stopping)")
            out["test"] = {"hypothesis": f"p_loss_of_separation <= {smc.max_p_los}", "decision": self.decision,
                           "p0": s.p0, "p1": s.p1, "alpha": s.alpha, "beta": s.beta, "llr": s.llr,
                           "accept_below": s.lower, "reject_above": s.upper, "max_samples": smc.max_samples}
        else:
            level = self.level
            c = 1.0 if self.scale is None else self.scale
            lo, hi = stats.clopper_pearson(successes=los, samples=samples, delta=level)
            out["interval"] = [c * lo, min(1.0, c * hi)]
            p = c * los / samples
            out["p_loss_of_separation"] = p
            if self.scale is None:
                out["interval_fe"] = list(stats.clopper_pearson(successes=fe, samples=samples, delta=level))
            else:  # the importance samples say nothing about fuel emergencies
                out["p_fuel_emergency"] = None
            out["method"] = ("sequential clopper-pearson: checkpoints at 4096 * 2^j samples, level "
                             "1 - 6 delta / (pi^2 (j+1)^2) at checkpoint j (union bound: coverage >= C at whichever "
                             "checkpoint stops), stop when hi - lo <= 2 Q p")
            out["relative_error"] = smc.relative_error
            out["reached"] = self.done
            # Plain Monte Carlo under the same sequential rule at the estimated p (beyond the budget: None),
            # and the fixed size it would need if p were known (normal approximation), for scale.
            out["plain_samples"] = stats.sequential_need(p=p, q=smc.relative_error, delta=smc.delta, first=CHUNK,
                                                         budget=2 ** 62)
            out["plain_samples_if_p_known"] = stats.plain_relative_samples(p=p, q=smc.relative_error,
                                                                           confidence=smc.confidence)
        return out
