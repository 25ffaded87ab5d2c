"""The ``storm`` engine: the Storm probabilistic model checker (stormpy) on each configuration's DTMC.

The DTMC is the chain of :mod:`checkers.probability.chain` — the transition function
:func:`models.disturbance.successors`, states merged on ``(t, state)`` — given to Storm
as a sparse matrix (:func:`dtmc`): the chain's states, then three absorbing states
labelled ``"los"``, ``"safe"`` and ``"fuel"``; branches to the same state are added
up.  Storm answers ``P=? [F "los"]`` and ``P=? [F "fuel"]`` in sound mode
(``stormpy.environments.sound()``: a value with guaranteed bounds), or in exact rational
arithmetic (``stormpy.environments.exact()`` on a model over ``stormpy.Rational``) when
the request is ``exact``.  An answer whose bounds are not within :data:`TOLERANCE` of
each other, or a Storm error, is *undecided* (the command's exit 3).
"""

from __future__ import annotations

import time
from fractions import Fraction
from typing import Iterator

import numpy as np

from models.state import Scenario

from checkers.probability.base import ConfigProbability, ProbabilityEngine, ProbabilityRequest, Undecided, register
from checkers.probability.chain import (
    Chain,
    compiled_chain,
    compiled_refusal,
    kernel_arguments,
    reference_chain,
    request_policy,
)

__all__ = ["StormEngine", "dtmc", "check_chain", "check_parametric", "parametric_refusal", "INSTALL", "TOLERANCE"]

INSTALL = "stormpy is not installed: pip install 'aam-verify[storm]' (or pip install stormpy; Python >= 3.11, glibc >= 2.34)"
#: The widest bound gap taken as an answer in sound mode.
TOLERANCE = 1e-9
PROPERTIES = 'P=? [F "los"]; P=? [F "fuel"]'


def _aggregated(chain: Chain, p) -> tuple[np.ndarray, np.ndarray, list]:
    """Rows, columns and values of the transition matrix, branches to one state added up."""
    S, n = chain.states, chain.scenario.n
    count = np.diff(chain.first)
    rows = np.repeat(np.arange(S, dtype=np.int64), count)
    m = np.repeat(np.log2(count).astype(np.int64), count)
    pop = np.asarray([bin(x).count("1") for x in range(1 << n)], dtype=np.int64)
    k = pop[chain.mask]
    cols = np.where(chain.child >= 0, chain.child, S - 1 - chain.child)  # LOS→S, SAFE→S+1, FUEL→S+2
    order = np.lexsort((cols, rows))
    rows, cols, m, k = rows[order], cols[order], m[order], k[order]
    flat = rows * (S + 3) + cols
    uniq, start = np.unique(flat, return_index=True)
    if isinstance(p, Fraction):
        w = {(mm, kk): p**kk * (1 - p) ** (mm - kk) for mm in range(n + 1) for kk in range(mm + 1)}
        vals = [w[(int(a), int(b))] for a, b in zip(m, k)]
        ends = list(start[1:]) + [len(vals)]
        sums = [sum(vals[a:b], Fraction(0)) for a, b in zip(start, ends)]
    else:
        vals = np.asarray([p**kk * (1 - p) ** (mm - kk) for mm, kk in zip(m.tolist(), k.tolist())], dtype=float)
        sums = np.add.reduceat(vals, start).tolist() if len(vals) else []
    return uniq // (S + 3), uniq % (S + 3), sums


def dtmc(chain: Chain, p):
    """The chain as a stormpy sparse DTMC at delay probability ``p`` (a float, or a Fraction: exact).

    States ``0 .. S-1`` are the chain's (``"init"`` on 0), ``S`` is ``"los"``, ``S+1``
    ``"safe"``, ``S+2`` ``"fuel"`` (absorbing).  Complexity :math:`O(E \\log E)`.
    """
    import stormpy
    from stormpy import datastructures as ds
    from stormpy import models as M

    exact = isinstance(p, Fraction)
    value = stormpy.Rational if exact else float
    S = chain.states
    rows, cols, sums = _aggregated(chain, p)
    rows = rows.tolist() + [S, S + 1, S + 2]
    cols = cols.tolist() + [S, S + 1, S + 2]
    one = Fraction(1) if exact else 1.0
    sums = list(sums) + [one, one, one]
    builder = ds.SparseMatrixBuilder[value](rows=S + 3, columns=S + 3, entries=len(rows), force_dimensions=True)
    if exact:
        for r, c, v in zip(rows, cols, sums):
            builder.add_next_value(r, c, stormpy.Rational(v))
    else:
        builder.add_next_values(rows, cols, sums, [])
    labels = M.StateLabeling(S + 3)
    for name, state in (("init", 0), ("los", S), ("safe", S + 1), ("fuel", S + 2)):
        labels.add_label(name)
        labels.add_label_to_state(name, state)
    return M.SparseDtmc[value](M.SparseModelComponents[value](transition_matrix=builder.build(), state_labeling=labels))


def check_chain(chain: Chain, p, *, properties=None) -> tuple:
    """``(P_LoS, P_FE)`` of ``chain`` at ``p`` from Storm (Fractions if ``p`` is one).

    Raises :class:`Undecided` when Storm fails or its sound bounds are not tight.
    """
    import stormpy

    exact = isinstance(p, Fraction)
    props = properties or stormpy.parse_properties(PROPERTIES)
    model = dtmc(chain, p)
    env = stormpy.environments.exact() if exact else stormpy.environments.sound()
    out = []
    for prop in props:
        try:
            result = stormpy.model_checking(model, prop, only_initial_states=True, environment=env)
        except (RuntimeError, stormpy.exceptions.StormError) as exc:
            raise Undecided(f"Storm: {' '.join(str(exc).split())}") from None
        if not result.has_value_for_state(0):
            raise Undecided("Storm gave no value for the initial state")
        value = result.get_value(0)
        if exact:
            out.append(Fraction(str(value)))
            continue
        if result.has_lower_bounds() and result.has_upper_bounds():
            lo, hi = result.get_lower_bound(0), result.get_upper_bound(0)
            if hi - lo > TOLERANCE:
                raise Undecided(f"Storm's bounds [{lo}, {hi}] are wider than {TOLERANCE}")
        out.append(float(value))
    return tuple(out)


def parametric_refusal() -> str | None:
    """Why this stormpy cannot build a parametric DTMC (the evidence), or ``None``."""
    try:
        import stormpy
    except ImportError:
        return INSTALL
    family = getattr(stormpy, "build_model", None)
    try:
        family[stormpy.RationalFunction]  # the stormpy 2 template family; 1.x had build_parametric_model
    except (TypeError, KeyError, AttributeError) as exc:
        if hasattr(stormpy, "build_parametric_model"):
            return None
        return (f"this stormpy ({getattr(stormpy, '__version__', '?')}) has no parametric model builder "
                f"(stormpy.build_model[stormpy.RationalFunction]: {type(exc).__name__}: {exc})")
    return None


def _rational_function_polynomial(value) -> tuple[int, ...]:
    """Storm's rational function (one variable) as our integer coefficients; it must be a polynomial."""
    from checkers.probability.polynomial import trim

    coeffs: dict[int, Fraction] = {}
    num = value.numerator
    if num.is_constant():  # Storm's polynomial() refuses a constant (P = 0 for every p, say)
        coeffs[0] = Fraction(str(num.constant_part()))
    else:
        for term in num.polynomial():
            coeffs[int(term.tdeg)] = coeffs.get(int(term.tdeg), Fraction(0)) + Fraction(str(term.coeff))
    den = value.denominator
    if not den.is_constant():
        raise Undecided(f"Storm's rational function has a non-constant denominator {den}")
    d = Fraction(str(den.constant_part()))
    out = [coeffs.get(j, Fraction(0)) / d for j in range(max(coeffs, default=0) + 1)]
    if any(c.denominator != 1 for c in out):
        raise Undecided("Storm's polynomial has a non-integer coefficient")
    return trim([int(c) for c in out])


def check_parametric(chain: Chain, *, lattice, resolver_name: str) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """``(P_LoS, P_FE)`` of ``chain`` as polynomials in p from Storm's parametric engine.

    The chain is written with p undefined (:func:`checkers.probability.prism.prism_model`),
    parsed by Storm's PRISM parser, built over rational functions and checked for
    ``P=? [F "los"]`` and ``P=? [F "fuel"]``.
    """
    import os
    import tempfile

    import stormpy

    from checkers.probability.prism import prism_model

    text = prism_model(chain, None, lattice=lattice, index=None, resolver_name=resolver_name,
                       command="check-probability --engine storm --parametric")
    # stormpy parses PRISM from a file only: a scratch file of its own directory, removed
    # with it (an input for Storm, not an output: checkers/atomic.py writes those)
    with tempfile.TemporaryDirectory(prefix="aam-storm-") as scratch:
        path = os.path.join(scratch, "model.prism")
        with open(path, "w") as f:
            f.write(text)
        program = stormpy.parse_prism_program(path)
    props = stormpy.parse_properties(PROPERTIES, program)
    try:
        model = stormpy.build_model[stormpy.RationalFunction](program, props)
        out = []
        for prop in props:
            result = stormpy.model_checking(model, prop)
            out.append(_rational_function_polynomial(result.get_value(model.initial_states[0])))
    except (RuntimeError, stormpy.exceptions.StormError) as exc:
        raise Undecided(f"Storm: {' '.join(str(exc).split())}") from None
    return out[0], out[1]


class StormEngine(ProbabilityEngine):
    name = "storm"
    description = "the Storm probabilistic model checker (stormpy) on the same DTMC, sound mode (exact with --exact)"

    def __init__(self) -> None:
        self._stats: dict = {}

    def unavailable(self) -> str | None:
        try:
            import stormpy  # noqa: F401
        except ImportError:
            return INSTALL
        return None

    def refuses(self, request: ProbabilityRequest) -> str | None:
        why = super().refuses(request)
        if why is None and request.workers not in (None, 1):
            why = "{workers}: Storm checks one configuration at a time in this process"
        if why is None and request.parametric is not None:
            if request.parametric != "delay":
                why = f"{{parametric}} {request.parametric}: only the delay probability is a parameter"
            else:
                why = parametric_refusal()
        return why

    def stats(self) -> dict:
        return dict(self._stats)

    def results(self, request: ProbabilityRequest) -> Iterator[ConfigProbability]:
        import stormpy

        props = stormpy.parse_properties(PROPERTIES)
        compiled = compiled_refusal(request.resolver, request.lattice, request.n) is None
        args = kernel_arguments(request.space, request.resolver, request.fuel) if compiled else None
        check = 0.0
        self._stats = {"storm_seconds": 0.0, "storm_version": stormpy.__version__}
        for index in request.indices:
            scenario = Scenario.of(request.lattice, request.space.unrank(index))
            if compiled:
                chain = compiled_chain(scenario, request.resolver, fuel=request.fuel, arguments=args)
            else:
                chain = reference_chain(scenario, request_policy(request, scenario), fuel=request.fuel)
            if request.parametric is not None:
                start = time.perf_counter()
                try:
                    los_poly, fe_poly = check_parametric(chain, lattice=request.lattice,
                                                         resolver_name=request.resolver_name)
                except Undecided as exc:
                    yield ConfigProbability(index=index, p_los=(), p_fe=(), decided=False, reason=str(exc),
                                            states=chain.states, branches=chain.branches)
                    continue
                finally:
                    check += time.perf_counter() - start
                    self._stats["storm_seconds"] = check
                yield ConfigProbability(index=index, p_los=(), p_fe=(), los_polynomial=los_poly,
                                        fe_polynomial=fe_poly, states=chain.states, branches=chain.branches)
                continue
            los, fe, exact_los, exact_fe = [], [], [], []
            try:
                for p in request.p_delay:
                    start = time.perf_counter()
                    if request.exact:
                        a, b = check_chain(chain, Fraction(p), properties=props)
                        exact_los.append(a)
                        exact_fe.append(b)
                        a, b = float(a), float(b)
                    else:
                        a, b = check_chain(chain, float(p), properties=props)
                    check += time.perf_counter() - start
                    los.append(a)
                    fe.append(b)
            except Undecided as exc:
                nan = (float("nan"),) * len(request.p_delay)
                yield ConfigProbability(index=index, p_los=nan, p_fe=nan, decided=False, reason=str(exc),
                                        states=chain.states, branches=chain.branches)
                continue
            finally:
                self._stats["storm_seconds"] = check
            yield ConfigProbability(index=index, p_los=tuple(los), p_fe=tuple(fe),
                                    exact_los=tuple(exact_los) if request.exact else None,
                                    exact_fe=tuple(exact_fe) if request.exact else None,
                                    states=chain.states, branches=chain.branches)


register(StormEngine())
