"""What ``design-rules`` writes: index.md, pareto.png, candidates.jsonl, best-*.toml.

Every file is written under a temporary name and renamed into place once all are ready
(:class:`checkers.atomic.AtomicFiles`), so a failed or interrupted search leaves the files
of an earlier run as they were.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Sequence

from proofs.verdicts import COUNTEREXAMPLE
from resolvers.rules import RightOfWay

from checkers.atomic import AtomicFiles
from checkers.design.search import CandidateResult, SearchResult

__all__ = ["rules_toml", "write_outputs", "fmt_evaluation", "fmt_robustness", "fmt_mixing", "BEST_COUNT"]

#: How many of the top candidates are written as rules files.
BEST_COUNT = 3


def _toml_str(s: str) -> str:
    return json.dumps(s, ensure_ascii=False)  # a JSON string is a valid TOML basic string


def rules_toml(rules: RightOfWay, *, comment: Sequence[str] = ()) -> str:
    """A rules file (TOML) for ``rules``, loadable by :func:`resolvers.rules.load_rules`."""
    doc = rules.to_dict()
    lines = [f"# {c}" if c else "#" for c in comment]
    lines.append(f"name = {_toml_str(doc['name'])}")
    if "lookahead" in doc:
        lines.append(f"lookahead = {doc['lookahead']}")
    if "following" in doc:
        lines.append(f"following = {_toml_str(doc['following'])}")
    if "hold" in doc:
        lines.append(f"hold = {_toml_str(doc['hold'])}")
    lines += ["", "[angles]"] + [f"{a} = {_toml_str(act)}" for a, act in doc["angles"].items()]
    ho = doc["head_on"]
    lines += ["", "[head_on]", f"give_way_headings = {ho['give_way_headings']}", f"reference = {_toml_str(ho['reference'])}"]
    mv = doc["manoeuvre"]
    lines += ["", "[manoeuvre]", f"give_way_turn = {mv['give_way_turn']}", f"rechoice = {mv['rechoice']}",
              f"fallback = {mv['fallback']}", ""]
    return "\n".join(lines)


def fmt_evaluation(e) -> str:
    if e is None:
        return "–"
    ineff = "–" if e.inefficiency is None else f"{e.inefficiency:.4f}"
    return f"{e.loss_of_separation} / {e.livelock + e.late} / {ineff}"


def _proof_cell(r: CandidateResult) -> str:
    p = r.proof
    if p["status"] == COUNTEREXAMPLE:
        failed = [k for k, v in p.get("obligations", {}).items() if v == COUNTEREXAMPLE]
        via = f" (as {p['shared_with']})" if p.get("shared_with") else ""
        return f"refuted: {', '.join(failed)}{via}"
    return p["status"]


def fmt_robustness(d) -> str:
    """``not robust / checked (fraction)`` of a :class:`~checkers.design.evaluate.DelayRobustness`."""
    if d is None:
        return "–"
    return f"{d.not_robust:,} / {d.configurations:,} ({d.fraction:.1%})"


def fmt_mixing(d) -> str:
    """``failing / checked (fraction)`` of a :class:`~checkers.design.evaluate.MixedFailures`."""
    if d is None:
        return "–"
    return f"{d.fails:,} / {d.configurations:,} ({d.fraction:.1%})"


def _mixing_ns(res: SearchResult) -> list[int]:
    return [n for n in res.ns if any(n in r.mixing or n in r.mixing_refused for r in res.ranked)]


def _ranked_table(order, ns, *, column: str, cell) -> list[str]:
    """The table of a ranked section: the first 15 of ``order``, a ``column`` cell per N
    (``cell(r, n)``), then the undisturbed evaluations per N."""
    lines = ["| name | change from the paper's table | " + " | ".join(f"{column}, N = {n}" for n in ns)
             + " | " + " | ".join(f"undisturbed N = {n}" for n in ns) + " |",
             "|---|---|" + "---|" * (2 * len(ns))]
    for r in order[:15]:
        lines.append(f"| `{r.candidate.name}` | {r.candidate.label} | "
                     + " | ".join(cell(r, n) for n in ns) + " | "
                     + " | ".join(fmt_evaluation(r.evaluations.get(n)) for n in ns) + " |")
    return lines


def _mixing_md(res: SearchResult) -> list[str]:
    """The section on mixing with the collaborative round (``--mixing``); nothing without it."""
    ns = _mixing_ns(res)
    if not ns:
        return []
    order = res.best_mixing()
    lines = ["## Mixing with the collaborative round (SPEC §13)", "",
             "Configurations that fail (loss of separation or fuel emergency) under some non-empty proper set of "
             "equipped aircraft, the unequipped flying the table (`check-safety --equipped mixed`; every "
             "configuration, on the compiled kernel). Ordered by that count at the largest N, then the violations "
             "and inefficiency of the undisturbed runs.", ""]
    lines += _ranked_table(order, ns, column="fail mixed", cell=lambda r, n: fmt_mixing(r.mixing.get(n)))
    if order:
        best = order[0]
        lines += ["", f"Best-mixing table: `{best.candidate.name}` ({best.candidate.label})."]
        paper = next((r for r in order if r.candidate.name == "paper-default"), None)
        if paper is not None and paper is not best:
            lines.append(f"The paper's table: rank {order.index(paper) + 1} of {len(order)}; "
                         + ", ".join(f"N = {n}: {fmt_mixing(paper.mixing.get(n))}" for n in ns if n in paper.mixing)
                         + " fail mixed.")
    refused: dict[str, int] = {}
    for r in res.ranked:
        for n, why in sorted(r.mixing_refused.items()):
            key = f"not evaluated at N = {n} ({why})"
            refused[key] = refused.get(key, 0) + 1
    if refused:
        lines.append("")
        lines += [f"* {count} table(s) {what}" for what, count in refused.items()]
    return lines + [""]


def _mixing_cell(r: CandidateResult, n: int) -> str:
    return "not evaluated" if n in r.mixing_refused else fmt_mixing(r.mixing.get(n))


def _robust_ns(res: SearchResult) -> list[int]:
    return [n for n in res.ns if any(n in r.robustness for r in res.ranked)]


def _robustness_md(res: SearchResult) -> list[str]:
    """The section on robustness to one delay (``--robustness``); nothing without figures."""
    ns = _robust_ns(res)
    order = res.most_robust()
    if not ns or not order:
        return []
    first = next(r.robustness[n] for r in order for n in ns if n in r.robustness)
    lines = ["## Robustness to one delay (SPEC §10)", "",
             "Configurations with a schedule of at most one delay that ends in a loss of separation or a fuel "
             f"emergency ({first.set} per N; computed by the {first.engine}). Ordered by that count at the largest N, "
             "then the violations and inefficiency of the undisturbed runs (what robustness costs).", ""]
    lines += _ranked_table(order, ns, column="not robust", cell=lambda r, n: fmt_robustness(r.robustness.get(n)))
    best = order[0]
    paper = next((r for r in res.ranked if r.candidate.name == "paper-default" and r.robustness), None)
    lines += ["", f"Most delay-robust table: `{best.candidate.name}` ({best.candidate.label})."]
    if paper is not None and paper is not best:
        lines.append("The paper's table: " + ", ".join(f"N = {n}: {fmt_robustness(paper.robustness.get(n))}"
                                                       for n in ns if n in paper.robustness) + " not robust.")
    return lines + [""]


def _index_md(res: SearchResult, best_files: list[tuple[str, CandidateResult]]) -> str:
    ns = res.ns
    robust_ns = _robust_ns(res)
    mixing_ns = _mixing_ns(res)
    pruned = sum(r.pruned for r in res.ranked)
    lines = [
        f"# design-rules: space {res.space.name!r}",
        "",
        res.space.description or "",
        "",
        f"Lattice `{res.lattice.spec}`, fuel {res.fuel}, plans of length ≥ {res.min_len}; "
        f"N = {', '.join(map(str, ns))} "
        f"({', '.join(f'{res.configurations[n]:,} configurations at N = {n}' for n in ns)}).",
        "",
        f"* candidates: {len(res.ranked)} distinct tables "
        f"({', '.join(f'{b}: {k}' for b, k in res.space.size_by_block().items())} before de-duplication)",
        f"* pruned by the Z3 pairwise proof on `{res.lattice.spec}`: {pruned}",
    ]
    for i, n in enumerate(ns):
        reached = res.reached(n)
        zero = sum(r.evaluations[n].violations == 0 for r in reached)
        lines.append(f"* evaluated exhaustively at N = {n}: {len(reached)} ({zero} with no violation)")
    if res.keep:
        lines.append(f"* advancing between N stages: the best {', '.join(map(str, res.keep))} "
                     "(fewest violations, then least inefficiency)")
    summed = sum(r.proof.get("seconds", 0.0) for r in res.ranked) + sum(
        e.seconds for r in res.ranked for e in r.evaluations.values())
    lines += [f"* search time: {res.seconds:.0f} s wall clock ({res.from_store} results from the store); "
              f"compute summed over every proof and evaluation, stored ones included: {summed:.0f} s "
              f"(proof solver time {sum(r.proof.get('seconds', 0.0) for r in res.ranked):.0f} s; "
              + ", ".join(f"N = {n}: {sum(r.evaluations[n].seconds for r in res.reached(n)):.0f} s" for n in ns)
              + ")", ""]
    best = res.best
    if best is not None:
        lines += ["## Best table", "", f"`{best.candidate.name}` — {best.candidate.label}", ""]
        for n in ns:
            e = best.evaluations.get(n)
            if e is not None:
                lines.append(f"* N = {n}: {e.loss_of_separation:,} losses of separation, {e.livelock:,} livelocks, "
                             f"{e.late:,} late of {e.configurations:,}; inefficiency "
                             f"{'–' if e.inefficiency is None else f'{e.inefficiency:.4f}'}")
        lines += [f"* proof: {_proof_cell(best)}", ""]
    lines += ["## Fewest violations at each N", "",
              "| N | name | change from the paper's table | losses / fuel emergencies / inefficiency |",
              "|---:|---|---|---|"]
    for n in ns:
        b = res.best_at(n)
        if b is not None:
            lines.append(f"| {n} | `{b.candidate.name}` | {b.candidate.label} | {fmt_evaluation(b.evaluations[n])} |")
    paper = next((r for r in res.ranked if r.candidate.name == "paper-default"), None)
    if paper is not None and paper.evaluations:
        lines += ["", "The paper's table: " + ", ".join(
            f"N = {n}: {fmt_evaluation(paper.evaluations.get(n))}" for n in ns if n in paper.evaluations) + "."]
    stopped = {}
    for r in res.ranked:
        if r.stopped and r.stopped.startswith("not evaluated"):
            stopped[r.stopped] = stopped.get(r.stopped, 0) + 1
    for why, k in stopped.items():
        lines.append(f"* {k} candidate(s) {why}")
    lines.append("")
    if best_files:
        lines += ["Rules files (for `check-safety --rules FILE`): "
                  + ", ".join(f"[`{f}`]({f})" for f, _ in best_files), ""]
    lines += _robustness_md(res)
    lines += _mixing_md(res)
    lines += [
        "## Ranking",
        "",
        "Each N column: losses of separation / fuel emergencies (livelock + late) / inefficiency. "
        "Ranked by violations at each N from the smallest up (not evaluated: worst), then inefficiency "
        "from the largest N down.",
        "",
        "| rank | name | change from the paper's table | proof | " + " | ".join(f"N = {n}" for n in ns)
        + "".join(f" | not robust to one delay, N = {n}" for n in robust_ns)
        + "".join(f" | fail mixed, N = {n}" for n in mixing_ns) + " |",
        "|---:|---|---|---|" + "---|" * (len(ns) + len(robust_ns) + len(mixing_ns)),
    ]
    shown = [r for r in res.ranked if r.evaluations]
    for rank, r in enumerate(shown, 1):
        cells = [str(rank), f"`{r.candidate.name}`", r.candidate.label, _proof_cell(r)]
        cells += [fmt_evaluation(r.evaluations.get(n)) for n in ns]
        cells += [fmt_robustness(r.robustness.get(n)) for n in robust_ns]
        cells += [_mixing_cell(r, n) for n in mixing_ns]
        lines.append("| " + " | ".join(cells) + " |")
    pruned_rows = [r for r in res.ranked if r.pruned]
    if pruned_rows:
        lines += ["", f"## Pruned by the pairwise proof ({len(pruned_rows)})", "",
                  "| name | change from the paper's table | proof |", "|---|---|---|"]
        lines += [f"| `{r.candidate.name}` | {r.candidate.label} | {_proof_cell(r)} |" for r in pruned_rows]
    lines.append("")
    return "\n".join(lines)


def _pareto_panel(ax, pts, *, ylabel: str, title: str, symlog: bool = False) -> None:
    """One scatter of ``(inefficiency, y, result)`` with its Pareto front and the paper's table;
    ``{count}`` in ``title`` is the number of points."""
    ax.scatter([p[0] for p in pts], [p[1] for p in pts], s=12, alpha=0.55, label="candidates")
    front, best_y = [], math.inf
    for x, y, _ in sorted(pts, key=lambda p: (p[0], p[1])):
        if y < best_y:
            front.append((x, y))
            best_y = y
    if front:
        ax.plot(*zip(*front), "r-o", ms=4, lw=1, label="Pareto front")
    paper = [p for p in pts if p[2].candidate.name == "paper-default"]
    if paper:
        ax.scatter([paper[0][0]], [paper[0][1]], marker="*", s=160, c="k", label="paper's table", zorder=3)
    ax.set_xlabel("inefficiency (Σ flown / shortest, pooled)")
    ax.set_ylabel(ylabel)
    ax.set_title(title.format(count=len(pts)))
    if symlog:
        ax.set_yscale("symlog", linthresh=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)


def _pareto(res: SearchResult, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [n for n in res.ns if res.reached(n)]
    robust_ns = [n for n in _robust_ns(res) if n in panels]
    rows = 2 if robust_ns else 1
    fig, axes = plt.subplots(rows, len(panels), figsize=(5.2 * len(panels), 4.2 * rows), squeeze=False)
    for ax, n in zip(axes[1] if rows == 2 else (), panels):
        _pareto_panel(ax, [(r.evaluations[n].inefficiency, r.robustness[n].not_robust, r) for r in res.reached(n)
                           if n in r.robustness and r.evaluations[n].inefficiency is not None],
                      ylabel="configurations not robust to one delay",
                      title=f"N = {n}: one delay (SPEC §10), {{count}} rule sets")
    for ax in (axes[1][len(robust_ns):] if rows == 2 else ()):
        ax.axis("off")
    for ax, n in zip(axes[0], panels):
        pts = [(r.evaluations[n].inefficiency, r.evaluations[n].violations, r) for r in res.reached(n)
               if r.evaluations[n].inefficiency is not None]
        _pareto_panel(ax, pts, ylabel="losses of separation + fuel emergencies",
                      title=f"N = {n}: {{count}} rule sets ({res.configurations[n]:,} configurations)",
                      symlog=max((p[1] for p in pts), default=0) > 50)
    fig.suptitle(f"design-rules, space {res.space.name!r} on {res.lattice.spec}")
    fig.tight_layout()
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)


def write_outputs(res: SearchResult, out_dir: str | Path) -> list[Path]:
    """Write the four outputs into ``out_dir`` (created if missing); returns the paths written."""
    files = AtomicFiles(out_dir)  # all renamed into place once every one is written
    with files:
        with files.path("candidates.jsonl").open("w") as fh:
            rank = 0
            for r in res.ranked:
                rank += 0 if r.pruned or not r.evaluations else 1
                fh.write(json.dumps(r.to_json(rank=rank if r.evaluations and not r.pruned else None)) + "\n")
        best_files = []
        top = [r for r in res.ranked if r.evaluations and not r.pruned][:BEST_COUNT]
        for k, r in enumerate(top, 1):
            fname = f"best-{k}.toml"
            comment = [f"design-rules rank {k} of space {res.space.name!r} on {res.lattice.spec}: {r.candidate.label}"]
            comment += [f"N = {n}: {fmt_evaluation(r.evaluations.get(n))} (losses / fuel emergencies / inefficiency)"
                        for n in res.ns if n in r.evaluations]
            comment.append(f"pairwise proof: {_proof_cell(r)}")
            files.path(fname).write_text(rules_toml(r.candidate.rules, comment=comment))
            best_files.append((fname, r))
        robust = res.most_robust()
        if robust:
            r = robust[0]
            comment = [f"design-rules: the most delay-robust table of space {res.space.name!r} on {res.lattice.spec}: "
                       f"{r.candidate.label}"]
            comment += [f"N = {n}: not robust to one delay {fmt_robustness(r.robustness[n])}; undisturbed "
                        f"{fmt_evaluation(r.evaluations.get(n))} (losses / fuel emergencies / inefficiency)"
                        for n in res.ns if n in r.robustness]
            comment.append(f"pairwise proof: {_proof_cell(r)}")
            files.path("most-robust.toml").write_text(rules_toml(r.candidate.rules, comment=comment))
            best_files.append(("most-robust.toml", r))
        if any(res.reached(n) for n in res.ns):
            _pareto(res, files.path("pareto.png"))
        files.path("index.md").write_text(_index_md(res, best_files))
    return files.written
