"""The interactive trace viewer: one self-contained HTML page (``show-trace --html``).

The page embeds the trace document (with its decisions) and the explanation sentences
of :mod:`checkers.traces.explain` as JSON and draws the lattice as SVG with inline
JavaScript: no network, no external file.  Controls: play, pause, step back/forward,
the keyboard arrows (and space to play/pause, Home/End), a time slider; hovering or
clicking an aircraft shows its flight plan and its decision at that step.  At the
violation time the pair that lost separation (and the vertex or edge) is highlighted;
for a livelock, the repeated state is marked and the repeating lap drawn thick
(``.cycle-path``).

Stable hooks for tests and scripts: ``#time`` (current t), ``#slider``, ``#play``,
``#pause``, ``#prev``, ``#next``, ``#lattice`` (the SVG), ``.aircraft[data-id]``
(one ``<g>`` per airborne aircraft, class ``violation`` at the violation), ``.violation``,
``#violation-text``, ``#decision`` (the selected aircraft's decision), ``#step-text``
(the step's explanation), ``#cycle`` (livelock: shown at the repeated states),
``body[data-t]``.  A witness trace of SPEC §10 marks its disturbance: the aircraft delayed
in the step ``t → t+1`` carries class ``delayed`` at ``t`` (``#disturbance-text`` says so),
the non-compliant aircraft class ``noncompliant`` throughout (and in the legend).  A results page (:func:`results_page`) lists counterexamples as
``.counterexample`` rows, each opening its trace's viewer.
"""

from __future__ import annotations

import html
import json
from pathlib import Path

from checkers.traces.explain import (
    aircraft_text,
    disturbance_lines,
    explain_document,
    plain_words,
    step_text,
)

__all__ = ["results_page", "viewer_page", "write_viewer", "TraceView", "view_trace", "html_table", "inline_page"]


def _payload(trace) -> dict:
    from checkers.traces.explain import with_decisions

    doc = with_decisions(trace)
    steps = len(doc["decisions"])
    return {
        "trace": {k: v for k, v in doc.items() if k != "decisions"},
        "decisions": doc["decisions"],
        "text": {
            "aircraft": [[aircraft_text(doc, t, k) for k in range(len(doc["aircraft"]))] for t in range(steps)],
            "steps": [step_text(doc, t) for t in range(steps)],
            "explanation": explain_document(doc),
            "plain": plain_words(doc),
        },
    }


def _json_for_script(data) -> str:
    # "</" must not appear inside <script>; the JSON stays valid JSON.
    return json.dumps(data, separators=(",", ":")).replace("</", "<\\/")


_STYLE = """
body{font-family:system-ui,sans-serif;margin:12px;color:#222}
#bar{display:flex;gap:6px;align-items:center;margin:6px 0;white-space:nowrap;flex-wrap:wrap}
#bar button{font-size:14px;padding:2px 10px}
#slider{width:320px}
#main{display:flex;gap:16px;align-items:flex-start}
#lattice{border:1px solid #ddd;background:#fff}
.edge{stroke:#ddd;stroke-width:1}
.vertex{fill:#bbb}
.path{fill:none;stroke-width:3;stroke-opacity:.45}
.cycle-path{fill:none;stroke-width:10;stroke-opacity:.2}
.aircraft circle{stroke:#000;stroke-width:1;cursor:pointer}
.aircraft.selected circle{stroke-width:3}
.aircraft text{font-size:13px;pointer-events:none;font-weight:bold}
.aircraft.violation circle{stroke:#e00;stroke-width:4}
.aircraft.delayed circle{stroke:#e90;stroke-width:5;stroke-dasharray:5 3}
.aircraft.holding circle{stroke:#06c;stroke-width:5;stroke-dasharray:2 2}
.aircraft.noncompliant circle{stroke:#808;stroke-width:4;stroke-dasharray:2 2}
#disturbance-text{color:#a50;font-weight:bold}
.marker.violation{fill:none;stroke:#e00;stroke-width:7;stroke-dasharray:8 5;stroke-opacity:.8}
.dest{font-size:14px}
#side{max-width:560px}
#decision,#step-text{white-space:pre-wrap;font-family:ui-monospace,monospace;font-size:12px;background:#f6f6f6;padding:6px;min-height:2em}
#violation-text{color:#c00;font-weight:bold}
#cycle{color:#a60;font-weight:bold}
#explanation{white-space:pre-wrap;font-family:ui-monospace,monospace;font-size:11px}
.legend span{margin-right:10px}
"""

_SCRIPT = r"""
(function(){
const D = JSON.parse(document.getElementById('trace-data').textContent);
const T = D.trace, steps = T.steps, N = T.aircraft.length, last = steps.length - 1;
const V = T.violation || null;
const DIST = T.disturbance || null;
const NC = DIST && DIST.kind==='noncompliant' ? DIST.aircraft : null;
const delayedAt = s => DIST && DIST.kind==='delay' ? DIST.schedule.filter(d=>d[0]===s).map(d=>d[1]) : [];
// A hold (SPEC §11): airborne at s and s+1 on one vertex, not delayed (as draw.holds_of).
const same = (a,b) => a && b && a[0]===b[0] && a[1]===b[1];
const holdsAt = s => s>=last ? [] : [...Array(N).keys()].filter(k=>same(steps[s].positions[k],steps[s+1].positions[k]) && !delayedAt(s).includes(k));
const colours = ['#1f77b4','#ff7f0e','#2ca02c','#d62728','#9467bd','#8c564b','#e377c2','#7f7f7f','#bcbd22','#17becf'];
const DN = ['E','NE','NW','W','SW','SE'];
const S = 64, R = Math.sqrt(3)/2;
const xy = p => [p[0] + p[1]/2, -p[1]*R];
const verts = T.vertices;
let minx=1e9,maxx=-1e9,miny=1e9,maxy=-1e9;
for (const v of verts){const [x,y]=xy(v);minx=Math.min(minx,x);maxx=Math.max(maxx,x);miny=Math.min(miny,y);maxy=Math.max(maxy,y);}
const pad = 0.8, W = (maxx-minx+2*pad)*S, H = (maxy-miny+2*pad)*S;
const px = p => { const [x,y]=xy(p); return [(x-minx+pad)*S, (y-miny+pad)*S]; };
const NS = 'http://www.w3.org/2000/svg';
const svg = document.getElementById('lattice');
svg.setAttribute('width', W); svg.setAttribute('height', H); svg.setAttribute('viewBox', `0 0 ${W} ${H}`);
function el(tag, attrs, parent){const e=document.createElementNS(NS,tag);for(const k in attrs)e.setAttribute(k,attrs[k]);(parent||svg).appendChild(e);return e;}
const key = v => v[0]+','+v[1];
const vset = new Set(verts.map(key));
for (const v of verts) for (const [dq,dr] of [[1,0],[0,1],[-1,1]]) {
  const u=[v[0]+dq,v[1]+dr]; if(!vset.has(key(u))) continue;
  const [x0,y0]=px(v),[x1,y1]=px(u); el('line',{x1:x0,y1:y0,x2:x1,y2:y1,class:'edge'});
}
for (const v of verts){const [x,y]=px(v); el('circle',{cx:x,cy:y,r:3,class:'vertex'});}
const pathLayer = el('g',{id:'paths'}), markLayer = el('g',{id:'marks'}), acLayer = el('g',{id:'aircraft'});
T.aircraft.forEach((a,k)=>{const [x,y]=px(a.destination); const t=el('text',{x:x-6,y:y+5,class:'dest','data-id':k,fill:colours[k%10]},markLayer); t.textContent='★';});
let t = 0, timer = null, selected = null;
const $ = id => document.getElementById(id);
const slider = $('slider'); slider.max = last;
function aircraftAt(k, s){ return steps[s].positions[k]; }
function draw(){
  document.body.dataset.t = t; $('time').textContent = t; slider.value = t;
  pathLayer.innerHTML=''; acLayer.innerHTML=''; markLayer.querySelectorAll('.marker').forEach(m=>m.remove());
  for (let k=0;k<N;k++){
    const pts=[]; for(let s=0;s<=t;s++){const p=aircraftAt(k,s); if(p) pts.push(px(p).join(','));}
    if (pts.length>1) el('polyline',{points:pts.join(' '),class:'path',stroke:colours[k%10]},pathLayer);
    if (V && V.kind==='livelock' && t>V.cycle_start){  // the lap that repeats, drawn thick
      const lap=[]; for(let s=V.cycle_start;s<=t;s++){const p=aircraftAt(k,s); if(p) lap.push(px(p).join(','));}
      if (lap.length>1) el('polyline',{points:lap.join(' '),class:'cycle-path',stroke:colours[k%10]},pathLayer);
    }
  }
  const atViolation = V && V.kind==='loss_of_separation' && t===V.t;
  const late = delayedAt(t);
  const held = holdsAt(t);
  $('disturbance-text').textContent = [...late.map(k=>`aircraft ${k} is delayed in this step (${t} → ${t+1})`),
    ...held.map(k=>`aircraft ${k} holds in this step (${t} → ${t+1})`)].join('; ');
  for (let k=0;k<N;k++){
    const p = aircraftAt(k,t); if(!p) continue;
    const [x,y]=px(p), h=steps[t].headings[k];
    const bad = atViolation && V.aircraft.includes(k);
    const g = el('g',{class:'aircraft'+(bad?' violation':'')+(late.includes(k)?' delayed':'')+(held.includes(k)?' holding':'')+(NC===k?' noncompliant':'')+(selected===k?' selected':''),'data-id':k,transform:`translate(${x},${y})`},acLayer);
    el('circle',{r:14,fill:colours[k%10]},g);
    if (h!==null && h!==undefined){ const a=-h*Math.PI/3; el('line',{x1:0,y1:0,x2:22*Math.cos(a),y2:22*Math.sin(a),stroke:'#000','stroke-width':2},g); }
    const lab=el('text',{x:-4,y:5,fill:'#fff'},g); lab.textContent=k;
    const tip=el('title',{},g); tip.textContent='aircraft '+k+' at ('+p+') heading '+(h==null?'-':DN[h])+(NC===k?' (non-compliant)':'')+(late.includes(k)?' (delayed in this step)':'')+(held.includes(k)?' (holds in this step)':'');
    g.addEventListener('mouseenter',()=>showDecision(k));
    g.addEventListener('click',()=>{selected=(selected===k?null:k); draw();});
  }
  if (atViolation){
    let c;
    if (V.conflict==='vertex'){const [x,y]=px(V.vertex); c=el('circle',{cx:x,cy:y,r:20,class:'marker violation'},markLayer);}
    else if (V.conflict==='distance'){for (const s of V.segments){const [x0,y0]=px(s[0]),[x1,y1]=px(s[1]); el('line',{x1:x0,y1:y0,x2:x1,y2:y1,class:'marker violation'},markLayer);}}
    else {const [x0,y0]=px(V.edge[0]),[x1,y1]=px(V.edge[1]); c=el('line',{x1:x0,y1:y0,x2:x1,y2:y1,class:'marker violation'},markLayer);}
    $('violation-text').textContent = D.violation_text;
  } else $('violation-text').textContent = '';
  const cyc = V && V.kind==='livelock' && (t===V.cycle_start || t===V.t);
  $('cycle').textContent = cyc ? `repeated state: t = ${V.t} is the state of t = ${V.cycle_start} (back to state ${V.cycle_start})` : '';
  $('cycle').className = cyc ? 'repeated' : '';
  const s = decisionStep();
  $('decision-label').textContent = s < 0 ? '' : (s === t ? `at t = ${s} (step ${s} → ${s+1})` : `that led here, at t = ${s} (step ${s} → ${s+1})`);
  $('step-text').textContent = s < 0 ? 'no step' : (D.text.steps[s].join('\n') || D.text.plain);
  showDecision(selected);
}
// The decision made at t (the move t → t+1); at the last state, the one that led to it.
function decisionStep(){ return Math.min(t, D.decisions.length - 1); }
function showDecision(k){
  const box=$('decision');
  if (k===null || k===undefined){ box.textContent='hover or click an aircraft for its plan and decision'; box.dataset.id=''; return; }
  const a=T.aircraft[k];
  let s = `aircraft ${k} (priority ${a.priority}): plan (${a.origin}) → (${a.destination})\n`;
  const st = decisionStep();
  s += st < 0 ? 'no decision' : D.text.aircraft[st][k];
  box.textContent = s; box.dataset.id = k;
}
function go(s){ t=Math.max(0,Math.min(last,s)); draw(); }
function play(){ if(timer) return; if(t>=last) t=0; timer=setInterval(()=>{ go(t+1); if(t>=last) pause(); }, 800); $('play').disabled=true; $('pause').disabled=false; }
function pause(){ if(timer){clearInterval(timer); timer=null;} $('play').disabled=false; $('pause').disabled=true; }
$('play').onclick=play; $('pause').onclick=pause;
$('prev').onclick=()=>{pause(); go(t-1);}; $('next').onclick=()=>{pause(); go(t+1);};
slider.oninput=()=>{pause(); go(+slider.value);};
document.addEventListener('keydown',e=>{
  if(e.key==='ArrowRight'){pause();go(t+1);e.preventDefault();}
  else if(e.key==='ArrowLeft'){pause();go(t-1);e.preventDefault();}
  else if(e.key==='Home'){pause();go(0);e.preventDefault();}
  else if(e.key==='End'){pause();go(last);e.preventDefault();}
  else if(e.key===' '){ timer?pause():play(); e.preventDefault(); }
});
window.viewer = {go, play, pause, get t(){return t;}, last};
pause(); draw();
})();
"""


def viewer_page(trace, *, title: str | None = None) -> str:
    """The viewer of one parsed trace, as an HTML string (decisions recomputed if absent)."""
    from checkers.traces.explain import violation_lines

    data = _payload(trace)
    data["violation_text"] = " ".join(violation_lines(trace.document))
    doc = trace.document
    name = title or f"trace {doc.get('index')} {doc.get('resolver')} {doc.get('lattice')}: {doc.get('outcome')}"
    nc = (doc.get("disturbance") or {}).get("aircraft") if (doc.get("disturbance") or {}).get("kind") == "noncompliant" else None
    mark = {a["id"]: (' class="noncompliant"', " (non-compliant)") if a["id"] == nc else ("", "") for a in doc["aircraft"]}
    equipped = (doc.get("equipage") or {}).get("equipped")
    if equipped is not None:  # a mixed fleet (SPEC §13): who negotiates
        for k, (cls, text) in mark.items():
            mark[k] = (cls, text + (" (equipped)" if k in equipped else " (unequipped)"))
    legend = " ".join(
        f'<span{mark[a["id"]][0]}>#{a["id"]} priority {a.get("priority", a["id"])}: '
        f'({a["origin"][0]},{a["origin"][1]}) → ({a["destination"][0]},{a["destination"][1]}){mark[a["id"]][1]}</span>'
        for a in doc["aircraft"]
    )
    lines = disturbance_lines(doc)  # a witness's delays, non-compliance or lost rounds (SPEC §10, §13)
    disturbance = f'<div id="disturbance">{html.escape(lines[0].strip())}</div>' if lines else ""
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>{html.escape(name)}</title>
<style>{_STYLE}</style></head>
<body data-t="0">
<h3 id="title">{html.escape(name)}</h3>
<div id="bar"><button id="prev" title="step back (←)">◀</button><button id="play" title="play (space)">play</button>
<button id="pause" title="pause (space)">pause</button><button id="next" title="step forward (→)">▶</button>
<input type="range" id="slider" min="0" value="0"> t = <b id="time">0</b> / {len(doc["steps"]) - 1}
<span id="violation-text"></span> <span id="cycle"></span> <span id="disturbance-text"></span></div>
<div class="legend">{legend}</div>{disturbance}
<div id="main"><svg id="lattice" xmlns="http://www.w3.org/2000/svg"></svg>
<div id="side"><div><b>decision</b> <span id="decision-label"></span></div><div id="decision"></div>
<div><b>the step's conflicts and manoeuvres</b></div><div id="step-text"></div>
<details><summary>the whole explanation (show-trace --explain)</summary><div id="explanation">{html.escape(data["text"]["explanation"])}</div></details>
</div></div>
<script type="application/json" id="trace-data">{_json_for_script(data)}</script>
<script>{_SCRIPT}</script>
</body></html>
"""


def write_viewer(trace, path: str | Path) -> Path:
    """Write :func:`viewer_page` to ``path``."""
    path = Path(path)
    path.write_text(viewer_page(trace))
    return path


def results_page(rows: list[dict], pages: dict[int, str], *, title: str) -> str:
    """A page listing counterexamples (``rows``: ``--results`` records) with each one's viewer.

    ``pages[index]`` is the viewer HTML of that counterexample; it is embedded as an
    ``iframe`` ``srcdoc``, so the page stays one self-contained file.
    """
    items = []
    for r in rows:
        idx = r["index"]
        los = r.get("los") or {}
        what = r["outcome"] + (f" ({r['subkind']})" if r.get("subkind") else "")
        if los:
            what += f" at t={los['t']}, aircraft {los['aircraft'][0]} and {los['aircraft'][1]} ({los['kind']})"
        items.append(f'<li class="counterexample" data-index="{idx}"><a href="#" data-index="{idx}">configuration {idx}</a>: {html.escape(what)}</li>')
    frames = {str(k): v for k, v in pages.items()}
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<style>body{{font-family:system-ui,sans-serif;margin:12px}} #viewer{{width:100%;height:760px;border:1px solid #ccc}}
#list{{max-height:200px;overflow:auto}}</style></head><body>
<h3>{html.escape(title)}</h3><p>{len(rows)} counterexamples; click one to open its trace.</p>
<ol id="list">{''.join(items)}</ol>
<iframe id="viewer" title="trace viewer"></iframe>
<script type="application/json" id="pages">{_json_for_script(frames)}</script>
<script>
const P = JSON.parse(document.getElementById('pages').textContent);
function open_(i){{ document.getElementById('viewer').srcdoc = P[i]; document.body.dataset.open = i; }}
document.querySelectorAll('#list a').forEach(a => a.onclick = e => {{ e.preventDefault(); open_(a.dataset.index); }});
const first = Object.keys(P)[0]; if (first !== undefined) open_(first);
</script></body></html>
"""


# -- notebooks: the same viewer inline, and the reports' summary tables ------------------------
def inline_page(page: str, *, height: int = 560, title: str = "aam-verify") -> str:
    """``page`` (a whole HTML document) as an ``<iframe srcdoc>`` for a notebook cell.

    The frame keeps the page's ids and script apart from the notebook's and from other
    viewers in the same notebook; ``sandbox="allow-scripts"`` lets the viewer's inline
    JavaScript run without any access to the notebook.  Nothing is fetched: the page is
    in the attribute.
    """
    return (f'<iframe srcdoc="{html.escape(page, quote=True)}" title="{html.escape(title, quote=True)}" '
            f'sandbox="allow-scripts" style="width: 100%; height: {int(height)}px; border: 1px solid #ddd"></iframe>')


def html_table(rows: list[tuple[str, object]], *, caption: str) -> str:
    """A two-column HTML table (name, value), every cell escaped: the reports' ``_repr_html_``."""
    body = "".join(f"<tr><th style=\"text-align: left\">{html.escape(str(k))}</th>"
                   f"<td style=\"text-align: left\">{html.escape(str(v))}</td></tr>" for k, v in rows)
    return f"<table><caption style=\"text-align: left\"><b>{html.escape(caption)}</b></caption>{body}</table>"


class TraceView:
    """A trace shown in a notebook: the interactive viewer of :func:`viewer_page`, inline.

    ``TraceView(trace)`` (a parsed :class:`~checkers.traces.format.Trace` or an
    ``aam-trace/1`` document, such as one of ``SafetyReport.traces()``) renders as the
    viewer in an ``<iframe>`` (:func:`inline_page`: offline, no network); ``page`` is the
    HTML document itself (what ``show-trace --html`` writes).
    """

    def __init__(self, trace: object, *, height: int = 560) -> None:
        from checkers.traces.format import Trace, parse_trace

        self.trace = trace if isinstance(trace, Trace) else parse_trace(trace)
        self.height = height

    @property
    def page(self) -> str:
        return viewer_page(self.trace)

    def _repr_html_(self) -> str:
        doc = self.trace.document
        return inline_page(self.page, height=self.height, title=f"trace {doc.get('index')}: {doc.get('outcome')}")

    def __repr__(self) -> str:
        doc = self.trace.document
        return f"TraceView(index={doc.get('index')}, outcome={doc.get('outcome')!r}, steps={len(doc.get('steps', []))})"


def view_trace(trace: object, *, height: int = 560) -> TraceView:
    """:class:`TraceView` of ``trace`` (a :class:`~checkers.traces.format.Trace` or a document).

    Raises
    ------
    TraceError
        ``trace`` is a document that does not validate (:func:`~checkers.traces.format.parse_trace`).
    """
    return TraceView(trace, height=height)
