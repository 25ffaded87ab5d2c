"""Pictures of a counterexample trace: text table, static image, GIF and HTML slider.

Everything is read from the ``aam-trace/1`` document (:mod:`checkers.traces.format`): the
lattice's vertices, each step's positions and headings, the violation.  Matplotlib runs
with the Agg backend (no display needed).
"""

from __future__ import annotations

import base64
import io
import math
from pathlib import Path

from models.lattice import DIRECTION_NAMES

__all__ = ["text_table", "holds_of", "draw_trace", "animate_gif", "html_slider"]

_SQ3 = math.sqrt(3) / 2


def _xy(qr) -> tuple[float, float]:
    q, r = qr
    return (q + r / 2, r * _SQ3)


def _cycle_start(doc: dict) -> int | None:
    v = doc.get("violation") or {}
    return v.get("cycle_start") if v.get("kind") == "livelock" else None


def _delays(doc: dict) -> list[tuple[int, int]]:
    """The ``(t, aircraft)`` delays of a witness trace (SPEC §10), none for other traces."""
    dist = doc.get("disturbance") or {}
    return [tuple(d) for d in dist.get("schedule", ())] if dist.get("kind") == "delay" else []


def holds_of(doc: dict) -> list[tuple[int, int]]:
    """The ``(t, aircraft)`` holds of a trace (SPEC §11): airborne at ``t`` and ``t + 1`` on one
    vertex, not delayed.  Read from the steps, so a trace without decisions shows them too."""
    late = set(_delays(doc))
    steps = doc["steps"]
    return [(a["t"], k) for a, b in zip(steps, steps[1:])
            for k, (p, q) in enumerate(zip(a["positions"], b["positions"]))
            if p is not None and q is not None and list(p) == list(q) and (a["t"], k) not in late]


def _noncompliant(doc: dict) -> int | None:
    dist = doc.get("disturbance") or {}
    return dist.get("aircraft") if dist.get("kind") == "noncompliant" else None


def text_table(doc: dict) -> str:
    """Time × aircraft: ``(q,r) heading`` per cell, ``·`` once landed, the violation below.

    Complexity :math:`O(T·N)`.
    """
    aircraft = doc["aircraft"]
    width = 13
    head = " t  | " + " | ".join(f"{'#%d p%s' % (a['id'], a.get('priority', a['id'])):<{width}}" for a in aircraft)
    lines = [
        f"trace {doc.get('lattice')} {doc.get('resolver')} fuel {doc.get('fuel')}: {doc.get('outcome')}"
        + (f" ({doc['subkind']})" if doc.get("subkind") else ""),
        "plans: " + ", ".join(f"#{a['id']} {tuple(a['origin'])}→{tuple(a['destination'])}" for a in aircraft),
        head,
        "-" * len(head),
    ]
    cyc = _cycle_start(doc)
    holds = holds_of(doc)
    for step in doc["steps"]:
        cells = []
        for pos, h in zip(step["positions"], step["headings"]):
            cells.append("·" if pos is None else f"({pos[0]:+d},{pos[1]:+d}) {DIRECTION_NAMES[h] if h is not None else '-'}")
        mark = "  ← cycle starts" if cyc is not None and step["t"] == cyc else ""
        late = [i for t, i in _delays(doc) if t == step["t"]]
        if late:
            mark += "  ← delayed in this step: aircraft " + ", ".join(map(str, late))
        held = [i for t, i in holds if t == step["t"]]
        if held:
            mark += "  ← holds in this step: aircraft " + ", ".join(map(str, held))
        lines.append(f"{step['t']:>3} | " + " | ".join(f"{c:<{width}}" for c in cells) + mark)
    if _noncompliant(doc) is not None:
        lines.append(f"aircraft {_noncompliant(doc)} is non-compliant: it flies its nominal moves")
    lines.append(_violation_text(doc))
    return "\n".join(lines)


def _violation_text(doc: dict) -> str:
    v = doc.get("violation")
    if v is None:
        return "no violation"
    if v["kind"] == "loss_of_separation":
        if v.get("conflict") == "vertex":
            where = f"at vertex {tuple(v['vertex'])}"
        elif v.get("conflict") == "distance":  # check-safety --min-distance: closer than the rule along the segments
            where = f"{v['distance']:.3f} edge apart along {v['segments'][0]} and {v['segments'][1]}"
        else:
            where = f"swapping along edge {v.get('edge')}"
        return f"LOSS OF SEPARATION at t={v['t']}: aircraft {v['aircraft'][0]} and {v['aircraft'][1]} {where}"
    if v["kind"] == "livelock":
        return (f"LIVELOCK: the state at t={v['t']} is the state at t={v['cycle_start']} (back to state {v['cycle_start']}); "
                f"aircraft {v['aircraft']} never land")
    if v["kind"] == "invalid_move":  # written by checkers.properties.assert_moves_are_edges
        return f"INVALID MOVE at t={v['t']}: {v.get('problem')}"
    sub = f" ({v['subkind']})" if v.get("subkind") else ""
    return f"FUEL EMERGENCY{sub} at t={v['t']}: aircraft {v['aircraft']} still airborne"


def _figure(doc: dict, upto: int | None = None):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    verts = [tuple(v) for v in doc["vertices"]]
    vset = set(verts)
    fig, ax = plt.subplots(figsize=(7, 6.5))
    for q, r in verts:  # lattice edges, each once
        for dq, dr in ((1, 0), (0, 1), (-1, 1)):
            if (q + dq, r + dr) in vset:
                (x0, y0), (x1, y1) = _xy((q, r)), _xy((q + dq, r + dr))
                ax.plot([x0, x1], [y0, y1], color="#dddddd", lw=1, zorder=1)
    ax.scatter(*zip(*[_xy(v) for v in verts]), s=14, color="#bbbbbb", zorder=2)
    steps = doc["steps"] if upto is None else doc["steps"][: upto + 1]
    cmap = plt.get_cmap("tab10")
    cyc = _cycle_start(doc)
    for a in doc["aircraft"]:
        k, colour = a["id"], cmap(a["id"] % 10)
        pts = [(s["t"], s["positions"][k]) for s in steps if s["positions"][k] is not None]
        xs = [_xy(p)[0] + 0.06 * (k - 1.5) for _, p in pts]  # small offset keeps shared edges apart
        ys = [_xy(p)[1] + 0.04 * (k - 1.5) for _, p in pts]
        nc = k == _noncompliant(doc)
        ax.plot(xs, ys, "--" if nc else "-", color=colour, lw=2, zorder=3,
                label=f"#{k} (priority {a.get('priority', k)}{', non-compliant' if nc else ''})")
        for t, i in _delays(doc):  # a delayed aircraft: a square on the vertex it stayed on
            if i == k and t < len(steps) and steps[t]["positions"][k] is not None:
                x, y = _xy(steps[t]["positions"][k])
                ax.scatter([x], [y], s=160, marker="s", facecolors="none", edgecolors="orange", linewidths=2.5, zorder=5)
        if cyc is not None:
            cx = [x for (t, _), x in zip(pts, xs) if t >= cyc]
            cy = [y for (t, _), y in zip(pts, ys) if t >= cyc]
            ax.plot(cx, cy, "-", color=colour, lw=6, alpha=0.3, zorder=2)
        for (t, _), x, y in zip(pts, xs, ys):
            ax.annotate(str(t), (x, y), fontsize=7, color=colour, xytext=(3, 3), textcoords="offset points", zorder=5)
        ox, oy = _xy(a["origin"])
        dx, dy = _xy(a["destination"])
        ax.scatter([ox], [oy], s=90, facecolors="none", edgecolors=[colour], linewidths=2, zorder=4)
        ax.scatter([dx], [dy], s=140, marker="*", color=colour, zorder=4)
    v = doc.get("violation")
    if v and v["kind"] == "loss_of_separation" and (upto is None or upto >= v["t"]):
        if v.get("conflict") == "vertex":
            x, y = _xy(v["vertex"])
        elif v.get("conflict") == "distance":  # between the two aircraft at their closest: the segments' midpoints
            pts = [_xy(p) for seg in v["segments"] for p in seg]
            x, y = sum(p[0] for p in pts) / 4, sum(p[1] for p in pts) / 4
        else:
            (x0, y0), (x1, y1) = _xy(v["edge"][0]), _xy(v["edge"][1])
            x, y = (x0 + x1) / 2, (y0 + y1) / 2
        ax.scatter([x], [y], s=400, marker="X", color="red", zorder=6)
    ax.set_title(_violation_text(doc) if upto is None else f"t = {steps[-1]['t']}", fontsize=9)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.legend(loc="lower left", fontsize=7, title="○ origin  ★ destination" + ("  □ delayed" if _delays(doc) else ""),
              title_fontsize=7)
    if cyc is not None:
        ax.text(0.99, 0.01, f"thick: the cycle from t={cyc}", transform=ax.transAxes, ha="right", fontsize=7)
    return fig


def draw_trace(doc: dict, path: str | Path) -> Path:
    """Write the picture of the whole trace (``.png`` or ``.svg``, by suffix)."""
    import matplotlib.pyplot as plt

    path = Path(path)
    fig = _figure(doc)
    fig.savefig(path, dpi=110, bbox_inches="tight", metadata={"Date": None} if path.suffix == ".svg" else None)
    plt.close(fig)
    return path


def _frames_png(doc: dict, dpi: int) -> list[bytes]:
    """One PNG per time step: the paths up to that step."""
    import matplotlib.pyplot as plt

    frames = []
    for t in range(len(doc["steps"])):
        fig = _figure(doc, upto=t)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=dpi)
        plt.close(fig)
        frames.append(buf.getvalue())
    return frames


def animate_gif(doc: dict, path: str | Path) -> Path:
    """One frame per time step (Pillow writer)."""
    from PIL import Image

    frames = [Image.open(io.BytesIO(png)).convert("P") for png in _frames_png(doc, 70)]
    path = Path(path)
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=700, loop=0)
    return path


def html_slider(doc: dict, path: str | Path) -> Path:
    """A self-contained HTML page: one inline PNG per time step and a slider."""
    imgs = [base64.b64encode(png).decode() for png in _frames_png(doc, 80)]
    tags = "\n".join(
        f'<img id="f{t}" src="data:image/png;base64,{b}" style="display:{"block" if t == 0 else "none"}">'
        for t, b in enumerate(imgs)
    )
    page = f"""<!doctype html><html><head><meta charset="utf-8"><title>trace</title></head><body>
<p>{_violation_text(doc)}</p>
<input type="range" min="0" max="{len(imgs) - 1}" value="0" id="s" oninput="show(this.value)"> t = <span id="t">0</span>
{tags}
<script>function show(v){{for(let i=0;i<{len(imgs)};i++)document.getElementById('f'+i).style.display=(i==v)?'block':'none';\
document.getElementById('t').textContent=v;}}</script>
</body></html>
"""
    path = Path(path)
    path.write_text(page)
    return path
