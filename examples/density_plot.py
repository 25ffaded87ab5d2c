"""Draw docs/scale/fig_density.png and print docs/scale.md's tables from examples/density.py's rows.

    python examples/density_plot.py docs/scale/density.jsonl docs/scale/fig_density.png

The crossing of 10⁻³ is interpolated linearly in log P between the last density whose
Clopper–Pearson upper bound is below 10⁻³ and the first whose lower bound is above it.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

TABLES = ("paper", "collaborative", "most-robust")


def rows_of(path: str) -> list[dict]:
    return [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]


def crossing(points: list[dict], level: float = 1e-3) -> str:
    """The density where P(LoS) crosses ``level`` on one lattice, as text."""
    pts = sorted(points, key=lambda r: r["density"])
    below = [r for r in pts if r["clopper_pearson"][1] < level]
    above = [r for r in pts if r["clopper_pearson"][0] > level]
    if not above:
        return f"> {pts[-1]['density']:.3f}" if pts else "n/a"
    first = above[0]
    last = [r for r in below if r["density"] < first["density"]]
    if not last:
        return f"< {first['density']:.3f}"
    a, b = last[-1], first
    if a["p_los"] <= 0:
        return f"{a['density']:.3f} – {b['density']:.3f}"
    t = (math.log(level) - math.log(a["p_los"])) / (math.log(b["p_los"]) - math.log(a["p_los"]))
    return f"≈ {a['density'] + t * (b['density'] - a['density']):.3f} ({a['density']:.3f} – {b['density']:.3f})"


def main(src: str, png: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = rows_of(src)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5), sharey=True)
    floor = 1e-5
    for ax, table in zip(axes, TABLES):
        for lattice in sorted({r["lattice"] for r in rows}, key=lambda s: int(s.split(":")[1])):
            pts = sorted((r for r in rows if r["lattice"] == lattice and r["table"] == table), key=lambda r: r["density"])
            if not pts:
                continue
            ax.plot([r["density"] for r in pts], [max(r["p_los"], floor) for r in pts], marker="o", label=lattice)
        ax.axhline(1e-3, color="grey", lw=0.8, ls="--")
        ax.set_yscale("log")
        ax.set_title(f"{table} (0 drawn at {floor:g})")
        ax.set_xlabel("aircraft per vertex (N / V)")
    axes[0].set_ylabel("P(loss of separation), --smc estimate")
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    print("| lattice | V | N | density | " + " | ".join(f"{t}: P(LoS) [95 % CP]" for t in TABLES) + " |")
    print("|---|---:|---:|---:|" + "---|" * len(TABLES))
    keys = sorted({(r["lattice"], r["vertices"], r["n"]) for r in rows}, key=lambda k: (int(k[0].split(":")[1]), k[2]))
    for lattice, v, n in keys:
        cells = []
        for t in TABLES:
            got = [r for r in rows if (r["lattice"], r["n"], r["table"]) == (lattice, n, t)]
            if not got:
                cells.append("–")
                continue
            r = got[0]
            lo, hi = r["clopper_pearson"]
            cells.append(f"{r['p_los']:.3g} [{lo:.2g}, {hi:.2g}] ({r['samples']:,})")
        print(f"| {lattice} | {v} | {n} | {n / v:.3f} | " + " | ".join(cells) + " |")
    print()
    print("| lattice | " + " | ".join(f"{t}: density where P(LoS) crosses 1e-3" for t in TABLES) + " |")
    print("|---|" + "---|" * len(TABLES))
    for lattice in sorted({r["lattice"] for r in rows}, key=lambda s: int(s.split(":")[1])):
        print(f"| {lattice} | " + " | ".join(
            crossing([r for r in rows if r["lattice"] == lattice and r["table"] == t]) for t in TABLES) + " |")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
