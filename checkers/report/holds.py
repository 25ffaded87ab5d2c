"""The holds section of ``compare-resolvers`` (SPEC §11): the paper's claim about holds, checked.

The paper left holds out "because we made experiments with that feature and the results
were worse" (§3 of PAPER.md).  Each row is one resolver with one hold option, against the
paper's table at the same N, in the five columns the claim needs: loss of separation, fuel
emergencies (livelocks), mean inefficiency (a hold counts as time), robustness to one delay
(SPEC §10: configurations with a one-delay witness of a loss or a fuel emergency) and the
mean P(LoS) under random delays at ``p`` (SPEC §10, exact engine).  Every figure comes from
the public API (:func:`checkers.api.check_safety`) or the probability engines, so the
section is what ``check-safety`` and ``check-probability`` would print for the same rows.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from fractions import Fraction
from pathlib import Path
from typing import Sequence

from models.lattice import Lattice
from models.traffic import ConfigurationSpace
from resolvers.registry import make_resolver
from resolvers.rules import DEFAULT_RULES, RightOfWay

__all__ = ["HOLD_VARIANTS", "HoldsRow", "holds_row", "holds_markdown", "holds_section"]

#: ``(label, resolver, rules, holds)``: the paper's table first, then each hold option.
HOLD_VARIANTS: tuple[tuple[str, str, RightOfWay | None, bool], ...] = (
    ("implicit, paper's table (hold = never)", "implicit", DEFAULT_RULES, False),
    ("implicit, hold = fallback", "implicit", DEFAULT_RULES.with_(hold="fallback", name="hold-fallback"), False),
    ("implicit, hold = give_way", "implicit", DEFAULT_RULES.with_(hold="give_way", name="hold-give-way"), False),
    ("collaborative (no holds)", "collaborative", None, False),
    ("collaborative --holds", "collaborative", None, True),
)


@dataclass(frozen=True, kw_only=True)
class HoldsRow:
    """One resolver and hold option at one N (counts over ``configurations``)."""

    label: str
    n: int
    set: str
    configurations: int
    loss_of_separation: int
    fuel_emergency: int
    livelock: int
    inefficiency: float | None
    delay_loss: int
    delay_fuel: int
    delay_not_robust: int
    p: float
    p_loss_of_separation: float | None
    engine: str
    seconds: float

    def as_dict(self) -> dict:
        return asdict(self)


def _run(space, resolver, *, fuel: int, indices, disturbance=None):
    """One check as ``check-safety --engine auto`` runs it (the engine registry's choice)."""
    from checkers.engines.base import Request, choose

    request = Request(space=space, resolver=resolver, fuel=fuel, indices=indices, disturbance=disturbance)
    choice = choose(request)
    return choice.engine.name, choice.engine.run(request)


def holds_row(lattice: Lattice, label: str, resolver: str, rules: RightOfWay | None, holds: bool, n: int, *,
              fuel: int, min_len: int, sample: int | None, seed: int, p: Fraction,
              p_sample: int | None) -> HoldsRow:
    """The row of one hold variant: the check of ``check-safety`` in a perfect world and with
    one delay (``--delays 1``), and the exact mean P(LoS) at ``p`` on at most ``p_sample``
    configurations (``check-probability``).

    Complexity: two campaigns over the set (the kernel for the implicit rules, the simulator
    or the branching explorer otherwise) and one Markov chain per configuration of the
    P(LoS) sample.
    """
    from models.disturbance import Delays

    from checkers.probability.base import ProbabilityRequest, engine_named, run_probabilities

    started = time.perf_counter()
    space = ConfigurationSpace(lattice, n, min_len=min_len)
    options = {"rules": rules} if rules is not None else {}
    if holds:
        options["holds"] = True
    obj = make_resolver(resolver, **options)
    sampled = sample is not None and sample < len(space)
    indices = space.sample_indices(sample, seed) if sampled else range(len(space))
    engine, perfect = _run(space, obj, fuel=fuel, indices=indices)
    _, delayed = _run(space, obj, fuel=fuel, indices=indices, disturbance=Delays(1))
    robust = delayed.stats["robustness"]
    if p_sample is not None and p_sample < len(space):
        chain_set, which = space.sample_indices(p_sample, seed), f"sample of {p_sample:,}"
    else:
        chain_set, which = range(len(space)), "exhaustive"
    request = ProbabilityRequest(lattice=lattice, space=space, resolver=obj, resolver_name=resolver, fuel=fuel,
                                 min_len=min_len, indices=chain_set, p_delay=(p,))
    prob = run_probabilities(engine_named("exact", request), request)
    tally = perfect.tally
    outcomes = tally.outcomes
    return HoldsRow(
        label=label, n=n, set=(f"sample of {sample:,} (seed {seed})" if sampled else "exhaustive")
        + f"; P(LoS) on {which}", configurations=tally.configurations,
        loss_of_separation=outcomes["loss_of_separation"], fuel_emergency=outcomes["fuel_emergency"],
        livelock=outcomes["livelock"], inefficiency=tally.inefficiency,
        delay_loss=robust["loss_of_separation"], delay_fuel=robust["fuel_emergency"],
        delay_not_robust=robust["configurations"] - robust["robust"], p=float(p),
        p_loss_of_separation=prob.mean_los(0), engine=engine, seconds=time.perf_counter() - started,
    )


def holds_markdown(rows: Sequence[HoldsRow]) -> list[str]:
    """The section's table: one line per row, counts with their share of the set."""
    def share(k: int, total: int) -> str:
        return f"{k:,} ({100 * k / total:.2f} %)" if total else "-"

    out = ["| N | resolver, hold option | configurations | LoS | fuel emergencies (livelock) | inefficiency | "
           "not robust to one delay (LoS, FE) | mean P(LoS) at p |",
           "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        ineff = "-" if r.inefficiency is None else f"{r.inefficiency:.4f}"
        p_los = "-" if r.p_loss_of_separation is None else f"{r.p_loss_of_separation:.4g} (p = {r.p:g})"
        out.append(f"| {r.n} | {r.label} | {r.configurations:,} | {share(r.loss_of_separation, r.configurations)} | "
                   f"{share(r.fuel_emergency, r.configurations)} ({r.livelock:,}) | {ineff} | "
                   f"{share(r.delay_not_robust, r.configurations)} ({r.delay_loss:,}, {r.delay_fuel:,}) | {p_los} |")
    return out


def holds_section(index: Path, rows: Sequence[HoldsRow]) -> None:
    """Append the holds section to the report's ``index`` (and nothing else)."""
    lines = ["", "## Holds (SPEC §11): the paper's claim that holds made the results worse", "",
             "The paper left holds out: \"we made experiments with that feature and the results were worse\" "
             "(§3). Each hold option against the paper's table, per resolver and N: losses of separation, fuel "
             "emergencies (livelocks), mean inefficiency (a hold counts as time), configurations with a one-delay "
             "witness of a loss or a fuel emergency (SPEC §10), and the mean exact P(LoS) when every aircraft is "
             "a step late with probability p in each step.", "", *holds_markdown(rows), "",
             "Sets: " + "; ".join(sorted({f"N={r.n}: {r.set}" for r in rows})) + ".", ""]
    with open(index, "a") as f:
        f.write("\n".join(lines))
