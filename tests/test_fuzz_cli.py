"""Fuzz every command with odd argument vectors and malformed input files (hypothesis).

The exit-status contract (docs/errors.md), for any argument vector:

* the status is one of 0, 1, 2, 3 (130 only on an interrupt, which the fuzz never sends);
* a value that must be refused is refused within :data:`BUDGET` seconds;
* no ``Traceback`` on stderr, whatever the status;
* on 2, exactly one line on stderr, and the sandbox directory is exactly as before: no
  file changed, none created or removed.

The commands are read from ``pyproject.toml`` ``[project.scripts]``: one merged later is
fuzzed with :data:`GENERIC` until it gets its own entry in :data:`SPECS` (add one: a cheap
valid ``base`` and its options' odd values); one whose module is not importable on this
branch is skipped.  Commands run in-process (``main(argv)``, stdout and stderr captured),
each example timed (no alarm: no signal is ever sent to the test process, see
:func:`run_in_process`); the subprocess cases (pipes, signals) are in ``tests/test_hardening.py``.

Input files are drawn too: lattice JSON, rules (TOML or JSON) and traces (the committed
ones with one field set to a value of the wrong type or range, or deleted), binary junk,
empty files, deep nesting.  Derandomized and bounded (``max_examples`` per command).
"""

from __future__ import annotations

import contextlib
import copy
import hashlib
import importlib
import io
import json
import os
import sqlite3
import tempfile
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parent.parent
SCRIPTS: dict[str, str] = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
TRACES = ROOT / "docs" / "traces"
LOS_TRACE = json.loads((TRACES / "loss_of_separation-n4-00007961.json").read_text())
LIVELOCK_TRACE = json.loads((TRACES / "livelock-all-give-way-n3-00000533.json").read_text())

#: Seconds one example may take before it counts as slow (a run that should have been
#: refused at once and was not is a failure; see ``must_refuse``).
BUDGET = 8.0

# -- odd values -----------------------------------------------------------------------
BAD_NUMBERS = ["0", "-1", "x", "nan", "inf", "-inf", "1e9", "99999999999999999999", "", " ", "1.5", "0x10"]
#: Output targets: ``{name}`` is a file of the sandbox (see :class:`Sandbox`).
OUT_PATHS = ["{keep}", "{new}", "{dir}", "{dir}/", "/proc/aam-fuzz", "/nonexistent/x", "/dev/null", "{lattice}",
             "{rules}", "{trace}", "{foreign}", "", "{keep}/x"]
BAD_JSON_VALUES = ["high", None, -1, 10**30, 1.5, float("nan"), True, [], {}, [1], {"a": 1}, "", 0, [[0, 0]], 7, 400]


@dataclass(frozen=True)
class Spec:
    """How to fuzz one command: a cheap valid ``base`` argv, and per option its odd values
    (``None``: a flag).  ``positional``: values of a positional argument, always given."""

    base: tuple[str, ...] = ()
    options: dict[str, list[str] | None] = field(default_factory=dict)
    positional: tuple[str, ...] = ()
    max_examples: int = 40
    #: Every example carries at least one value from ``refused``: it must exit 2 at once.
    must_refuse: dict[str, list[str]] | None = None


LATTICES = ["para:2x2", "hex:1", "hex:0", "hex:-1", "para:0x0", "para:2", "hex:x", "{lattice}", "/dev/null", "{dir}",
            "{trace}", "", "hex:99999999999999999999"]
RULES = ["{rules}", "/dev/null", "{dir}", "{trace}", "/nonexistent/r.toml", "{keep}"]
STORES = ["{new_store}", "{foreign}", "{keep}", "{dir}", "/dev/null", "/proc/aam.sqlite", "{lattice}"]
SCHEDULERS = ["garbage", "tcp://", "http://127.0.0.1:1", "tcp://127.0.0.1:x", "tcp://127.0.0.1:99999", "tcp://:1",
              "inproc://x", ""]

SPECS: dict[str, Spec] = {
    "check-safety": Spec(
        base=("--lattice", "para:2x2", "--min-len", "1", "--n", "2", "--no-progress"),
        options={
            "--n": ["1", "2", "3", *BAD_NUMBERS],
            "--lattice": LATTICES,
            "--resolver": ["implicit", "collaborative", "collaborative-greedy", "nope", ""],
            "--rules": RULES,
            "--fuel": ["1", "3", *BAD_NUMBERS],
            "--min-len": ["1", "2", "9", *BAD_NUMBERS],
            "--engine": ["explicit", "simulate", "auto", "smt", "nope", ""],
            "--depth": ["1", "2", *BAD_NUMBERS],
            "--smt-search": ["configurations", "symbolic", "x"],
            "--json": None,
            "--results": OUT_PATHS,
            "--traces": ["{new_dir}", "{dir}", "{keep}", "/proc/aam-traces", "/nonexistent/t", ""],
            "--max-traces": ["0", "1", *BAD_NUMBERS],
            "--sample": ["1", "3", *BAD_NUMBERS],
            "--seed": ["0", "-5", "x", "nan"],
            "--workers": ["1", "2", *BAD_NUMBERS],
            "--scheduler": SCHEDULERS,
            "--store": STORES,
            "--all-priorities": None,
            "--oracle": None,
            "--solver": ["cbc", "x"],
            "--time-limit": ["5", *BAD_NUMBERS],
            "--progress": None,
        },
        max_examples=50,
    ),
    "check-trace": Spec(
        options={"--quiet": None, "-q": None},
        positional=("{trace}", "{lattice}", "{dir}", "/dev/null", "/nonexistent", "{keep}"),
        max_examples=50,
    ),
    "show-trace": Spec(
        options={
            "-o": ["{new}.svg", "{dir}/pic.svg", "{keep}", "/proc/x.png", "/nonexistent/x.png", "{dir}", "x.jpg", ""],
            "--animate": ["{new}.html", "/proc/x.gif", "/nonexistent/x.html", "{dir}", "x.mp4", ""],
        },
        positional=("{trace}", "{lattice}", "{dir}", "/dev/null", "/nonexistent"),
        max_examples=30,
    ),
    "prove-pairwise": Spec(
        base=("--timeout", "0.05"),
        options={
            "--lattice": LATTICES,
            "--unbounded": None,
            "--rules": RULES,
            "--timeout": BAD_NUMBERS,
            "--fuel": ["3", *BAD_NUMBERS],
            "--json": None,
            "--trace-out": OUT_PATHS,
        },
        max_examples=25,
    ),
    "compare-resolvers": Spec(
        base=("--n", "2", "--lattice", "para:2x2", "--min-len", "1", "--no-progress", "--no-oracle", "--mip-sample",
              "0", "--no-variants", "--no-fuel-curve"),
        options={"-o": ["{new_dir}", "{dir}"], "--slow-sample": ["2"], "--seed": ["0"]},
        must_refuse={
            "--n": BAD_NUMBERS, "--lattice": ["hex:0", "para:0x0", "hex:x", "{trace}", "/dev/null", "{dir}"],
            "--fuel": BAD_NUMBERS, "--min-len": ["9", *BAD_NUMBERS], "-o": ["{keep}", "/proc/aam-report", ""],
            "--store": ["{foreign}", "{keep}", "{dir}", "/dev/null"], "--scheduler": SCHEDULERS,
            "--workers": ["0", "-1", "x", "100000"], "--mip-sample": ["-1", "x"],
        },
        max_examples=20,
    ),
}

# The Z3 commands share their options: a 2-aircraft proof on a 4-vertex lattice, a short limit.
_PROOF = dict(
    base=("--n", "2", "--lattice", "para:2x2", "--min-len", "1", "--timeout", "0.5"),
    options={
        "--n": ["3", *BAD_NUMBERS], "--lattice": LATTICES, "--unbounded": None, "--rules": RULES,
        "--timeout": BAD_NUMBERS, "--smt2": ["{new_dir}", "{keep}", "/proc/aam-smt2", "/nonexistent/d", ""],
        "--json": None, "--min-len": ["9", *BAD_NUMBERS], "--fuel": ["3", *BAD_NUMBERS],
    },
    max_examples=10,
)
SPECS.update({
    "prove-step": Spec(**{**_PROOF, "options": {**_PROOF["options"], "--trace-out": OUT_PATHS,
                                                "--history": ["1", *BAD_NUMBERS], "--horizon": ["2", *BAD_NUMBERS],
                                                "--max-counterexamples": ["1", *BAD_NUMBERS], "--no-classify": None}}),
    "prove-safety": Spec(**{**_PROOF, "options": {**_PROOF["options"], "--trace-out": OUT_PATHS,
                                                  "--search-depth": ["1", *BAD_NUMBERS],
                                                  "--max-depth": ["1", *BAD_NUMBERS],
                                                  "--max-ctis": ["1", *BAD_NUMBERS]}}),
    "prove-live": Spec(**{**_PROOF, "base": (*_PROOF["base"], "--max-bound", "2"),
                          "options": {**_PROOF["options"], "--max-bound": ["1", *BAD_NUMBERS]}}),
    "export-model": Spec(
        base=("--format", "promela", "--n", "2", "--lattice", "para:2x2", "--min-len", "1"),
        options={"--format": ["x", ""], "--n": ["1", *BAD_NUMBERS], "--lattice": LATTICES, "--rules": RULES,
                 "--fuel": ["3", *BAD_NUMBERS], "--min-len": ["9", *BAD_NUMBERS], "--index": ["0", *BAD_NUMBERS],
                 "-o": OUT_PATHS},
        max_examples=15,
    ),
    "check-probability": Spec(
        base=("--n", "2", "--lattice", "para:2x2", "--min-len", "1", "--fuel", "3", "--p-delay", "0.1"),
        options={"--n": ["1", *BAD_NUMBERS], "--lattice": LATTICES, "--rules": RULES, "--fuel": ["3", *BAD_NUMBERS],
                 "--min-len": ["9", *BAD_NUMBERS], "--p-delay": ["1/3", "0,1", *BAD_NUMBERS, "1/0", "0.1,", ","],
                 "--engine": ["simulate", "storm", "x", ""], "--exact": None, "--max-p": ["0.5", *BAD_NUMBERS],
                 "--runs": ["5", *BAD_NUMBERS], "--confidence": ["0.9", *BAD_NUMBERS], "--results": OUT_PATHS,
                 "--sample": ["1", *BAD_NUMBERS], "--seed": ["1", "x"], "--workers": ["2", *BAD_NUMBERS],
                 "--scheduler": SCHEDULERS, "--json": None},
        max_examples=25,
    ),
})
# Issue 33: the newer commands and options, with huge integers, huge exponents and outputs
# that are inputs ({trace}, {rules}, {lattice} among OUT_PATHS).
HUGE = ["10" * 16, "9" * 5000, "1e999", "32768"]
HUGE_P = ["1e-4400", "1e-99999999", "0." + "0" * 1001 + "1", "1/" + "3" * 1001, "1e-1000"]
SPECS["check-safety"].options.update({
    "--delays": ["1", "2", "41", *BAD_NUMBERS, *HUGE], "--noncompliant": ["any", "0", "1", "5", "x", *HUGE],
    "--margins": None, "--min-distance": ["0.5", "1", "0", "1.5", "nan", "1e-5000", "x", *HUGE],
    "--fuel": ["1", "3", *BAD_NUMBERS, *HUGE],
})
SPECS["check-probability"].options.update({
    "--engine": ["exact", "simulate", "storm", "x", ""], "--p-delay": ["1/3", "0,1", *BAD_NUMBERS, "1/0", "0.1,", ",",
                                                                        *HUGE_P],
    "--fuel": ["3", *BAD_NUMBERS, *HUGE], "--runs": ["5", *BAD_NUMBERS, *HUGE], "--max-p": ["0.5", *HUGE_P],
    "--workers": ["2", *BAD_NUMBERS, *HUGE],
})
SPECS["export-model"].options.update({
    "--format": ["promela", "prism", "x", ""], "--p-delay": ["0.1", "1/20", *HUGE_P, "2", "x"],
    "--fuel": ["3", *BAD_NUMBERS, *HUGE], "--index": ["0", *BAD_NUMBERS, *HUGE], "--resolver": ["implicit", "x"],
})
SPECS.update({
    "export-scenario": Spec(
        options={"--n": ["2", *BAD_NUMBERS, *HUGE], "--index": ["0", "3", *BAD_NUMBERS, *HUGE],
                 "--lattice": LATTICES, "--rules": RULES, "--fuel": ["3", *BAD_NUMBERS, *HUGE],
                 "--min-len": ["1", *BAD_NUMBERS], "--spacing": ["500", *BAD_NUMBERS], "--pz": ["100", *BAD_NUMBERS],
                 "--step-seconds": ["30", *BAD_NUMBERS], "--format": ["bluesky", "x"], "-o": OUT_PATHS},
        positional=("{trace}", "{lattice}", "{rules}", "{dir}", "/dev/null", "/nonexistent", ""),
        max_examples=30,
    ),
    "replay-bluesky": Spec(
        options={"--n": ["2", *BAD_NUMBERS, *HUGE], "--index": ["0", *BAD_NUMBERS, *HUGE], "--lattice": LATTICES,
                 "--rules": RULES, "--fuel": ["3", *HUGE], "--dt": BAD_NUMBERS, "--spacing": BAD_NUMBERS,
                 "--pz": BAD_NUMBERS, "--json": None},
        # refused before BlueSky is imported: one of these on every example (a run would fly it)
        must_refuse={"--dt": ["0", "-1", "nan", "inf", "x"], "--spacing": ["0", "-1", "nan", "x"],
                     "--fuel": [*HUGE[:2], "0"], "--n": ["9" * 5000, "x"]},
        positional=("{trace}", "{lattice}", "{dir}", "/dev/null"),
        max_examples=15,
    ),
    "prove-margin": Spec(options={"--json": None, "--z3": None, "--bogus": None, "--json=1": None},
                         must_refuse={"--bogus": ["1"], "--z3": ["x"]}, max_examples=8),
})
SPECS = {name: spec for name, spec in SPECS.items() if name in SCRIPTS}  # a branch without a command skips it

#: A command without a spec yet: any of these tokens, in any order.
GENERIC = Spec(
    options={
        "--n": ["2", *BAD_NUMBERS[:4]], "--lattice": ["para:2x2", "hex:0", "{lattice}"], "--rules": RULES[:3],
        "--fuel": ["3", "-1"], "--depth": ["1", "-1"], "--timeout": ["0.05", "nan", "-1"], "--json": None,
        "-o": OUT_PATHS[:6], "--trace": ["{trace}"], "--bogus": None,
    },
    positional=("", "{trace}", "{rules}", "{lattice}", "{dir}", "/dev/null"),
    max_examples=15,
)


# -- input files ------------------------------------------------------------------------
def _paths(doc, prefix=()):
    """Every key path of a JSON document (the first two items of each list)."""
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield prefix + (k,)
            yield from _paths(v, prefix + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc[:2]):
            yield prefix + (i,)
            yield from _paths(v, prefix + (i,))


_DELETE = object()


def _mutated(doc: dict, path: tuple, value) -> dict:
    out = copy.deepcopy(doc)
    node = out
    for k in path[:-1]:
        node = node[k]
    if value is _DELETE:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return out


def _shuffled_paths(doc) -> list[tuple]:
    """Every key path, in a fixed shuffled order: hypothesis leans to the first items of a
    list, and the first paths in document order all sit in the same corner."""
    import random

    paths = sorted(_paths(doc), key=repr)
    random.Random(11).shuffle(paths)
    return paths


def _json_text(doc) -> str:
    return json.dumps(doc)  # NaN and Infinity come out as the tokens json.loads accepts


BINARY = [b"", b"\x00\x01\xff\xfe", b"\xff" * 64, b"SQLite format 3\x00" + b"\x00" * 84, b"[" * 50_000, b"{" * 50_000]


@st.composite
def trace_file(draw) -> bytes:
    # Hypothesis leans to the first value of a list: the interesting ones come first.
    kind = draw(st.sampled_from(["mutated", "mutated", "mutated", "valid", "junk", "other"]))
    base = draw(st.sampled_from([LOS_TRACE, LIVELOCK_TRACE]))
    if kind == "valid":
        return _json_text(base).encode()
    if kind == "mutated":
        path = draw(st.sampled_from(_shuffled_paths(base)))
        value = draw(st.sampled_from([*BAD_JSON_VALUES, _DELETE]))
        return _json_text(_mutated(base, path, value)).encode()
    if kind == "junk":
        return draw(st.sampled_from(BINARY))
    return draw(st.sampled_from([b"{}", b"[]", b"null", b'{"format": "aam-trace/1"}', b"1e999", b'"aam-trace/1"']))


DEFAULT_RULES_DOC = {
    "name": "fuzz",
    "angles": {"60": "give_way", "120": "give_way", "180": "head_on", "240": "stand_on", "300": "stand_on"},
    "head_on": {"give_way_headings": [180, 240, 300], "reference": "nominal"},
    "manoeuvre": {"give_way_turn": -60, "rechoice": [-120, 60, 120], "fallback": [-120, 60, 120, 180, 0]},
}


@st.composite
def rules_file(draw) -> tuple[str, bytes]:
    """``(suffix, content)``: a rules table as JSON or TOML, valid, mutated or junk."""
    kind = draw(st.sampled_from(["mutated", "mutated", "valid", "junk", "toml"]))
    if kind == "junk":
        return draw(st.sampled_from([".json", ".toml"])), draw(st.sampled_from(BINARY))
    if kind == "toml":
        return ".toml", draw(st.sampled_from([
            b"name = 'x'\n[angles]\n60 = 'give_way'\n", b"name = \n", b"[[[", b"a = [" * 500,
            b"[manoeuvre]\ngive_way_turn = 'left'\n", b"[head_on]\nreference = 7\n", b"name = 1e999\n",
        ]))
    doc = DEFAULT_RULES_DOC
    if kind == "mutated":
        path = draw(st.sampled_from(_shuffled_paths(doc)))
        doc = _mutated(doc, path, draw(st.sampled_from([*BAD_JSON_VALUES, _DELETE])))
    return ".json", _json_text(doc).encode()


@st.composite
def lattice_file(draw) -> bytes:
    vertices = [[0, 0], [1, 0], [0, 1], [1, 1]]
    doc = draw(st.sampled_from([
        vertices, {"vertices": vertices}, [], {"vertices": []}, [[0, 0], [5, 5]], [[0, 0], [0, 0]],
        [[0, "x"]], [[0, 0.5]], [[True, False]], {"vertices": vertices, "colour": 1}, {"vertices": "x"}, [[0]],
        [[0, 0, 0]], [[10**30, 0]], None, 7, "hex:2", [[float("nan"), 0]],
    ]))
    if draw(st.booleans()) and draw(st.booleans()):
        return draw(st.sampled_from(BINARY))
    return _json_text(doc).encode()


# -- the sandbox ------------------------------------------------------------------------
class Sandbox:
    """A directory with the files an argv may name; :meth:`snapshot` fingerprints it all."""

    def __init__(self, root: Path, *, trace: bytes, rules: tuple[str, bytes], lattice: bytes) -> None:
        self.root = root
        (root / "dir").mkdir()
        (root / "dir" / "inside.txt").write_text("inside\n")
        (root / "keep.txt").write_text("keep me\n")
        (root / "trace.json").write_bytes(trace)
        (root / f"rules{rules[0]}").write_bytes(rules[1])
        (root / "lattice.json").write_bytes(lattice)
        db = sqlite3.connect(root / "foreign.sqlite")
        db.execute("CREATE TABLE users (name TEXT)")
        db.execute("INSERT INTO users VALUES ('ann')")
        db.commit()
        db.close()
        self.names = {
            "keep": root / "keep.txt", "new": root / "new-output", "dir": root / "dir", "trace": root / "trace.json",
            "rules": root / f"rules{rules[0]}", "lattice": root / "lattice.json", "foreign": root / "foreign.sqlite",
            "new_store": root / "new.sqlite", "new_dir": root / "new-dir",
        }

    def resolve(self, token: str) -> str:
        return token.format(**{k: str(v) for k, v in self.names.items()})

    def snapshot(self) -> dict[str, tuple]:
        out = {}
        for dirpath, dirnames, filenames in os.walk(self.root):
            for d in dirnames:
                out[os.path.relpath(os.path.join(dirpath, d), self.root)] = ("dir",)
            for f in filenames:
                p = os.path.join(dirpath, f)
                data = Path(p).read_bytes()
                out[os.path.relpath(p, self.root)] = (len(data), hashlib.sha1(data).hexdigest())
        return out


# -- running a command in-process -------------------------------------------------------
# No signal is sent to this process to cut an example short (issue 27): a SIGALRM that
# landed inside numba's first compile, in an llvmlite C callback, left the kernel broken
# for the rest of the session.  The compiled kernels are built first (:func:`_compiled_first`),
# then each example is timed as it runs: one that takes more than BUDGET counts as slow.
@pytest.fixture(scope="module", autouse=True)
def _compiled_first():
    """Every numba kernel a fuzzed command may call, compiled (or loaded) before any timing."""
    from checkers.explore.kernel import ensure_compiled
    from checkers.explore.kernel.disturbance import ensure_disturbance_compiled
    from checkers.probability.chain import ensure_probability_compiled

    ensure_compiled(announce=False)
    ensure_disturbance_compiled(announce=False)
    ensure_probability_compiled(announce=False)


@dataclass
class Outcome:
    status: int | None
    out: str
    err: str
    seconds: float

    @property
    def slow(self) -> bool:
        return self.seconds > BUDGET


def run_in_process(main: Callable[[list[str]], int], argv: list[str]) -> Outcome:
    out, err = io.StringIO(), io.StringIO()
    started = time.perf_counter()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(argv)
    return Outcome(status, out.getvalue(), err.getvalue(), time.perf_counter() - started)


def _load(command: str):
    module, _, func = SCRIPTS[command].partition(":")
    try:
        return getattr(importlib.import_module(module), func)
    except (ImportError, AttributeError):
        return None


@st.composite
def argv_for(draw, spec: Spec) -> list[str]:
    """Template tokens (``{keep}`` …) for ``spec``: base, some options, maybe a positional."""
    names = sorted(spec.options)
    chosen = draw(st.lists(st.sampled_from(names), max_size=5, unique=True)) if names else []
    tokens: list[str] = list(spec.base)
    for name in chosen:
        values = spec.options[name]
        tokens.append(name)
        if values is not None:
            value = draw(st.sampled_from(values))
            if draw(st.integers(0, 9)) == 0 and name.startswith("--"):
                tokens[-1] = f"{name}={value}"
            else:
                tokens.append(value)
    if spec.must_refuse:
        name = draw(st.sampled_from(sorted(spec.must_refuse)))
        tokens += [name, draw(st.sampled_from(spec.must_refuse[name]))]
    if spec.positional:
        tokens.append(draw(st.sampled_from(spec.positional)))
    return tokens


def _check(command: str, main, spec: Spec, tokens: list[str], files: dict, seen: dict) -> None:
    with tempfile.TemporaryDirectory(prefix="aam-fuzz-") as tmp:
        box = Sandbox(Path(tmp), **files)
        argv = [box.resolve(t) for t in tokens]
        before = box.snapshot()
        outcome = run_in_process(main, argv)
        after = box.snapshot()
    seen["examples"] += 1
    where = f"{command} {argv!r}\nstderr: {outcome.err[-2000:]}"
    if outcome.slow:
        seen["slow"] += 1
        assert not spec.must_refuse, f"not refused within {BUDGET} s ({outcome.seconds:.1f} s): {where}"
    if os.environ.get("AAM_FUZZ_TIMES"):  # where the fuzz's time goes: one line per example
        with open(os.environ["AAM_FUZZ_TIMES"], "a") as log:
            log.write(f"{outcome.seconds:.2f}\t{outcome.status}\t{command} {' '.join(tokens)}\n")
    seen[outcome.status] = seen.get(outcome.status, 0) + 1
    assert outcome.status in (0, 1, 2, 3), f"exit {outcome.status}: {where}"
    assert "Traceback" not in outcome.err, where
    if outcome.status == 2:
        lines = [line for line in outcome.err.splitlines() if line.strip()]
        assert len(lines) == 1, f"{len(lines)} stderr lines on exit 2: {where}"
        changed = sorted(k for k in before.keys() | after.keys() if before.get(k) != after.get(k))
        assert not changed, f"exit 2 but {changed} changed on disk: {where}"
    if spec.must_refuse:
        assert outcome.status == 2, f"a refused value ran on (exit {outcome.status}): {where}"


FILES = st.fixed_dictionaries({"trace": trace_file(), "rules": rules_file(), "lattice": lattice_file()})


@pytest.mark.parametrize("command", sorted(SCRIPTS))
def test_every_command_keeps_the_exit_status_contract(command):
    main = _load(command)
    if main is None:
        pytest.skip(f"{command}: {SCRIPTS[command]} is not importable on this branch")
    spec = SPECS.get(command, GENERIC)
    seen: dict = {"examples": 0, "slow": 0}

    @settings(max_examples=spec.max_examples, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    @given(tokens=argv_for(spec), files=FILES)
    def fuzz(tokens, files):
        _check(command, main, spec, tokens, files, seen)

    fuzz()
    # The loop ran, and not only into the alarm: most examples finished with a status.
    assert seen["examples"] >= spec.max_examples // 2, seen
    assert seen["slow"] <= seen["examples"] // 4, seen
    assert sum(v for k, v in seen.items() if isinstance(k, int)) >= seen["examples"] // 2, seen


#: Malformed input files, one command line each: only the file's content is drawn.
FILE_CASES = [
    ("check-trace", ("{trace}",), 60),
    ("show-trace", ("{trace}",), 40),
    ("show-trace", ("{trace}", "-o", "{new}.svg"), 10),
    ("check-safety", ("--lattice", "{lattice}", "--min-len", "1", "--n", "2", "--no-progress"), 30),
    ("check-safety", ("--lattice", "para:2x2", "--min-len", "1", "--n", "2", "--rules", "{rules}", "--no-progress"), 35),
    ("check-safety", ("--lattice", "para:2x2", "--min-len", "1", "--n", "2", "--engine", "smt", "--depth", "1",
                      "--rules", "{rules}", "--no-progress"), 15),
    ("prove-pairwise", ("--timeout", "0.05", "--rules", "{rules}"), 25),
    ("prove-pairwise", ("--timeout", "0.05", "--lattice", "{lattice}"), 15),
    # issue 33: the newer readers of traces, rules and lattices
    ("export-scenario", ("{trace}",), 25),
    ("export-scenario", ("{trace}", "-o", "{new}.scn"), 10),
    ("export-scenario", ("--n", "2", "--index", "0", "--rules", "{rules}", "-o", "{new}.scn"), 10),
    ("check-probability", ("--n", "2", "--lattice", "para:2x2", "--min-len", "1", "--fuel", "3", "--p-delay", "0.1",
                           "--rules", "{rules}"), 15),
    ("check-probability", ("--n", "2", "--lattice", "{lattice}", "--min-len", "1", "--fuel", "3", "--p-delay", "0.1"),
     10),
    ("check-safety", ("--lattice", "para:2x2", "--min-len", "1", "--n", "2", "--delays", "1", "--rules", "{rules}",
                      "--no-progress"), 15),
]


@pytest.mark.parametrize("command, tokens, examples", FILE_CASES, ids=lambda v: v if isinstance(v, str) else None)
def test_malformed_input_files_keep_the_contract(command, tokens, examples):
    main = _load(command)
    if main is None:
        pytest.skip(f"{command}: {SCRIPTS[command]} is not importable on this branch")
    spec = Spec(base=tokens, max_examples=examples)
    seen: dict = {"examples": 0, "slow": 0}

    @settings(max_examples=examples, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    @given(files=FILES)
    def fuzz(files):
        _check(command, main, spec, list(tokens), files, seen)

    fuzz()
    assert seen["examples"] >= examples // 2 and seen["slow"] <= seen["examples"] // 4, seen
    # Both sides were reached: some files refused (2), some accepted.
    assert seen.get(2, 0) > 0 and seen["examples"] - seen.get(2, 0) - seen["slow"] > 0, seen


def test_the_fuzz_covers_every_command_with_a_spec_or_the_generic_one():
    """A command added to pyproject is fuzzed (generically) without touching this file."""
    assert {"check-safety", "check-trace", "show-trace", "prove-pairwise", "compare-resolvers"} <= set(SCRIPTS)
    assert set(SPECS) <= set(SCRIPTS)
