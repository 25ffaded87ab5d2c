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


def pytest_sessionstart(session: pytest.Session) -> None:
    """Every numba kernel compiled (or loaded from its cache) once, before any test runs.

    On a new machine the first compile takes a minute or more on 2 cores.  Left to the
    tests, it fell inside whichever test came first: inside a subprocess's time limit, or
    inside an in-process time budget (issue 27).  Children inherit the cache (numba's
    ``__pycache__`` beside the sources, or ``NUMBA_CACHE_DIR``), so they load it.
    """
    try:
        from checkers.explore.kernel import ensure_compiled, unavailable
    except ImportError:  # a branch without the kernel
        return
    if unavailable() is not None:  # no numba: the kernel's tests skip
        return
    from checkers.explore.kernel.disturbance import ensure_disturbance_compiled
    from checkers.probability.chain import ensure_probability_compiled

    ensure_compiled(announce=True)
    ensure_disturbance_compiled(announce=True)
    ensure_probability_compiled(announce=True)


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
