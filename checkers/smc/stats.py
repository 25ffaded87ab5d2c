"""The statistics of ``check-safety --smc`` (docs/smc.md): sample sizes, intervals, Wald's SPRT.

Pure functions of counts, no simulation: each is written out from its textbook form and
tested against exact values (``tests/test_smc.py``).

* :func:`okamoto_samples` — the sample size fixed in advance for a half-width ``ε`` at
  confidence ``C`` (Okamoto 1959 / Chernoff–Hoeffding: ``P(|p̂ − p| ≥ ε) ≤ 2·exp(−2nε²)``);
* :func:`clopper_pearson` — the exact (conservative) binomial interval;
* :class:`Sprt` — Wald's sequential probability ratio test of ``p ≤ p0`` against ``p ≥ p1``;
* :func:`relative_checkpoints` — the sample counts and error budgets of the sequential
  Clopper–Pearson rule of ``--relative-error`` (a union bound over checkpoints keeps the
  coverage whatever the stopping time).

May import: the standard library and scipy (the beta quantiles of Clopper–Pearson).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["okamoto_samples", "okamoto_interval", "clopper_pearson", "Sprt", "ACCEPT", "REJECT", "UNDECIDED",
           "relative_checkpoints", "plain_relative_samples", "sequential_need"]

ACCEPT, REJECT, UNDECIDED = "accept", "reject", "undecided"


def okamoto_samples(*, epsilon: float, confidence: float) -> int:
    """The smallest ``n`` with ``2·exp(−2nε²) ≤ 1 − C``: ``⌈ln(2/(1−C)) / (2ε²)⌉``.

    Parameters
    ----------
    epsilon : float
        The half-width, ``0 < ε < 1``.
    confidence : float
        ``0 < C < 1``.

    Returns
    -------
    int
        The sample size; then ``[p̂ − ε, p̂ + ε]`` covers ``p`` with probability at least ``C``.
    """
    return math.ceil(math.log(2 / (1 - confidence)) / (2 * epsilon * epsilon))


def okamoto_interval(*, successes: int, samples: int, epsilon: float) -> tuple[float, float]:
    """``[p̂ − ε, p̂ + ε]`` cut to ``[0, 1]`` (``p̂ = successes / samples``)."""
    p = successes / samples
    return max(0.0, p - epsilon), min(1.0, p + epsilon)


def clopper_pearson(*, successes: int, samples: int, delta: float) -> tuple[float, float]:
    """The Clopper–Pearson interval: coverage at least ``1 − delta`` for every ``p``.

    ``lo = Beta⁻¹(δ/2; k, n−k+1)`` (0 for ``k = 0``), ``hi = Beta⁻¹(1−δ/2; k+1, n−k)`` (1 for
    ``k = n``).
    """
    from scipy.stats import beta

    k, n = successes, samples
    lo = 0.0 if k == 0 else float(beta.ppf(delta / 2, k, n - k + 1))
    hi = 1.0 if k == n else float(beta.ppf(1 - delta / 2, k + 1, n - k))
    return lo, hi


@dataclass
class Sprt:
    """Wald's SPRT of ``H0: p ≤ p0`` against ``H1: p ≥ p1`` with error rates ``alpha``, ``beta``.

    :meth:`add` one Bernoulli observation at a time; :attr:`decision` is :data:`ACCEPT`
    (``H0``: ``p ≤ R`` accepted) once the log-likelihood ratio falls to
    ``ln(β/(1−α))``, :data:`REJECT` once it reaches ``ln((1−β)/α)``, else :data:`UNDECIDED`.
    """

    p0: float
    p1: float
    alpha: float
    beta: float
    llr: float = 0.0
    samples: int = 0
    successes: int = 0
    decision: str = UNDECIDED

    def __post_init__(self) -> None:
        if not 0 < self.p0 < self.p1 < 1:
            raise ValueError(f"the SPRT needs 0 < p0 < p1 < 1, not p0={self.p0}, p1={self.p1}")
        self._up = math.log(self.p1 / self.p0)
        self._down = math.log((1 - self.p1) / (1 - self.p0))
        self.upper = math.log((1 - self.beta) / self.alpha)
        self.lower = math.log(self.beta / (1 - self.alpha))

    def add(self, success: bool) -> str:
        """Take one observation (ignored once decided); the decision after it."""
        if self.decision != UNDECIDED:
            return self.decision
        self.samples += 1
        self.successes += int(success)
        self.llr += self._up if success else self._down
        if self.llr >= self.upper:
            self.decision = REJECT
        elif self.llr <= self.lower:
            self.decision = ACCEPT
        return self.decision


def relative_checkpoints(*, first: int, delta: float, budget: int) -> list[tuple[int, float]]:
    """``(n_j, δ_j)``: the sample counts ``first·2^j`` (the last cut to ``budget``) and error budgets.

    ``δ_j = δ·6 / (π²·(j+1)²)`` sums to less than ``δ`` (Σ 1/k² = π²/6): the Clopper–Pearson
    intervals of level ``1 − δ_j`` at the checkpoints all cover at once with probability at
    least ``1 − δ`` (union bound), so the interval reported where the rule stops covers with
    probability at least ``C = 1 − δ``, whichever checkpoint that is.  (The slowly decaying
    ``1/k²`` costs less at the late checkpoints, where rare events stop, than ``2^−k`` would.)
    """
    out: list[tuple[int, float]] = []
    n, j = first, 0
    while True:
        out.append((min(n, budget), delta * 6 / (math.pi ** 2 * (j + 1) ** 2)))
        if n >= budget:
            return out
        n, j = 2 * n, j + 1


def plain_relative_samples(*, p: float, q: float, confidence: float) -> int | None:
    """Plain Monte Carlo's sample size for a relative half-width ``Q`` at confidence ``C`` and
    probability ``p`` (normal approximation ``z²(1−p)/(Q²p)``), the yardstick of docs/smc.md."""
    if p <= 0:
        return None
    from statistics import NormalDist

    z = NormalDist().inv_cdf(1 - (1 - confidence) / 2)
    return math.ceil(z * z * (1 - p) / (q * q * p))


def sequential_need(*, p: float, q: float, delta: float, first: int, budget: int) -> int | None:
    """The samples plain Monte Carlo would take under the same sequential rule at probability ``p``.

    The first checkpoint of :func:`relative_checkpoints` where the Clopper–Pearson interval of
    ``round(p·n)`` successes meets ``hi − lo ≤ 2·q·p̂`` (the expected stopping point); ``None``
    if none within ``budget`` or ``p = 0``.  The yardstick ``--relative-error`` reports.
    """
    if p <= 0:
        return None
    for n, level in relative_checkpoints(first=first, delta=delta, budget=budget):
        k = round(p * n)
        if k:
            lo, hi = clopper_pearson(successes=k, samples=n, delta=level)
            if hi - lo <= 2 * q * k / n:
                return n
    return None
