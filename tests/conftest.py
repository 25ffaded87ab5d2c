"""Test-suite options.

Tests marked ``slow`` (long exhaustive runs, second-solver re-checks, whole-space SPIN
checks) are skipped unless asked for, so that the README's test command stays within
minutes on 2 cores: ``python3 -m pytest --run-slow`` (or ``AAM_RUN_SLOW=1``) runs them too,
and ``.ci/run`` runs them after the default suite.
"""

from __future__ import annotations

import os

import pytest


def pytest_configure(config: pytest.Config) -> None:
    # Started as a background job of a non-interactive shell (`cmd &`), the suite inherits
    # SIGINT ignored — and so would every command it starts, which the Ctrl-C tests need to
    # interrupt.  The commands rightly leave an ignored SIGINT ignored (nohup), so the suite
    # puts Python's own handling back for itself and its children.
    import signal

    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


def _children_import_this_checkout() -> None:
    # Every process the suite starts (console scripts included) imports the checkout under
    # test, as the suite itself does.  After a plain `pip install '.[test]'` the console
    # scripts otherwise import site-packages' copy, whose numba cache is empty: one test then
    # compiled every kernel again (about 60 s of CPU in the first run on a new machine,
    # inside that test's time limit), and the scripts ran the installed code, not this tree.
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    paths = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    if root not in paths:
        os.environ["PYTHONPATH"] = os.pathsep.join([root, *paths])


_children_import_this_checkout()


def _no_hypothesis_deadline() -> None:
    # Hypothesis fails an example that takes over 200 ms by default: a test would then depend
    # on the machine's load (two xdist workers, a first call that loads a compiled kernel), not
    # on what the spec guarantees.  Tests that set their own settings keep them.
    try:
        from hypothesis import settings
    except ImportError:  # the kit's extra is not installed: nothing to configure
        return
    settings.register_profile("aam-verify", deadline=None)
    settings.load_profile("aam-verify")


_no_hypothesis_deadline()


#: The kernels.  The probability kernel shares only the (inlined) decision with the others,
#: so it compiles beside the native kernel from the start; the disturbance kernel calls
#: ``ensure_compiled`` before its own, and the mixed-fleet warm-up runs fly the native
#: kernel, so those two start once it is cached.
KERNELS = {
    "native": ("checkers.explore.kernel", "ensure_compiled"),
    "disturbance": ("checkers.explore.kernel.disturbance", "ensure_disturbance_compiled"),
    "probability": ("checkers.probability.chain", "ensure_probability_compiled"),
}


#: Commands whose first run compiles more than the kernels' warm-ups do (other signatures of
#: ``fly_rows``: mixed equipage, a lost round; the parametric probability functions and the
#: collaborative round's chain), run
#: once in the compile children: left to the tests, each of them compiled in whichever test
#: came first (18 s of a 0.2 s test), in every worker that got there before the cache had it.
WARM_RUNS = {
    "mixed": [
        ("checkers.cli.check_safety", ["--n", "2", "--equipped", "mixed"]),
        ("checkers.cli.check_safety", ["--n", "2", "--resolver", "collaborative", "--lost-messages", "1"]),
    ],
    "probability": [
        ("checkers.cli.check_probability", ["--n", "2", "--sample", "2", "--seed", "1", "--parametric"]),
        ("checkers.cli.check_probability", ["--n", "2", "--sample", "2", "--seed", "1", "--resolver", "collaborative"]),
    ],
}


def lock_numba_cache_writes() -> None:
    """Make numba's cache writes safe between the suite's processes (xdist workers, compile children).

    numba writes each file atomically, but a new entry is a read-modify-write of the
    function's index: two processes caching two signatures of one function at once both
    read the same index, both name their code ``…1.nbc``, and the last index written may
    name the other process's code, which a later load would then run for the wrong
    types.  Here the read, the data and the index (data first, so an index never names
    code not yet written) happen under one lock file per cache directory.  Reads need no
    lock.  Applied in every process of the suite that compiles; a numba without these
    internals keeps its own ``save``.
    """
    try:
        import fcntl
        import itertools

        from numba.core import caching
    except ImportError:
        return
    cls = caching.IndexDataCacheFile
    needed = ("_load_index", "_save_index", "_save_data", "_data_name", "_cache_path")
    if getattr(cls, "_aam_locked", False) or not all(hasattr(cls, a) for a in needed[:4]):
        return

    def save(self, key, data):
        os.makedirs(self._cache_path, exist_ok=True)
        with open(os.path.join(self._cache_path, "aam-tests.lock"), "a") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            overloads = self._load_index()
            name = overloads.get(key)
            if name is None:
                taken = set(overloads.values())
                name = next(n for n in map(self._data_name, itertools.count(1)) if n not in taken)
            self._save_data(name, data)
            overloads[key] = name
            self._save_index(overloads)

    cls.save = save
    cls._aam_locked = True


def compile_kernel(name: str, *, warm_runs: bool = False) -> None:
    """Compile (or load) one of :data:`KERNELS` in this process, announcing a compile; with
    ``warm_runs``, then run the commands of :data:`WARM_RUNS` (``name`` may name only those),
    their output dropped."""
    import contextlib
    import importlib
    import io
    import sys

    lock_numba_cache_writes()
    if name in KERNELS:
        module, function = KERNELS[name]
        getattr(importlib.import_module(module), function)(announce=True)
    for module, argv in WARM_RUNS.get(name, []) if warm_runs else []:
        try:  # only a head start: a command that fails here fails in its own tests
            with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
                importlib.import_module(module).main([*argv, "--no-progress"])
        except (Exception, SystemExit) as exc:
            print(f"conftest: warm-up run {module} {' '.join(argv)} failed: {exc!r}", file=sys.stderr)


def _compile_child(name: str, root: str):
    """Start compiling ``name`` (with its warm-up runs) in a child process.  A child that
    fails leaves its kernel to the caller's own compile, as before."""
    import subprocess
    import sys

    code = "import sys; from tests.conftest import compile_kernel; compile_kernel(sys.argv[1], warm_runs=True)"
    return subprocess.Popen([sys.executable, "-c", code, name], cwd=root)


def _compile_everything(root: str) -> None:
    """Every kernel compiled side by side (2 cores: about 35 s on a new machine, not the
    sum): the probability kernel in a child from the start, the native kernel here, then
    the two that need the native kernel's cache in children of their own."""
    children = [_compile_child("probability", root)]
    compile_kernel("native")
    children += [_compile_child(name, root) for name in ("disturbance", "mixed")]
    for child in children:
        child.wait()


def pytest_sessionstart(session: pytest.Session) -> None:
    """Every numba kernel compiled (or loaded from its cache) once, before any test runs.

    On a new machine the first compile takes a minute or more on 2 cores.  Left to the
    tests, it fell inside whichever test came first: inside a subprocess's time limit, or
    inside an in-process time budget (issue 27).  Children inherit the cache (numba's
    ``__pycache__`` beside the sources, or ``NUMBA_CACHE_DIR``), so they load it.

    With pytest-xdist (``addopts``), this runs in the controller before the workers start
    (xdist starts them in a later ``pytest_sessionstart``): it compiles, and each worker
    then only loads the cache.
    """
    lock_numba_cache_writes()
    try:
        from checkers.explore.kernel import unavailable
    except ImportError:  # a branch without the kernel
        return
    if unavailable() is not None:  # no numba: the kernel's tests skip
        return
    worker = os.environ.get("PYTEST_XDIST_WORKER") is not None
    controller = not worker and getattr(session.config.option, "numprocesses", None) not in (None, 0)
    if not worker:
        _compile_everything(str(session.config.rootpath))
    if not controller:
        for name in KERNELS:
            compile_kernel(name)


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--run-slow", action="store_true", default=False,
                     help="also run the tests marked slow (minutes each; .ci/run does)")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption("--run-slow") or os.environ.get("AAM_RUN_SLOW") == "1":
        return
    skip = pytest.mark.skip(reason="slow: run with --run-slow (or AAM_RUN_SLOW=1)")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(autouse=True)
def _one_run_per_test():
    """Each test starts as a new command would: with no interrupt remembered.

    A run that is interrupted keeps the fact for the rest of the process
    (``checkers.interrupts``: a Ctrl-C Python dropped must not be lost), which is right for a
    command — it ends there — but in the suite a test that sends itself SIGINT would make
    the next Z3 query of another test raise KeyboardInterrupt and end the session early.
    """
    yield
    import sys

    module = sys.modules.get("checkers.interrupts")
    if module is not None:
        module._Interrupted.flag = False
