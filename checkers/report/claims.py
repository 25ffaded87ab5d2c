"""The comparison report: the paper's claims judged, figures 4-7, tables, in Markdown.

Pure rendering: it takes the measured :class:`RunSummary` values that
:mod:`checkers.report.compare` produced and writes PNG figures (matplotlib, Agg) and
``index.md``.  Nothing here runs a resolver, so the report can be re-rendered from a
``summary.json`` alone (``render_report``).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable, Sequence

from checkers.atomic import AtomicFiles

__all__ = ["RunSummary", "Claim", "VERDICTS", "evaluate_claims", "render_report", "load_summary"]

#: A run is "far slower" when its mean compute time is at least this many times another's.
FAR_SLOWER = 10.0
#: "Changes little": the larger probability at most this many times the smaller.
LITTLE_CHANGE = 1.5


@dataclass
class RunSummary:
    """What one campaign measured (one resolver or variant, one N)."""

    label: str
    resolver: str
    n: int
    engine: str
    set: str
    configurations: int
    metrics: dict
    equity: dict
    rules: str | None = None
    oracle: dict | None = None
    traces: dict = field(default_factory=dict)  # kind -> {"index", "json", "png"}
    group: str = "main"  # main | variant | large
    fuel_curve: dict | None = None  # P(fuel emergency) per fuel load (checkers.report.fuel)


#: The three verdicts of a claim, by the value of :attr:`Claim.holds`.
VERDICTS = {True: "holds", False: "does not hold", None: "not tested"}


@dataclass(frozen=True)
class Claim:
    """One claim of the paper and its verdict; ``holds`` is ``None`` when what was run
    cannot test it (e.g. a claim comparing two numbers of aircraft, with one N run)."""

    text: str
    holds: bool | None
    evidence: str

    @property
    def verdict(self) -> str:
        return VERDICTS[self.holds]


def _by(runs: Sequence[RunSummary], resolver: str, n: int) -> RunSummary | None:
    return next((r for r in runs if r.group == "main" and r.resolver == resolver and r.n == n), None)


def _p(run: RunSummary, key: str) -> float:
    return run.metrics[key]


def _fmt_p(x: float) -> str:
    return f"{100 * x:.3f} %"


#: The number of aircraft at which the paper sees implicit lose separation (Fig. 6).
PAPER_LOSS_N = 4
NAMES = ("implicit", "collaborative", "strategic")


def evaluate_claims(runs: Sequence[RunSummary], ns: Sequence[int], plain_mip: dict | None = None) -> list[Claim]:
    """Each claim of the paper's Section 3 against the main runs (implicit, collaborative, strategic).

    A claim that compares two numbers of aircraft is *not tested* (``holds is None``)
    unless two different N were run — never "does not hold".  ``plain_mip`` maps N (as
    a string or int) to ``{"k": ..., "seconds_mean": ...}``: the time of the MIP alone,
    without the exact shortcuts, on a small sample — the paper's strategic algorithm —
    judged as a second reading of "strategic is far slower".  Main runs carrying a
    ``fuel_curve`` add the curve reading of "only implicit has fuel emergencies".
    """
    ns = sorted(set(ns))
    names = NAMES
    table = {(name, n): _by(runs, name, n) for name in names for n in ns}
    if not ns or any(v is None for v in table.values()):
        return [Claim("(claims need implicit, collaborative and strategic at every N)", None, "missing runs")]

    def every_n(pred: Callable[[int], bool]) -> bool:
        return all(pred(n) for n in ns)

    def per_n(fmt: Callable[[int], str]) -> str:
        return "; ".join(f"N={n}: {fmt(n)}" for n in ns)

    ineff = {k: v.metrics["inefficiency"] for k, v in table.items()}
    fe = {k: _p(v, "p_fuel_emergency") for k, v in table.items()}
    los = {k: _p(v, "p_loss_of_separation") for k, v in table.items()}
    secs = {k: v.metrics["compute_seconds_mean"] for k, v in table.items()}
    small, big = ns[0], ns[-1]
    two_ns = big > small
    one_n_note = f"needs two numbers of aircraft; only N={small} was run"
    claims = []
    claims.append(Claim(
        "Strategic resolution is the most efficient (Fig. 4)",
        every_n(lambda n: ineff["strategic", n] < min(ineff["implicit", n], ineff["collaborative", n])),
        per_n(lambda n: ", ".join(f"{k} {ineff[k, n]:.4f}" for k in names)),
    ))
    claims.append(Claim(
        "Implicit resolution is the least efficient (Fig. 4)",
        every_n(lambda n: ineff["implicit", n] > max(ineff["strategic", n], ineff["collaborative", n])),
        per_n(lambda n: f"implicit {ineff['implicit', n]:.4f} vs collaborative {ineff['collaborative', n]:.4f}"),
    ))
    claims.append(Claim(
        "Collaborative is intermediate in efficiency (Fig. 4)",
        every_n(lambda n: ineff["strategic", n] < ineff["collaborative", n] < ineff["implicit", n]),
        per_n(lambda n: f"strategic {ineff['strategic', n]:.4f}, collaborative {ineff['collaborative', n]:.4f}, "
                        f"implicit {ineff['implicit', n]:.4f}"),
    ))
    claims.append(Claim(
        "Only implicit resolution has fuel emergencies (Fig. 5)",
        every_n(lambda n: fe["implicit", n] > 0 and fe["collaborative", n] == 0 and fe["strategic", n] == 0),
        per_n(lambda n: ", ".join(f"{k} {_fmt_p(fe[k, n])}" for k in names)),
    ))
    curves = {k: v.fuel_curve for k, v in table.items()}
    if all(curves.values()):
        claims.append(_fuel_curve_claim(curves, ns))
    lo, hi = fe["implicit", small], fe["implicit", big]
    if two_ns:
        little = Claim(
            f"The implicit fuel-emergency probability changes little between {small} and {big} aircraft (Fig. 5)",
            min(lo, hi) > 0 and max(lo, hi) <= LITTLE_CHANGE * min(lo, hi),
            per_n(lambda n: _fmt_p(fe["implicit", n])) + ("" if min(lo, hi) > 0 else " — there is none to compare"),
        )
    else:
        little = Claim("The implicit fuel-emergency probability changes little between 3 and 4 aircraft (Fig. 5)",
                       None, f"{one_n_note} (N={small}: {_fmt_p(lo)})")
    claims.append(little)
    others_lose = [n for n in ns if los["collaborative", n] > 0 or los["strategic", n] > 0]
    implicit_loses = any(los["implicit", n] > 0 for n in ns)
    only = None if not others_lose and not implicit_loses and big < PAPER_LOSS_N else (
        not others_lose and implicit_loses)
    claims.append(Claim(
        "Only implicit resolution loses separation (Fig. 6)",
        only,
        per_n(lambda n: ", ".join(f"{k} {_fmt_p(los[k, n])}" for k in names))
        + ("" if only is not None else f" — nobody loses separation here; the paper's losses are at N={PAPER_LOSS_N}"),
    ))
    counts = per_n(lambda n: f"{table['implicit', n].metrics['outcomes']['loss_of_separation']:,} of "
                             f"{table['implicit', n].configurations:,}")
    if two_ns:
        claims.append(Claim(f"Implicit loses separation only with {big} aircraft, never with {small} (Fig. 6)",
                            los["implicit", small] == 0 and los["implicit", big] > 0, counts))
    else:
        claims.append(Claim("Implicit loses separation only with 4 aircraft, never with 3 (Fig. 6)", None,
                            f"{one_n_note} ({counts})"))
    claims.append(Claim(
        "Collaborative computes faster than implicit — less than half the time (Fig. 7)",
        every_n(lambda n: secs["collaborative", n] < 0.5 * secs["implicit", n]),
        per_n(lambda n: f"collaborative {1e3 * secs['collaborative', n]:.3f} ms, implicit {1e3 * secs['implicit', n]:.3f} ms"),
    ))
    claims.append(Claim(
        f"Strategic is far slower (≥ {FAR_SLOWER:g}× the others) (Fig. 7)",
        every_n(lambda n: secs["strategic", n] >= FAR_SLOWER * max(secs["implicit", n], secs["collaborative", n])),
        per_n(lambda n: f"strategic {1e3 * secs['strategic', n]:.3f} ms = "
                        f"{secs['strategic', n] / max(secs['implicit', n], secs['collaborative', n]):.1f}× the slower other"),
    ))
    mip_text = f"Strategic as a plain MIP (no shortcuts) is far slower (≥ {FAR_SLOWER:g}× the others) (Fig. 7)"
    mip = {n: (plain_mip or {}).get(str(n), (plain_mip or {}).get(n)) for n in ns}
    if all(mip.values()):
        claims.append(Claim(
            mip_text,
            every_n(lambda n: mip[n]["seconds_mean"] >= FAR_SLOWER * max(secs["implicit", n], secs["collaborative", n])),
            per_n(lambda n: f"MIP {1e3 * mip[n]['seconds_mean']:.0f} ms (sample of {mip[n]['k']}) = "
                            f"{mip[n]['seconds_mean'] / max(secs['implicit', n], secs['collaborative', n]):,.0f}×"),
        ))
    else:
        claims.append(Claim(mip_text, None, "the plain MIP was not timed (--mip-sample 0)"))
    return claims


def _fuel_curve_claim(curves: dict, ns: Sequence[int]) -> Claim:
    """"Only implicit has fuel emergencies" read on the curve: at some fuel load, implicit
    has fuel emergencies and the others none — at every N."""
    fuels = curves["implicit", ns[0]]["fuels"]

    def only_implicit(n: int) -> list[int]:
        c = {k: curves[k, n]["fuel_emergency"] for k in NAMES}
        return [f for j, f in enumerate(fuels) if c["implicit"][j] > 0 and c["collaborative"][j] == 0
                and c["strategic"][j] == 0]

    def worst(n: int) -> str:
        p = {k: curves[k, n]["p_fuel_emergency"][0] for k in NAMES}
        return f"at fuel {fuels[0]}: " + ", ".join(f"{k} {_fmt_p(p[k])}" for k in NAMES)

    evidence = "; ".join(f"N={n}: " + (f"only implicit at fuel {only_implicit(n)}" if only_implicit(n)
                                        else f"at no fuel load ({worst(n)})") for n in ns)
    return Claim(f"Only implicit resolution has fuel emergencies, at some fuel load from {fuels[0]} to {fuels[-1]} "
                 "(Fig. 5 as a curve)", all(only_implicit(n) for n in ns), evidence)


# -- figures ----------------------------------------------------------------------------
def _bar_figure(path: Path, runs: Sequence[RunSummary], ns: Sequence[int], value: Callable[[RunSummary], float],
                title: str, ylabel: str, *, log: bool = False, percent: bool = False, bottom: float | None = None,
                label_fmt: str = "%.3g") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = list(dict.fromkeys(r.label for r in runs))
    width = 0.8 / max(1, len(labels))
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=100)
    for k, label in enumerate(labels):
        xs, ys = [], []
        for x, n in enumerate(ns):
            run = next((r for r in runs if r.label == label and r.n == n), None)
            if run is not None:
                xs.append(x + (k - (len(labels) - 1) / 2) * width)
                ys.append(value(run) * (100 if percent else 1))
        bars = ax.bar(xs, ys, width, label=label)
        ax.bar_label(bars, fmt=label_fmt, fontsize=7, padding=1)
    ax.set_xticks(range(len(ns)), [f"{n} aircraft" for n in ns])
    ax.set_title(title)
    ax.set_ylabel(ylabel)
    if log:
        ax.set_yscale("log")
    if bottom is not None:
        ax.set_ylim(bottom=bottom)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, metadata={"Software": None})  # no version stamp: stable bytes
    plt.close(fig)


def _fuel_curve_figure(path: Path, runs: Sequence[RunSummary]) -> None:
    """P(fuel emergency) against the fuel load, one line per resolver and N."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ns = sorted({r.n for r in runs})
    styles = ("-", "--", ":", "-.")
    colours = {name: f"C{k}" for k, name in enumerate(dict.fromkeys(r.label for r in runs))}
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=100)
    for r in runs:
        c = r.fuel_curve
        label = f"{r.label}, {r.n} aircraft" + ("" if c["set"] == "exhaustive" else f" ({c['set']})")
        # Log scale: the curve falls by orders of magnitude within a few edges; 0 is not drawn.
        ax.plot(c["fuels"], [100 * p if p > 0 else float("nan") for p in c["p_fuel_emergency"]],
                styles[ns.index(r.n) % len(styles)], color=colours[r.label], marker="o", markersize=3, label=label)
    ax.set_yscale("log")
    fuels = runs[0].fuel_curve["fuels"]
    ax.set_xlim(fuels[0] - 0.5, fuels[-1] + 0.5)  # every fuel load, also those where nobody runs out
    ax.set_xticks(fuels[::2] if len(fuels) > 10 else fuels)
    ax.set_xlabel("fuel load (edges)")
    ax.set_ylabel("% of configurations (log; 0 not drawn)")
    ax.set_title("Figure 5 as a curve: P(fuel emergency) against the fuel load")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, metadata={"Software": None})
    plt.close(fig)


def _fuel_curve_lines(runs: Sequence[RunSummary], fuel: int) -> list[str]:
    """The curve's table: one column per fuel load up to the first where nobody runs out, then the largest."""
    fuels = runs[0].fuel_curve["fuels"]
    zero = next((j for j in range(len(fuels)) if all(r.fuel_curve["fuel_emergency"][j] == 0 for r in runs)), None)
    shown = list(range(len(fuels))) if zero is None else sorted({*range(zero + 1), len(fuels) - 1})
    lines = ["| run | N | set | " + " | ".join(f"fuel {fuels[j]}" for j in shown) + " |",
             "|---|---|---|" + "---|" * len(shown)]
    for r in runs:
        c = r.fuel_curve
        lines.append(f"| {r.label} | {r.n} | {c['set']} | " + " | ".join(
            f"{_fmt_p(c['p_fuel_emergency'][j])} ({c['fuel_emergency'][j]:,})" for j in shown) + " |")
    return lines


def _equity_figure(path: Path, runs: Sequence[RunSummary], n: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    chosen = [r for r in runs if r.n == n and r.equity.get("by_rank")]
    width = 0.8 / max(1, len(chosen))
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=100)
    for k, run in enumerate(chosen):
        ranks = run.equity["by_rank"]
        xs = [r["rank"] + (k - (len(chosen) - 1) / 2) * width for r in ranks]
        ax.bar(xs, [r["mean_extra"] for r in ranks], width, yerr=[r["std_extra"] for r in ranks],
               capsize=2, label=run.label, error_kw={"elinewidth": 0.6})
    ax.set_xticks(range(n), [f"priority {k}" for k in range(n)])
    ax.set_ylabel("extra distance (edges), mean ± std")
    ax.set_title(f"Equity: extra distance per fixed priority rank, {n} aircraft")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, metadata={"Software": None})
    plt.close(fig)


# -- markdown ---------------------------------------------------------------------------
def _num(x, fmt: str = "{:.4f}") -> str:
    return "n/a" if x is None else fmt.format(x)


def _outcomes_row(r: RunSummary, out_dir: Path) -> str:
    o = r.metrics["outcomes"]
    links = []
    for kind in ("loss_of_separation", "livelock", "fuel_emergency"):
        t = r.traces.get(kind)
        if t:
            pic = f" ([picture]({t['png']}))" if t.get("png") else ""
            links.append(f"[{kind} #{t['index']}]({t['json']}){pic}")
    return (f"| {r.label} | {r.n} | {r.set} | {r.configurations:,} | {o['safe']:,} | {o['loss_of_separation']:,} | "
            f"{o['fuel_emergency']:,} ({o['livelock']:,} / {o['late']:,}) | {_num(r.metrics['inefficiency'])} | "
            f"{'; '.join(links) or '—'} |")


_OUTCOME_HEAD = ("| run | N | set | configurations | safe | loss of separation | fuel emergency (livelock / late) "
                 "| inefficiency | counterexamples |\n|---|---|---|---|---|---|---|---|---|")


def _robustness_lines(rows: Sequence[dict]) -> list[str]:
    """The robustness table (SPEC §10) of ``compare-resolvers --robustness``; nothing without rows."""
    if not rows:
        return []
    out = ["", "## Robustness: one delay, one non-compliant aircraft (SPEC §10)", "",
           "Fraction of configurations that are *not robust*: some schedule of at most one delay, or some "
           "aircraft flying its nominal move whatever its resolver decided, ends in a loss of separation or a fuel "
           "emergency. The strategic resolver is plan-following (SPEC §10): a delayed aircraft flies the rest of its "
           f"plan a step late, nobody re-plans. Computed by the {rows[0]['engine']}.", "",
           "| resolver | N | set | not robust to one delay | (LoS / fuel) | not robust to one non-compliant aircraft "
           "| (LoS / fuel) | seconds |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['resolver']} | {r['n']} | {r['set']} | {r['p_not_robust_delay']:.1%} "
                   f"({r['delay_not_robust']:,} of {r['configurations']:,}) | {r['delay_loss']:,} / {r['delay_fuel']:,} "
                   f"| {r['p_not_robust_noncompliant']:.1%} ({r['noncompliant_not_robust']:,}) "
                   f"| {r['noncompliant_loss']:,} / {r['noncompliant_fuel']:,} | {r['seconds']:.1f} |")
    return out


def _mixed_lines(rows: Sequence[dict]) -> list[str]:
    """The mixed-fleet table (SPEC §13) of ``compare-resolvers --mixed``; nothing without rows."""
    if not rows:
        return []
    sizes = sorted({int(k) for r in rows for k in r["by_size"]})
    out = ["", "## Mixed equipage and lost coordination rounds (SPEC §13)", "",
           "Fraction of configurations that fail (loss of separation or fuel emergency) when only some aircraft "
           "negotiate (the others follow the implicit rules, taking part in the round with their nominal move): "
           "under some non-empty proper equipped set, and under some set of k equipped aircraft; and, with every "
           f"aircraft equipped, under some schedule of at most one lost round. Computed by the {rows[0]['engine']}, "
           "exhaustively.", "",
           "| N | configurations | fails under some mix | " + " | ".join(f"k = {k} equipped" for k in sizes)
           + " | not robust to one lost round | seconds |",
           "|---|---|---|" + "---|" * len(sizes) + "---|---|"]
    for r in rows:
        c = r["configurations"]
        cells = [f"{r['by_size'][str(k)][2] / c:.1%}" if str(k) in r["by_size"] else "" for k in sizes]
        out.append(f"| {r['n']} | {c:,} | {r['fails_mixed'] / c:.1%} ({r['fails_mixed']:,}) | " + " | ".join(cells)
                   + f" | {r['lost_round'][2] / c:.1%} ({r['lost_round'][2]:,}) | {r['seconds']:.1f} |")
    return out


def render_report(out_dir: Path, runs: Sequence[RunSummary], *, ns: Sequence[int], context: dict) -> Path:
    """Write the figures, ``summary.json`` and ``index.md`` into ``out_dir``; return the index path.

    All are renamed into place together once every one is written (:class:`checkers.atomic.AtomicFiles`):
    a failure or an interrupt while rendering leaves an earlier report as it was."""
    with AtomicFiles(out_dir) as files:
        _render(files, runs, ns=ns, context=context)
    return out_dir / "index.md"


def _render(files: AtomicFiles, runs: Sequence[RunSummary], *, ns: Sequence[int], context: dict) -> None:
    main = [r for r in runs if r.group == "main"]
    figs = {
        "fig4_inefficiency.png": (lambda r: r.metrics["inefficiency"] or 0.0, "Figure 4: mean conflict resolution inefficiency",
                                  "flown / shortest distance", {"bottom": 1.0, "label_fmt": "%.4f"}),
        "fig5_fuel_emergency.png": (lambda r: r.metrics["p_fuel_emergency"], "Figure 5: probability of fuel emergency",
                                    "% of configurations", {"percent": True}),
        "fig6_loss_of_separation.png": (lambda r: r.metrics["p_loss_of_separation"],
                                        "Figure 6: probability of loss of separation", "% of configurations", {"percent": True}),
        "fig7_compute_seconds.png": (lambda r: r.metrics["compute_seconds_mean"],
                                     "Figure 7: compute seconds per configuration", "seconds (log scale)", {"log": True}),
    }
    for name, (value, title, ylabel, kw) in figs.items():
        _bar_figure(files.path(name), main, ns, value, title, ylabel, **kw)
    # The main resolvers plus the collaborative variants (dynamic priority is the equity one).
    equity_runs = [r for r in runs if r.group == "main" or (r.group == "variant" and r.resolver.startswith("collab"))]
    for n in ns:
        _equity_figure(files.path(f"equity_n{n}.png"), equity_runs, n)
    curve_runs = [r for r in main if r.fuel_curve]
    if curve_runs:
        _fuel_curve_figure(files.path("fig5_fuel_curve.png"), curve_runs)
    claims = evaluate_claims(runs, ns, context.get("plain_mip"))
    files.path("summary.json").write_text(json.dumps(
        {"context": context, "runs": [asdict(r) for r in runs], "claims": [asdict(c) for c in claims]}, indent=1) + "\n")

    lines = ["# Comparison of conflict resolvers (the paper's Section 3, reproduced)", ""]
    lines += [f"Produced by `{context['command']}` on lattice `{context['lattice']}`, fuel {context['fuel']}, "
              f"minimum plan length {context['min_len']}" + (" (its `--note` texts are under [Notes](#notes))"
              if context.get("notes") else "") + f". {context.get('note', '')}", ""]
    lines += ["## Headline", "", "| resolver | N | set | P(loss of separation) | P(fuel emergency) | inefficiency | "
              "compute ms / config | optimality gap (mean Σflown − optimum) | at optimum |", "|---|---|---|---|---|---|---|---|---|"]
    for r in main:
        o = r.oracle or {}
        at = f"{o['at_optimum'] / o['compared']:.1%}" if o.get("compared") else "n/a"
        lines.append(f"| {r.label} | {r.n} | {r.set} | {_fmt_p(r.metrics['p_loss_of_separation'])} | "
                     f"{_fmt_p(r.metrics['p_fuel_emergency'])} | {_num(r.metrics['inefficiency'])} | "
                     f"{1e3 * r.metrics['compute_seconds_mean']:.3f} | {_num(o.get('gap_mean'), '{:.4f}')} | {at} |")
    lines += _robustness_lines(context.get("robustness") or [])
    lines += _mixed_lines(context.get("mixed") or [])
    lines += ["", "## The paper's claims against our measurements", "", "| claim | verdict | measured |", "|---|---|---|"]
    for c in claims:
        verdict = "not tested" if c.holds is None else f"**{c.verdict}**"
        lines.append(f"| {c.text} | {verdict} | {c.evidence} |")
    lines += ["", "## Figures 4-7", ""]
    lines += [f"![{name}]({name})" for name in figs]
    if curve_runs:
        fuels = curve_runs[0].fuel_curve["fuels"]
        lines += ["", "## Figure 5 as a curve: P(fuel emergency) against the fuel load", "",
                  f"Each fuel load from the longest plan length ({fuels[0]}) to {fuels[-1]}: with fuel equal to the "
                  "plan length every detour is a late landing.  Implicit and collaborative ignore the fuel, so their "
                  f"curves are read off the fuel-{context['fuel']} runs (SPEC §8 applies the fuel only when classifying); "
                  "strategic plans within the fuel, so its curve is the least fuel with a conflict-free plan, solved "
                  "per configuration (`checkers/report/fuel.py`).", "", "![fig5_fuel_curve.png](fig5_fuel_curve.png)", ""]
        lines += _fuel_curve_lines(curve_runs, context["fuel"])
    lines += ["", "## Outcomes and counterexamples", "", _OUTCOME_HEAD]
    lines += [_outcomes_row(r, files.directory) for r in main]
    lines += ["", "## Optimality gap against the MIP oracle", "",
              "Per configuration `gap = Σ flown − optimum` over safe runs with a proven optimum (SPEC §7); "
              "a run beating the optimum would be listed as an inconsistency.", "",
              "| resolver | N | oracle set | compared | mean gap | max gap | mean ratio | at optimum "
              "| oracle status (optimal / infeasible / unknown) | inconsistencies |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for r in main:
        o = r.oracle
        if not o:
            continue
        s = o["statuses"]
        lines.append(f"| {r.label} | {r.n} | {o.get('set', r.set)} | {o['compared']:,} | {_num(o['gap_mean'])} | {o['gap_max']} | "
                     f"{_num(o['ratio_mean'])} | {o['at_optimum']:,} | {s['optimal']:,} / {s['infeasible']:,} / {s['unknown']:,} | "
                     f"{len(o['errors'])} |")
    variants = [r for r in runs if r.group in ("variant", "large", "plugin")]  # a plug-in (SPEC §12) beside them
    if variants:
        lines += ["", "## Rule-set variants and larger N", "", context.get("variants_note", ""), "", _OUTCOME_HEAD]
        lines += [_outcomes_row(r, files.directory) for r in variants]
    lines += ["", "## Equity (the paper's Section 4)", "",
              "Extra distance = flown − shortest distance, per aircraft, over configurations without loss of separation; "
              "rank = the fixed priority (0 highest). Gini pooled over all aircraft, and the mean of the Gini within "
              "each configuration where anyone deviated.", "",
              "| run | N | " + " | ".join(f"rank {k} mean ± std" for k in range(max(ns))) + " | Gini pooled | Gini within (mean) |",
              "|---|---|" + "---|" * max(ns) + "---|---|"]
    for r in runs:
        if r.group == "large" or not r.equity.get("by_rank"):
            continue
        ranks = r.equity["by_rank"]
        cells = [f"{x['mean_extra']:.4f} ± {x['std_extra']:.4f}" for x in ranks] + [""] * (max(ns) - len(ranks))
        lines.append(f"| {r.label} | {r.n} | " + " | ".join(cells) + f" | {_num(r.equity['gini_pooled'])} | "
                     f"{_num(r.equity['gini_within_mean'])} |")
    lines += [""] + [f"![equity N={n}](equity_n{n}.png)" for n in ns]
    if context.get("notes"):
        lines += ["", "## Notes", ""] + [f"- {note}" for note in context["notes"]]
    files.path("index.md").write_text("\n".join(lines) + "\n")


def load_summary(path: Path) -> tuple[list[RunSummary], list[Claim], dict]:
    """Read back a ``summary.json`` written by :func:`render_report`."""
    doc = json.loads(Path(path).read_text())
    return [RunSummary(**r) for r in doc["runs"]], [Claim(**c) for c in doc["claims"]], doc["context"]
