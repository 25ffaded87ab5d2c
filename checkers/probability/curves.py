"""P(loss of separation) and P(fuel emergency) against the delay probability p, per resolver and N.

One exact-engine pass per (resolver, N) gives every p at once (the chain does not
depend on p; only the branch weights do).  Used by ``compare-resolvers --p-delay`` and
for the figure of ``docs/probability.md``.
"""

from __future__ import annotations

import time
from fractions import Fraction
from pathlib import Path
from typing import Sequence

from models.lattice import Lattice
from models.traffic import ConfigurationSpace
from resolvers.registry import make_resolver

from checkers.probability.base import ProbabilityRequest, engine_named, fraction_text, run_probabilities

__all__ = ["DEFAULT_PS", "TARGETS", "probability_curves", "draw_curves", "curves_markdown", "parametric_mean",
           "p_star_markdown", "polynomial_curve"]

#: The risk budgets of the p* tables: 1e-2, 1e-3, 1e-4.
TARGETS = (Fraction(1, 100), Fraction(1, 1000), Fraction(1, 10000))

#: The p of the curves: 0 … 0.2.
DEFAULT_PS = tuple(Fraction(x) for x in ("0", "0.01", "0.02", "0.05", "0.1", "0.15", "0.2"))


def probability_curves(lattice: Lattice, *, resolvers: Sequence[str], ns: Sequence[int],
                       ps: Sequence[Fraction] = DEFAULT_PS, fuel: int = 20, min_len: int = 4,
                       sample: int | None = None, seed: int = 0, workers: int | None = None,
                       progress: bool = False, engine: str = "exact", lost: bool = False) -> list[dict]:
    """One curve per resolver and N: the scenario means at every ``p``.

    ``sample``: at most this many configurations per N (a seeded sample, SPEC §2); ``None``
    or a sample at least the size of the space is exhaustive.  ``lost``: the probabilities
    are SPEC §13's loss probability q of each equipped aircraft's round, not a delay's; the
    resolvers are then ``collaborative`` (everyone equipped) or ``mixed:I,J`` (aircraft I, J
    equipped).
    """
    out = []
    for n in ns:
        space = ConfigurationSpace(lattice, n, min_len=min_len)
        if sample is not None and sample < len(space):
            indices, which = space.sample_indices(sample, seed), {"k": sample, "seed": seed}
        else:
            indices, which = range(len(space)), None
        for name in resolvers:
            if lost:
                equipped = list(range(n)) if name == "collaborative" else [int(k) for k in name.split(":")[1].split(",")]
                resolver, resolver_name = make_resolver("mixed", equipped=equipped), "mixed"
            else:
                resolver = make_resolver(name, **({"fuel": fuel} if name == "strategic" else {}))
                resolver_name = name
            request = ProbabilityRequest(lattice=lattice, space=space, resolver=resolver, resolver_name=resolver_name,
                                         fuel=fuel, min_len=min_len, indices=indices, p_delay=tuple(ps),
                                         workers=workers, progress=progress, lost=lost)
            started = time.perf_counter()
            report = run_probabilities(engine_named(engine, request), request)
            out.append({
                "resolver": name, "n": n, "configurations": report.configurations, "space": len(space),
                "sample": which, "p": [float(p) for p in ps], "p_exact": [fraction_text(p) for p in ps],
                "p_loss_of_separation": [report.mean_los(i) for i in range(len(ps))],
                "p_fuel_emergency": [report.mean_fe(i) for i in range(len(ps))],
                "states_mean": report.states / max(report.decided, 1), "seconds": time.perf_counter() - started,
                "complete": report.complete, **report.stats,
            })
            if not report.complete:
                return out
    return out


def draw_curves(curves: Sequence[dict], path: str | Path, *, lost: bool = False) -> None:
    """Two panels (P(LoS), P(fuel emergency)) against p: one line per resolver and N.
    ``lost``: the abscissa is SPEC §13's loss probability q (curves of ``lost=True``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    styles = {"implicit": "-", "collaborative": "--", "strategic": ":"}
    markers = {2: "o", 3: "s", 4: "^", 5: "v"}
    for c in curves:
        label = f"{c['resolver']} N={c['n']}" + ("" if c["sample"] is None else f" (sample {c['sample']['k']:,})")
        for ax, key in zip(axes, ("p_loss_of_separation", "p_fuel_emergency")):
            pts = [(p, v) for p, v in zip(c["p"], c[key]) if key == "p_loss_of_separation" or v > 0]
            poly = c.get(f"{key}_polynomial")
            if poly is not None and pts:  # exact: the polynomial itself, the engine's points as markers
                xs, ys = polynomial_curve(poly, 0.0, max(c["p"]))
                (line,) = ax.plot(xs, ys, styles.get(c["resolver"], "-."), label=label + " (exact polynomial)")
                ax.plot(*zip(*pts), linestyle="none", marker=markers.get(c["n"], "x"), color=line.get_color())
            elif pts:  # the fuel panel is logarithmic: its zeros (p = 0) are left out
                ax.plot(*zip(*pts), styles.get(c["resolver"], "-."), marker=markers.get(c["n"], "x"), label=label)
    cause = "lost coordination rounds" if lost else "random delays"
    axes[0].set_title(f"P(loss of separation) under {cause}")
    axes[1].set_title(f"P(fuel emergency) under {cause} (log scale)")
    for ax in axes:
        ax.set_xlabel("q: probability that an equipped aircraft loses its round in a step" if lost
                      else "p: probability that an airborne aircraft is a step late in a step")
        ax.grid(alpha=0.3)
    axes[1].set_yscale("log")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def polynomial_curve(poly: Sequence[str], lo: float, hi: float, *, points: int = 201) -> tuple[list, list]:
    """``(xs, ys)``: the polynomial (coefficients as "a/b" strings, power basis) evaluated
    exactly at ``points`` evenly spaced rationals of ``[lo, hi]``, as floats for drawing."""
    from checkers.probability.polynomial import evaluate

    coeffs = [Fraction(c) for c in poly]
    lo_q, hi_q = Fraction(lo), Fraction(hi)
    xs = [lo_q + (hi_q - lo_q) * i / (points - 1) for i in range(points)]
    return [float(x) for x in xs], [float(evaluate(coeffs, x)) for x in xs]


def curves_markdown(curves: Sequence[dict]) -> list[str]:
    """The curves as a table: one row per resolver and N, one column per p (P(LoS); P(FE) below)."""
    if not curves:
        return []
    ps = curves[0]["p_exact"]
    head = "| resolver | N | configurations | " + " | ".join(f"p = {float(Fraction(p)):g}" for p in ps) + " |"
    lines = [head, "|" + "---|" * (3 + len(ps))]
    for c in curves:
        conf = f"{c['configurations']:,}" + ("" if c["sample"] is None else f" (sample, seed {c['sample']['seed']})")
        cells = [f"{a:.4f} / {b:.2g}" for a, b in zip(c["p_loss_of_separation"], c["p_fuel_emergency"])]
        lines.append(f"| {c['resolver']} | {c['n']} | {conf} | " + " | ".join(cells) + " |")
    lines.append("")
    lines.append("Each cell: P(loss of separation) / P(fuel emergency), the mean over the configurations.")
    return lines


def parametric_mean(lattice: Lattice, *, resolver: str, n: int, rules: str | None = None, fuel: int = 20,
                    min_len: int = 4, sample: int | None = None, seed: int = 0, workers: int | None = None,
                    targets: Sequence[Fraction] = TARGETS, progress: bool = False) -> dict:
    """The scenario mean of P_LoS as a polynomial in p (``--parametric``) and its p* per target.

    ``rules``: a rules file for the implicit resolver (``None``: the paper's table).
    ``sample``: a seeded sample of at most that many configurations (``None``: all).
    Returns a JSON-ready dict: ``"p_loss_of_separation_polynomial"`` ("a/b" strings),
    ``"slope"`` (the p¹ coefficient, a float), ``"p_star"`` per target ("a/b" or ``None``).
    """
    from resolvers.rules import load_rules

    from checkers.probability.polynomial import p_star

    space = ConfigurationSpace(lattice, n, min_len=min_len)
    if sample is not None and sample < len(space):
        indices, which = space.sample_indices(sample, seed), {"k": sample, "seed": seed}
    else:
        indices, which = range(len(space)), None
    options = {"rules": load_rules(rules)} if rules is not None else {}
    if resolver == "strategic":
        options["fuel"] = fuel
    request = ProbabilityRequest(lattice=lattice, space=space, resolver=make_resolver(resolver, **options),
                                 resolver_name=resolver, fuel=fuel, min_len=min_len, indices=indices, p_delay=(),
                                 workers=workers, progress=progress, parametric="delay")
    started = time.perf_counter()
    report = run_probabilities(engine_named("exact", request), request)
    los, _ = report.mean_polynomials()
    stars = {fraction_text(r): p_star(los, r) for r in targets}
    return {"resolver": resolver, "rules": rules, "n": n, "configurations": report.configurations,
            "space": len(space), "sample": which, "complete": report.complete,
            "p_loss_of_separation_polynomial": [fraction_text(c) for c in los],
            "slope": float(los[1]) if len(los) > 1 else 0.0, "at_zero": float(los[0]),
            "p_star": {k: None if v.value is None else fraction_text(v.value) for k, v in stars.items()},
            "seconds": time.perf_counter() - started, **report.stats}


def p_star_markdown(rows: Sequence[dict]) -> list[str]:
    """The p* table of :func:`parametric_mean` rows: one row per resolver, rules and N."""
    if not rows:
        return []
    keys = list(rows[0]["p_star"])
    lines = ["| resolver | rules | N | configurations | P(LoS) at p = 0 | slope at 0 | "
             + " | ".join(f"p*(R = {float(Fraction(k)):g})" for k in keys) + " |",
             "|" + "---|" * (6 + len(keys))]
    for r in rows:
        conf = f"{r['configurations']:,}" + ("" if r["sample"] is None else f" (sample, seed {r['sample']['seed']})")
        cells = ["none" if r["p_star"][k] is None else f"{float(Fraction(r['p_star'][k])):.6g}" for k in keys]
        rules = "the paper's" if r["rules"] is None else Path(r["rules"]).stem
        lines.append(f"| {r['resolver']} | {rules} | {r['n']} | {conf} | {r['at_zero']:.4g} | {r['slope']:.4g} | "
                     + " | ".join(cells) + " |")
    return lines
