"""The README and the documentation site: links that resolve, a README that stays short and
keeps its two Quick-start commands, every command listed, the open-source files, and a
``mkdocs build --strict`` (skipped without mkdocs; ``.ci/run`` installs the ``[docs]`` extra).

Every check counts what it checked, so that a check that found nothing to check fails.
"""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
DOCS = ROOT / "docs"

# The Quick start, verbatim: .ci/run runs the second; a fresh machine with Python 3.11+ runs both.
QUICK_START = (
    "python3 -m pip install . && check-safety --n 3",
    "python3 -m pip install '.[test]' && python3 -m pytest",
)
README_MAX_BYTES = 15_000

# [text](target) and ![alt](target), target up to the first space or ')'; an optional title after it.
LINK = re.compile(r"!?\[(?:[^\]\\]|\\.)*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
FENCE = re.compile(r"^(\s*)(```|~~~)")


def _prose(text: str) -> str:
    """``text`` without fenced code blocks and inline code spans, where ``[x](y)`` is not a link."""
    out, fence = [], None
    for line in text.splitlines():
        m = FENCE.match(line)
        if fence is None and m:
            fence = m.group(2)
        elif fence is not None and line.strip().startswith(fence):
            fence = None
        elif fence is None:
            out.append(re.sub(r"`[^`]*`", "", line))
    return "\n".join(out)


def relative_links(path: Path) -> list[str]:
    """Targets of the relative links of the Markdown file ``path`` (no URL scheme, no bare anchor)."""
    targets = LINK.findall(_prose(path.read_text(encoding="utf-8")))
    return [t for t in targets if not re.match(r"^[a-z][a-z0-9+.-]*:", t, re.I) and not t.startswith("#")]


def markdown_files() -> list[Path]:
    return [README, *sorted(DOCS.rglob("*.md"))]


def console_scripts() -> list[str]:
    return list(tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"])


def nav_pages() -> list[str]:
    """The pages of mkdocs.yml's nav, relative to docs/."""
    yaml = pytest.importorskip("yaml")
    found: list[str] = []

    def walk(node) -> None:
        if isinstance(node, str):
            found.append(node)
        elif isinstance(node, list):
            for item in node:
                walk(item)
        elif isinstance(node, dict):
            for item in node.values():
                walk(item)

    walk(yaml.safe_load((ROOT / "mkdocs.yml").read_text(encoding="utf-8"))["nav"])
    return found


def test_the_link_extractor_finds_links_and_skips_code(tmp_path):
    text = "see [a](x.md#s) and ![p](img/p.png \"t\") `[no](code.md)` [u](https://e.org) [h](#top)\n```\n[no](fence.md)\n```\n"
    path = tmp_path / "probe.md"
    path.write_text(text, encoding="utf-8")
    assert relative_links(path) == ["x.md#s", "img/p.png"]


@pytest.mark.parametrize("path", markdown_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_points_at_a_file_that_exists(path):
    broken = []
    for target in relative_links(path):
        file = target.split("#", 1)[0].split("?", 1)[0]
        if not (path.parent / file).exists():
            broken.append(target)
    assert broken == [], f"{path.relative_to(ROOT)}: links to missing files: {broken}"


def test_the_readme_and_the_docs_have_links_to_check():
    counts = {p.relative_to(ROOT).as_posix(): len(relative_links(p)) for p in markdown_files()}
    # The README links to every docs page it names; the site's pages link to each other.
    assert counts["README.md"] >= 20, counts
    assert sum(counts.values()) >= 100, counts


def test_the_readme_links_to_every_page_of_the_site():
    readme_targets = {t.split("#")[0] for t in relative_links(README)}
    pages = {f"docs/{page}" for page in nav_pages()}
    assert len(pages) >= 15
    assert pages - readme_targets == set(), "pages of mkdocs.yml's nav the README's Documentation list lacks"


def test_the_readme_is_at_most_15000_bytes():
    size = len(README.read_bytes())
    assert 0 < size <= README_MAX_BYTES, f"README.md is {size:,} bytes (at most {README_MAX_BYTES:,})"


def test_the_readme_keeps_the_two_quick_start_commands_verbatim():
    text = README.read_text(encoding="utf-8")
    quick = text[text.index("## Quick start"):]
    block = quick[quick.index("```\n") + 4:quick.index("\n```", quick.index("```\n") + 4)].splitlines()
    assert block == list(QUICK_START)
    # .ci/run runs the second one, the same command but quiet (pip -q, pytest -q).
    ci = [" ".join(w for w in line.split() if w != "-q") for line in (ROOT / ".ci" / "run").read_text().splitlines()]
    assert ci.count(QUICK_START[1]) == 1


def test_every_console_script_has_one_line_in_the_readme_commands_table():
    text = README.read_text(encoding="utf-8")
    block = text[text.index("<!-- commands:begin"):text.index("<!-- commands:end -->")]
    rows = re.findall(r"^\| `([a-z][a-z0-9-]*)` \| `([^`]+)` \|", block, re.M)
    scripts = console_scripts()
    assert len(scripts) >= 11
    listed = [name for name, _ in rows]
    assert sorted(listed) == sorted(scripts), "README commands table != pyproject [project.scripts]"
    # Each row's example runs the command of its row.
    assert [example.split()[0] for _, example in rows] == listed


def test_the_license_is_mit_as_pyproject_says():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["license"] == {"text": "MIT"}
    text = (ROOT / "LICENSE").read_text(encoding="utf-8")
    assert text.startswith("MIT License\n")
    assert "Copyright (c) 2026 the aam-verify authors" in text
    assert 'THE SOFTWARE IS PROVIDED "AS IS", WITHOUT WARRANTY OF ANY KIND' in text


def test_citation_cff_cites_the_toolkit_and_the_paper():
    yaml = pytest.importorskip("yaml")
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text(encoding="utf-8"))
    assert cff["cff-version"] == "1.2.0"
    assert cff["type"] == "software" and cff["title"] == "aam-verify"
    assert cff["license"] == "MIT"
    for key in ("message", "authors", "abstract"):
        assert cff[key], key
    papers = [r for r in cff["references"] if r["title"] == "Decentralized Air Traffic Management for Advanced Air Mobility"]
    assert len(papers) == 1
    authors = [" ".join((a["given-names"], a["family-names"])) for a in papers[0]["authors"]]
    assert authors == ["Ítalo Romani de Oliveira", "Euclides Carlos Pinto Neto", "Thiago Toshio Matsumoto", "Huafeng Yu"]
    # CFF 1.2.0 (its JSON schema): required keys present, and only keys the schema knows, for
    # the file (additionalProperties false), each reference (required authors, title, type)
    # and each person or entity.
    assert {"cff-version", "message", "title", "authors"} <= set(cff) <= CFF_KEYS
    for ref in cff["references"]:
        assert {"authors", "title", "type"} <= set(ref) <= CFF_REFERENCE_KEYS and ref["type"] in CFF_REFERENCE_TYPES
    people = [*cff["authors"], *(a for r in cff["references"] for a in r["authors"])]
    assert len(people) == 5
    for who in people:
        assert set(who) <= CFF_PERSON_KEYS | {"name"} and ("family-names" in who or "name" in who), who


# From the CFF 1.2.0 schema, the keys this file may use (a subset of what the schema allows).
CFF_KEYS = {"abstract", "authors", "cff-version", "commit", "contact", "date-released", "doi", "identifiers",
            "keywords", "license", "license-url", "message", "preferred-citation", "references", "repository",
            "repository-artifact", "repository-code", "title", "type", "url", "version"}
CFF_REFERENCE_KEYS = {"abstract", "authors", "collection-title", "conference", "doi", "journal", "keywords",
                      "month", "notes", "pages", "publisher", "status", "title", "type", "url", "volume", "year"}
CFF_REFERENCE_TYPES = {"article", "conference-paper", "generic", "proceedings", "report", "unpublished"}
CFF_PERSON_KEYS = {"given-names", "family-names", "name-particle", "name-suffix", "affiliation", "email",
                   "orcid", "website", "alias"}


def test_the_changelog_keeps_a_changelog_headings():
    text = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    versions = re.findall(r"^## \[(\d+\.\d+\.\d+)\] - (\d{4}-\d{2}-\d{2}|Unreleased)$", text, re.M)
    assert ("0.1.0", "2026-12-17") in versions and versions[0] == ("0.2.0", "Unreleased")
    # Every section heading is a version heading (a typo'd one would be silently skipped).
    assert len(versions) == len(re.findall(r"^## ", text, re.M))


def test_mkdocs_build_strict(tmp_path):
    # Every plugin that mkdocs.yml names: an environment with mkdocs but without one of them
    # (CI's interpreter had mkdocs-material from elsewhere, not mkdocs-jupyter) skips here;
    # .ci/run then installs the [docs] extra and builds the site strictly itself.
    for module in ("mkdocs", "material", "mkdocstrings", "mkdocstrings_handlers.python", "mkdocs_jupyter"):
        pytest.importorskip(module)
    site = tmp_path / "site"
    proc = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
        env={**__import__("os").environ, "NO_MKDOCS_2_WARNING": "1"},
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    pages = sorted(p.relative_to(site).as_posix() for p in site.rglob("index.html"))
    assert len(pages) >= len(list(DOCS.glob("*.md"))), pages
    # The API page is generated from docstrings, not empty: one of the documented classes.
    api = (site / "api" / "index.html").read_text(encoding="utf-8")
    assert "ConfigurationSpace" in api and "assert_exhaustively_safe" in api


@pytest.mark.slow
def test_the_readme_python_example_runs_and_prints_what_its_comment_says(capsys):
    """The README's five lines, run as they are (an N = 4 check: 20-50 s on the shared 2-core machine)."""
    import checkers

    if not hasattr(checkers, "check_safety"):
        pytest.skip("checkers.check_safety (the Python API, issue 21) is not on this branch yet")
    text = README.read_text(encoding="utf-8")
    start = text.index("```python\n") + len("```python\n")
    code = text[start:text.index("\n```", start)]
    assert len(code.splitlines()) == 5
    exec(compile(code, "README.md", "exec"), {})
    assert capsys.readouterr().out.splitlines() == ["violation 130 7961", "reproduces"]


def test_the_engine_thresholds_the_commands_page_states_are_the_engines_constants():
    """docs/commands.md states auto's thresholds in prose; they are the code's constants, not copies."""
    from checkers.campaigns.executors import INLINE_BELOW
    from checkers.engines.base import EXPLORER_MAX_CONFIGURATIONS
    from checkers.engines.kernel import SMALL

    text = " ".join((DOCS / "commands.md").read_text(encoding="utf-8").split())
    stated = {
        f"the kernel from {SMALL:,} configurations": SMALL,
        f"the explorer locally up to {EXPLORER_MAX_CONFIGURATIONS:,} configurations": EXPLORER_MAX_CONFIGURATIONS,
        f"in-process below {INLINE_BELOW:,} configurations": INLINE_BELOW,
    }
    missing = [phrase for phrase in stated if phrase not in text]
    assert missing == [] and len(stated) == 3


def test_the_installation_page_lists_every_extra_of_pyproject():
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    text = (DOCS / "installation.md").read_text(encoding="utf-8")
    rows = re.findall(r"^\| `([a-z][a-z0-9-]*)` \| ", text[text.index("## Extras"):text.index("## Debian")], re.M)
    assert len(extras) >= 5
    assert sorted(rows) == sorted(extras), "docs/installation.md's extras table != pyproject's optional-dependencies"


def test_the_rules_file_example_of_the_formats_page_loads_as_the_papers_table(tmp_path):
    """docs/formats.md's rules file spells out the paper's table: it must load, and equal it but for its name."""
    import dataclasses

    from resolvers.rules import DEFAULT_RULES, load_rules

    text = (DOCS / "formats.md").read_text(encoding="utf-8")
    section = text[text.index("## Rules files"):]
    start = section.index("```toml\n") + len("```toml\n")
    path = tmp_path / "example.toml"
    path.write_text(section[start:section.index("\n```", start)], encoding="utf-8")
    rules = load_rules(path)
    assert rules.name == "my-variant"
    assert dataclasses.replace(rules, name=DEFAULT_RULES.name) == DEFAULT_RULES
