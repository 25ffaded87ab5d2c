"""Probabilities as exact polynomials in p (check-probability --parametric)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from checkers.api._common import _html_table


# -- probabilities as polynomials in p (check-probability --parametric) ------------------------
@dataclass(frozen=True)
class ParametricReport:
    """P_LoS and P_FE as exact polynomials in the delay probability p (``check-probability --parametric``).

    ``per_configuration[index] = (los, fe)``: integer coefficients of ``p^0, p^1, …``
    (trimmed; the zero polynomial is ``(0,)``).  ``mean_los`` / ``mean_fe``: the scenario
    means, :class:`~fractions.Fraction` coefficients.  Evaluate, differentiate and bound
    them with :func:`polynomial_value`, :func:`polynomial_derivative`,
    :func:`polynomial_bounds`; :func:`largest_tolerable_p` is ``--target``.
    """

    n: int
    resolver: str
    per_configuration: dict[int, tuple[tuple[int, ...], tuple[int, ...]]]
    mean_los: tuple[Any, ...]
    mean_fe: tuple[Any, ...]
    complete: bool

    def _repr_html_(self) -> str:
        rows: list[tuple[str, object]] = [("n", self.n), ("resolver", self.resolver),
                                          ("configurations", f"{len(self.per_configuration):,}"),
                                          ("complete", self.complete),
                                          ("mean P_LoS(p), coefficients of p^0, p^1, ...", _coefficients(self.mean_los)),
                                          ("mean P_FE(p), coefficients of p^0, p^1, ...", _coefficients(self.mean_fe))]
        return _html_table(rows, caption="probability_polynomials")


def _coefficients(poly: tuple[Any, ...]) -> str:
    shown = ", ".join(str(c) for c in poly[:6])
    return shown + (f", ... ({len(poly)} coefficients)" if len(poly) > 6 else "")


def probability_polynomials(n: int = 2, *, lattice: Any = "hex:2", resolver: str = "implicit", rules: Any = None,
                            fuel: int = 20, min_len: int = 4, sample: int | None = None, seed: int = 0,
                            engine: str = "exact", workers: int | None = None) -> ParametricReport:
    """``check-probability --parametric`` as a function.

    Parameters
    ----------
    n, lattice, resolver, rules, fuel, min_len, sample, seed, engine, workers
        As the command's options (``rules``: a rules file for the implicit resolver;
        ``sample``: a seeded sample of that many configurations; ``engine``: exact or storm).

    Returns
    -------
    ParametricReport

    Raises
    ------
    OptionError
        An engine that cannot take the request (``simulate``; ``storm`` without its
        parametric builder), as the command refuses it.
    """
    from models.lattice import parse_lattice
    from models.traffic import ConfigurationSpace
    from resolvers.registry import make_resolver
    from resolvers.rules import load_rules

    from checkers.probability.base import ProbabilityRequest, engine_named, run_probabilities

    lat = parse_lattice(lattice) if isinstance(lattice, str) else lattice
    space = ConfigurationSpace(lat, n, min_len=min_len)
    indices = space.sample_indices(sample, seed) if sample is not None else range(len(space))
    options: dict[str, Any] = {"rules": load_rules(rules)} if rules is not None else {}
    if resolver == "strategic":
        options["fuel"] = fuel
    request = ProbabilityRequest(lattice=lat, space=space, resolver=make_resolver(resolver, **options),
                                 resolver_name=resolver, fuel=fuel, min_len=min_len, indices=indices, p_delay=(),
                                 workers=workers, parametric="delay")
    per: dict[int, tuple[tuple[int, ...], tuple[int, ...]]] = {}

    def keep(r: Any) -> None:  # a parametric request: both polynomials are set
        per[r.index] = (r.los_polynomial, r.fe_polynomial)

    report = run_probabilities(engine_named(engine, request), request, on_result=keep)
    means = report.mean_polynomials() or ((0,), (0,))
    return ParametricReport(n=n, resolver=resolver, per_configuration=per, mean_los=means[0], mean_fe=means[1],
                            complete=report.complete)
