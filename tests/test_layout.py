"""The tree reads as the architecture: import graph without cycles, dependencies pointing one way.

Every module of ``models``, ``resolvers``, ``proofs`` and ``checkers`` is parsed with
:mod:`ast` (nothing is imported), every ``import`` in it — at the top or inside a
function, since a lazy import is still a dependency — becomes an edge of a networkx
``DiGraph`` between modules, and:

* the graph has no cycle (``networkx.find_cycle`` names one if there is);
* packages depend downwards only: ``models`` ← ``resolvers`` ← ``proofs`` ← ``checkers``
  (models imports none of the others, resolvers only models, proofs only models and
  resolvers);
* only ``checkers.cli`` knows argparse and ``sys.exit`` (engines, campaigns and proofs
  return values; commands choose exit codes).
"""

from __future__ import annotations

import ast
import functools
import re
from pathlib import Path

import networkx as nx
import pytest

from .helpers import PACKAGES, ROOT, package_trees

#: What each package may import, of the four.
ALLOWED = {
    "models": {"models"},
    "resolvers": {"models", "resolvers"},
    "proofs": {"models", "resolvers", "proofs"},
    "checkers": {"models", "resolvers", "proofs", "checkers"},
}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


@functools.cache
def modules() -> dict[str, tuple[Path, ast.Module]]:
    """Every module of the four packages by dotted name: its path and its tree."""
    return {_module_name(path): (path, tree) for path, tree in package_trees().items()}


def _imported(name: str, tree: ast.Module, is_package: bool) -> set[str]:
    """The project modules ``name`` imports (a ``from X import Y`` of a submodule counts as X.Y)."""
    found: set[str] = set()
    for node in ast.walk(tree):
        targets: list[str] = []
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_package else name.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            targets = [f"{module}.{alias.name}" if f"{module}.{alias.name}" in modules() else module
                       for alias in node.names]
        for target in targets:
            # `import a.b.c` depends on a.b.c (the deepest project module named)
            while target and target not in modules():
                target = target.rpartition(".")[0]
            if target and target != name:
                found.add(target)
    return found


@functools.cache
def import_graph() -> nx.DiGraph:
    graph = nx.DiGraph()
    for name, (path, tree) in modules().items():
        graph.add_node(name)
        for target in _imported(name, tree, path.name == "__init__.py"):
            graph.add_edge(name, target)
    return graph


def test_the_walk_saw_every_package_and_enough_modules():
    # A walk that finds nothing passes every other test here: count what it saw.
    per_package = {p: sum(1 for m in modules() if m.split(".")[0] == p) for p in PACKAGES}
    assert len(modules()) > 40, per_package
    assert all(k >= 3 for k in per_package.values()), per_package
    assert import_graph().number_of_edges() > 100
    # a few edges we know exist, so that the resolver of imports is not silently broken
    for edge in [("checkers.cli.check_safety", "checkers.api"),
                 ("resolvers.implicit", "resolvers.rules"), ("proofs.bmc", "models.dynamics"),
                 ("checkers.engines.smt", "proofs.bmc")]:
        assert import_graph().has_edge(*edge), edge


def test_no_import_cycle_between_modules():
    try:
        cycle = nx.find_cycle(import_graph())
    except nx.NetworkXNoCycle:
        cycle = []
    assert cycle == [], "import cycle: " + " -> ".join(a for a, _ in cycle) + f" -> {cycle[0][0]}"
    assert nx.is_directed_acyclic_graph(import_graph())


@pytest.mark.parametrize("pair", [("checkers.campaigns.jobs", "checkers.explore.scenarios"),
                                  ("checkers.campaigns.executors", "checkers.campaigns.store")])
def test_the_old_cycles_are_gone(pair):
    # campaign <-> explicit and campaigns <-> store imported each other before the layout change
    a, b = pair
    assert a in import_graph() and b in import_graph()
    assert not (nx.has_path(import_graph(), a, b) and nx.has_path(import_graph(), b, a))


def test_packages_depend_downwards_only():
    wrong = sorted((a, b) for a, b in import_graph().edges if b.split(".")[0] not in ALLOWED[a.split(".")[0]])
    assert wrong == []
    # and checkers does use what it may (so the rule above is not vacuous)
    assert {b.split(".")[0] for a, b in import_graph().edges if a.startswith("checkers.")} == set(PACKAGES)


def _uses_argparse_or_exit(tree: ast.Module) -> list[str]:
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import) and any(a.name == "argparse" for a in node.names):
            found.append(f"line {node.lineno}: import argparse")
        elif isinstance(node, ast.ImportFrom) and node.module == "argparse":
            found.append(f"line {node.lineno}: from argparse import")
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "exit"
              and isinstance(node.func.value, ast.Name) and node.func.value.id == "sys"):
            found.append(f"line {node.lineno}: sys.exit")
    return found


def test_only_the_command_line_modules_know_argparse_and_exit_codes():
    offenders = {name: found for name, (_, tree) in modules().items()
                 if not (name == "checkers.cli" or name.startswith("checkers.cli."))
                 and (found := _uses_argparse_or_exit(tree))}
    assert offenders == {}
    # the detector does see the command-line modules' own uses
    assert _uses_argparse_or_exit(modules()["checkers.cli.common"][1])
    assert any("sys.exit" in f for f in _uses_argparse_or_exit(modules()["checkers.cli.check_safety"][1]))


#: What a command module may import besides the API (issue 32: parse -> one API call -> print):
#: its own package, the vocabulary and bounds both doors share, the toolkit's errors, and the
#: process's own plumbing that every command needs before or around its one call (Ctrl-C
#: handling, the atomic writer of its stdout files, the rule for progress bars on stderr).
CLI_MAY_IMPORT = ("checkers.api", "checkers.cli", "checkers.vocabulary", "checkers.limits", "checkers._version",
                  "checkers.interrupts", "checkers.atomic", "checkers.progress", "models.errors")


def test_no_command_module_imports_past_the_api():
    past = sorted(f"{a} -> {b}" for a, b in import_graph().edges
                  if (a == "checkers.cli" or a.startswith("checkers.cli."))
                  and not any(b == ok or b.startswith(ok + ".") for ok in CLI_MAY_IMPORT))
    assert past == [], "a command module computes instead of calling checkers.api"
    commands = [m for m in modules() if m.startswith("checkers.cli.")
                and any(b == "checkers.api" or b.startswith("checkers.api.") for b in import_graph().successors(m))]
    assert len(commands) >= 14, commands  # the console scripts' modules were seen, and they call the API


def test_every_module_imports():
    # The graph above is read from source; this checks that the names it reads exist
    # (a re-export of something removed fails here, not in a user's suite).
    import importlib

    names = [m for m in modules() if not m.endswith("__main__")]
    for name in names:
        importlib.import_module(name)
    assert len(names) == len(modules()) - 1


# -- the order inside checkers that the README states ---------------------------------------
#: The layout block: a fenced block between these two lines, in README.md or a page of docs/.
LAYOUT_BEGIN = "<!-- layout: the order test_layout.py checks -->"
LAYOUT_END = "<!-- /layout -->"
#: Top-level modules of checkers outside the order: facades over the packages (the package
#: itself, ``python -m checkers``, the moved-name shims, the API), which import from anywhere
#: and which nothing listed imports.
FACADES = {"checkers", "checkers.__main__", "checkers.properties", "checkers.strategies",
           "checkers._launch"}  # the console scripts' launcher: imports a command module by name, lazily
#: Outside the order too, the other way: a leaf every module may import (it imports nothing).
LEAVES = {"checkers._version"}


def layout_block() -> tuple[Path, list[str]]:
    """The marked layout block's lines, and the file it was read from (exactly one must have it)."""
    found = []
    for path in [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]:
        text = path.read_text() if path.is_file() else ""
        if LAYOUT_BEGIN in text:
            body = text.split(LAYOUT_BEGIN, 1)[1].split(LAYOUT_END, 1)[0]
            found.append((path, [line for line in body.splitlines() if not line.startswith("```")]))
    assert len(found) == 1, f"one file must hold the layout block (marked {LAYOUT_BEGIN!r}): {[str(p) for p, _ in found]}"
    return found[0]


def checkers_order(lines: list[str]) -> list[str]:
    """The entries of ``checkers`` in the order listed: its top-level modules named on the
    ``checkers/`` line, then each sub-package line (``  traces/``, ``    engines/``, nested
    by indentation; a path such as ``engines/`` is relative to the enclosing level)."""
    order: list[str] = []
    stack: list[tuple[int, str]] = []  # (indent, dotted package)
    inside = False
    for line in lines:
        words = line.split()
        if not words:
            continue
        indent = len(line) - len(line.lstrip())
        head = words[0]
        if indent == 0:
            inside = head == "checkers/"
            if inside:
                stack = [(0, "checkers")]
                order += [f"checkers.{m}" for m in re.findall(r"\b(\w+)\.py\b", line)]
            continue
        if inside and len(stack) == 1 and order and not head.endswith("/"):
            order += [f"checkers.{m}" for m in re.findall(r"\b(\w+)\.py\b", line)]  # the checkers/ line, wrapped
            continue
        if not inside or not head.endswith("/"):
            continue  # a wrapped description
        while stack and stack[-1][0] >= indent:
            stack.pop()
        package = stack[-1][1] + "." + head.strip("/").replace("/", ".")
        stack.append((indent, package))
        order.append(package)
    return order


def _entry(module: str, order: list[str]) -> str | None:
    """The layer ``module`` belongs to: a top-level module of ``checkers`` is its own layer, and a
    direct subfolder of ``checkers`` is one layer with everything under it (issue 32: the engines
    may not hide in ``explore/`` and import upwards from there)."""
    parts = module.split(".")
    layer = ".".join(parts[:2])
    return layer if parts[0] == "checkers" and len(parts) >= 2 and layer in order else None


def test_the_layout_parser_reads_a_tree():
    lines = ["checkers/    results.py, progress.py (a rule)", "             atomic.py", "  traces/      format",
             "  explore/     explorer", "    kernel/    compiled", "               wrapped text, not/ an entry",
             "  engines/  base.py", "  cli/         commands", "tests/       the suite"]
    assert checkers_order(lines) == ["checkers.results", "checkers.progress", "checkers.atomic", "checkers.traces", "checkers.explore",
                                     "checkers.explore.kernel", "checkers.engines", "checkers.cli"]
    order = checkers_order(lines)
    assert _entry("checkers.explore.engines.smt", order) == "checkers.explore"  # one layer per direct subfolder
    assert _entry("checkers.explore.kernel.nominal", order) == "checkers.explore"
    assert _entry("checkers.explore.chunks", order) == "checkers.explore" and _entry("checkers.api", order) is None


LAYOUT_FILE, LAYOUT_LINES = layout_block()
ORDER = checkers_order(LAYOUT_LINES)


def test_the_layout_block_lists_every_package_of_checkers_once():
    packages = {name for name, (path, _) in modules().items() if path.name == "__init__.py" and name.startswith("checkers.")}
    listed = [e for e in ORDER if e in packages]
    assert len(listed) == len(set(listed)) and set(listed) == packages, (
        f"{LAYOUT_FILE.name}: list every package of checkers in the layout block; missing "
        f"{sorted(packages - set(listed))}, unknown {sorted(set(ORDER) - set(modules()))}")
    assert set(ORDER) <= set(modules()), sorted(set(ORDER) - set(modules()))
    # every top-level module is listed or a facade
    top = {name for name in modules() if name.startswith("checkers.") and name.count(".") == 1 and name not in packages}
    assert top - FACADES - LEAVES <= set(ORDER), sorted(top - FACADES - LEAVES - set(ORDER))
    assert len(ORDER) >= 12


def test_checkers_depends_down_the_order_the_layout_block_states():
    upward = []
    checked = 0
    for a, b in import_graph().edges:
        if not (a.startswith("checkers") and b.startswith("checkers")):
            continue
        ea, eb = _entry(a, ORDER), _entry(b, ORDER)
        if ea is None:
            assert a in FACADES | LEAVES, a
            continue
        if b in LEAVES:
            continue
        checked += 1
        if eb is None or ORDER.index(eb) > ORDER.index(ea):
            upward.append(f"{a} -> {b}")
    assert upward == [], f"imports against the order in {LAYOUT_FILE.name}'s layout block"
    assert checked > 100  # the edges inside checkers were seen
