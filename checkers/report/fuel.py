"""P(fuel emergency) against the fuel load: the paper's Figure 5 as a curve.

With the paper's fuel (20 edges) no resolver of our model runs out of fuel; with a fuel
load close to the plan length every detour makes an aircraft late.  The curve covers
every fuel load from the longest plan length of the space (below it some aircraft cannot
land at all, whatever the resolver) up to the run's ``--fuel``.

Two ways to get it, both exact:

* **Resolvers whose decisions do not read the fuel** (implicit, collaborative and their
  variants: ``"fuel" not in resolver.options()``).  The simulator and the explorers run
  fuel-free and apply the fuel only when classifying (SPEC §8,
  :func:`models.dynamics.classify`), so one run at fuel ``F`` decides every fuel ``f ≤ F``
  (:func:`outcome_at_fuel`).  The curve costs nothing beyond the campaign it is read from.
* **Strategic** plans within the fuel, so each fuel is a different resolver.  It runs out
  of fuel at ``f`` exactly when no conflict-free plan lands everyone within ``f``
  (:meth:`resolvers.strategic.StrategicResolver.plan_for`: otherwise it flies a plan
  within ``f``).  That is monotone in ``f``: the plan found at fuel ``F``, whose last
  landing is ``m``, is a plan within every ``f ≥ m``; below ``m``,
  :func:`strategic_fuel_curve` solves :func:`~resolvers.strategic.strategic_optimum` at
  ``m − 1, m − 2, …`` and stops at the first fuel without a plan (none below it either).
  One assumption: where a plan within ``f`` exists, the MIP finds one inside its time
  limit (it always did at ``F``; a run that did not would count as a fuel emergency).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable, Sequence

from models.dynamics import FUEL_EMERGENCY, LOSS_OF_SEPARATION, SAFE
from models.traffic import ConfigurationSpace

from checkers.results import ConfigResult

__all__ = ["fuel_loads", "fuel_independent", "outcome_at_fuel", "FuelCurve", "strategic_fuel_curve"]


def fuel_loads(space: ConfigurationSpace, *, fuel: int) -> tuple[int, ...]:
    """The fuel loads of the curve: the longest plan length of ``space`` up to ``fuel``.

    Empty when ``fuel`` is below the longest plan length (SPEC §3: such an aircraft can
    never land in time).  Complexity: O(number of flight plans).
    """
    longest = max(space.lattice.dist(p.origin, p.destination) for p in space.plans)
    return tuple(range(longest, fuel + 1))


def fuel_independent(resolver) -> bool:
    """Whether ``resolver``'s decisions ignore the fuel (its options, which a trace must
    carry to replay it, then do not name one)."""
    return "fuel" not in resolver.options()


def outcome_at_fuel(result: ConfigResult, fuel: int) -> str:
    """The outcome ``result``'s run has with ``fuel`` no larger than the fuel it was run
    with, for a resolver whose decisions ignore the fuel (SPEC §8's classification).

    A loss of separation at ``t > fuel`` leaves aircraft airborne at ``fuel``; a safe run
    whose last landing is after ``fuel`` is late; a fuel emergency stays one.
    """
    if result.outcome == LOSS_OF_SEPARATION:
        return LOSS_OF_SEPARATION if result.los.t <= fuel else FUEL_EMERGENCY
    if result.outcome == SAFE:
        return SAFE if max(result.flown, default=0) <= fuel else FUEL_EMERGENCY
    return FUEL_EMERGENCY


@dataclass
class FuelCurve:
    """Fuel emergencies per fuel load over a stream of results (fuel-independent resolvers)."""

    fuels: tuple[int, ...]
    configurations: int = 0
    emergencies: list[int] = field(default_factory=list)

    def __post_init__(self) -> None:
        if not self.emergencies:
            self.emergencies = [0] * len(self.fuels)

    def add(self, result: ConfigResult) -> None:
        """Count ``result`` at every fuel load.  Complexity :math:`O(N + len(fuels))`."""
        self.configurations += 1
        for k, f in enumerate(self.fuels):
            if outcome_at_fuel(result, f) == FUEL_EMERGENCY:
                self.emergencies[k] += 1

    def as_dict(self, *, set_text: str, method: str) -> dict:
        """The JSON form kept in ``summary.json`` (and read back by the report)."""
        c = self.configurations
        return {"fuels": list(self.fuels), "fuel_emergency": list(self.emergencies), "configurations": c,
                "p_fuel_emergency": [k / c if c else 0.0 for k in self.emergencies], "set": set_text,
                "method": method}


def _least_fuel(lattice, configuration, *, fuels: Sequence[int], top: int, solver: str,
                time_limit: float | None) -> tuple[int | None, int]:
    """The least fuel of ``fuels`` with a conflict-free plan (``None``: none up to ``top``), and MIP calls made."""
    from resolvers.strategic import strategic_optimum

    opt = strategic_optimum(lattice, configuration, fuel=top, solver=solver, time_limit=time_limit)
    if opt.plan is None:
        return None, 1
    least = max(opt.plan.landing_times, default=0)
    calls = 1
    for f in range(least - 1, fuels[0] - 1, -1):
        calls += 1
        if strategic_optimum(lattice, configuration, fuel=f, solver=solver, time_limit=time_limit).plan is None:
            break
        least = f
    return max(least, fuels[0]), calls


def strategic_fuel_curve(
    space: ConfigurationSpace, indices: Iterable[int], *, fuels: Sequence[int], set_text: str,
    solver: str = "cbc", time_limit: float | None = 60.0, on_done=None,
) -> dict:
    """The strategic resolver's curve over ``indices`` of ``space`` (see the module docstring).

    ``on_done(k)`` is called after each configuration (progress).  Complexity: one
    :func:`~resolvers.strategic.strategic_optimum` at the largest fuel per configuration,
    plus one per fuel load between its plan's last landing and the least feasible fuel.
    """
    fuels = tuple(fuels)
    curve = FuelCurve(fuels)
    calls = 0
    for i in indices:
        least, k = _least_fuel(space.lattice, space.unrank(i), fuels=fuels, top=fuels[-1], solver=solver,
                               time_limit=time_limit)
        calls += k
        curve.configurations += 1
        for j, f in enumerate(fuels):
            if least is None or f < least:
                curve.emergencies[j] += 1
        if on_done is not None:
            on_done(1)
    doc = curve.as_dict(set_text=set_text, method="least fuel with a conflict-free plan, per configuration")
    doc["optimum_calls"] = calls
    return doc
