"""examples/tour.ipynb runs top to bottom in a Jupyter kernel (nbclient; issue 32), and what
it shows is what the reports' and the viewer's ``_repr_html_`` promise.

nbclient, nbformat and ipykernel are in the ``[test]`` extra, so nothing here skips.  The
cells assert their own figures (13,840 configurations hold at N = 3; the witness replays);
this test checks every cell ran without an error and the rich outputs: the summary tables,
the viewer inline (an ``<iframe srcdoc>``, nothing fetched) and the curve as a PNG.
"""

from __future__ import annotations

import html
import json
from pathlib import Path

import nbformat
from nbclient import NotebookClient

from checkers import check_safety
from checkers.traces.html import TraceView, view_trace

ROOT = Path(__file__).resolve().parent.parent
TOUR = ROOT / "examples" / "tour.ipynb"
LOS = ROOT / "docs" / "traces" / "loss_of_separation-n4-00007961.json"


def test_tour_is_the_only_notebook_of_examples_and_has_no_stored_outputs():
    assert sorted(p.name for p in (ROOT / "examples").glob("*.ipynb")) == ["tour.ipynb"]
    nb = nbformat.read(TOUR, as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert len(code) == 6 and all(not c.outputs and c.execution_count is None for c in code)
    assert (ROOT / "docs" / "tour.ipynb").resolve() == TOUR  # the site renders this same file


def test_the_tour_executes_in_a_kernel(tmp_path):
    nb = nbformat.read(TOUR, as_version=4)
    NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert [c.execution_count for c in code] == [1, 2, 3, 4, 5, 6]
    assert not [o for c in code for o in c.outputs if o.output_type == "error"]
    shown = [next((o["data"] for o in c.outputs if o.output_type == "execute_result"), {}) for c in code]
    safety, robust, viewer, replay, chance, curve = shown
    assert "check_safety: holds" in safety["text/html"] and "13,840" in safety["text/html"]
    assert "check_safety: violation" in robust["text/html"] and "robustness: robust" in robust["text/html"]
    assert viewer["text/html"].startswith("<iframe srcdoc=") and 'sandbox="allow-scripts"' in viewer["text/html"]
    assert "check_trace: reproduces" in replay["text/html"]
    assert "<b>check_probability</b>" in chance["text/html"] and "P(FE) at p_delay = 1/20" in chance["text/html"]
    assert "probability_polynomials" in curve["text/html"]
    images = [o for o in code[5].outputs if o.output_type == "display_data" and "image/png" in o["data"]]
    assert len(images) == 1
    printed = "".join(o.get("text", "") for o in code[1].outputs if o.output_type == "stream")
    assert "with the delay schedule [[" in printed


def test_the_viewer_inline_is_the_offline_page_in_a_sandboxed_frame():
    doc = json.loads(LOS.read_text())
    view = view_trace(doc)
    assert isinstance(view, TraceView) and "index=7961" in repr(view)
    frame = view._repr_html_()
    page = view.page
    assert frame.count("<iframe ") == 1 and html.unescape(frame.split('srcdoc="', 1)[1].split('" title=', 1)[0]) == page
    # nothing is fetched: no src= or href= anywhere in the page (the SVG namespace is a name, not a fetch)
    assert page.count("<script") == 2 and " src=" not in page and "href=" not in page and "@import" not in page
    assert 'id="lattice"' in page and '"index":7961' in page


def test_the_summary_table_escapes_and_lists_every_outcome():
    report = check_safety(n=2, lattice="para:2x2", min_len=1)
    table = report._repr_html_()
    assert table.startswith("<table>") and table.count("<tr>") == 3 + len(report.outcomes) + 1
    for kind, count in report.outcomes.items():
        assert f"<th style=\"text-align: left\">{kind.replace('_', ' ')}</th><td style=\"text-align: left\">{count:,}</td>" in table
