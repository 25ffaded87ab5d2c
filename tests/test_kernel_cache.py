"""The compiled core's numba cache: a caller's cache goes stale when a module it inlines from changes.

numba checks only a cached function's own source file, and the nominal and disturbed flights
(and the probability chain) inline the decisions of ``checkers/explore/kernel/decision.py``:
:func:`checkers.explore.kernel.compile_announced` drops such a cache first.
"""

from __future__ import annotations

import importlib
import os
import sys
import textwrap
from pathlib import Path

import pytest

pytest.importorskip("numba")

from checkers.explore import kernel  # noqa: E402


def test_the_flights_and_the_chain_inline_the_decision_module():
    from checkers.explore.kernel import disturbed, nominal
    from checkers.probability import _compiled as chain

    decision = Path(kernel.__file__).with_name("decision.py")
    margins = Path(kernel.__file__).with_name("_margins.py")
    assert str(decision) in kernel._inlined_sources(nominal)
    assert str(margins) in kernel._inlined_sources(nominal)  # and transitively models/geometry.py:
    assert any(f.endswith(os.path.join("models", "geometry.py")) for f in kernel._inlined_sources(nominal))
    assert kernel._inlined_sources(disturbed) == {str(decision)}
    assert str(decision) in kernel._inlined_sources(chain)


def test_a_cache_older_than_an_inlined_module_is_dropped(tmp_path, monkeypatch):
    (tmp_path / "callee_mod.py").write_text(textwrap.dedent("""
        from numba import njit

        @njit(cache=True, inline="always")
        def twice(x):
            return 2 * x
    """))
    (tmp_path / "caller_mod.py").write_text(textwrap.dedent("""
        from numba import njit
        from callee_mod import twice

        @njit(cache=True)
        def four_times(x):
            return twice(twice(x))
    """))
    monkeypatch.syspath_prepend(str(tmp_path))
    caller = importlib.import_module("caller_mod")
    try:
        assert caller.four_times(3) == 12
        cache = Path(caller.four_times._cache.cache_path)
        index = list(cache.glob("caller_mod.*.nbi"))
        assert len(index) == 1
        assert kernel._drop_stale(caller) == 0  # the cache is newer than the callee: kept
        assert index[0].exists()
        built = index[0].stat().st_mtime
        os.utime(tmp_path / "callee_mod.py", (built + 10, built + 10))  # the callee changed since
        assert kernel._drop_stale(caller) >= 2  # the index and its machine code
        assert not list(cache.glob("caller_mod.*.nb[ic]"))
    finally:
        for name in ("caller_mod", "callee_mod"):
            sys.modules.pop(name, None)


def test_every_flight_function_has_one_native_signature(capsys):
    # numba compiles a function once per argument type, a literal constant being its own
    # type: fly_rows once had 3 signatures and the delay search's _fly_level 4, each a copy
    # of the whole flight in a first run's compile.  Every mode of the kernel is flown here
    # (the nominal rules, collaborative, a mixed fleet, a lost round, delays, non-compliance),
    # then each compiled function of the two flights must have one signature in this process.
    from numba.core.registry import CPUDispatcher

    from checkers.cli import check_safety
    from checkers.explore.kernel import disturbed, nominal

    runs = [["--n", "2"], ["--n", "2", "--resolver", "collaborative"], ["--n", "2", "--equipped", "mixed"],
            ["--n", "2", "--resolver", "collaborative", "--lost-messages", "1"], ["--n", "2", "--delays", "1"],
            ["--n", "2", "--noncompliant", "1"]]
    for argv in runs:
        assert check_safety.main([*argv, "--engine", "kernel", "--no-progress"]) in (0, 1), argv
    dispatchers = {f"{m.__name__.rpartition('.')[2]}.{name}": fn for m in (nominal, disturbed)
                   for name, fn in vars(m).items() if isinstance(fn, CPUDispatcher)}
    # the signatures numba's cache holds, whichever process compiled them (a caller loaded from
    # the cache brings its callees' code along, so their own dispatchers show none here)
    try:
        cached = {name: {key[0] for key in fn._cache._cache_file._load_index()} for name, fn in dispatchers.items()}
    except AttributeError:  # a numba whose cache internals differ
        pytest.skip("numba's cache index is not readable in this numba version")
    cached = {name: sigs for name, sigs in cached.items() if sigs}
    assert {"nominal.fly_rows", "nominal._fly_rows_core", "nominal.unrank_block", "disturbed._fly_level",
            "disturbed.witness_rows", "disturbed.noncompliant_rows", "disturbed._next_delay"} <= set(cached)
    assert {name: len(sigs) for name, sigs in cached.items() if len(sigs) != 1} == {}
    # and in this process, the entry points each ran with that one signature
    for name in ("nominal.fly_rows", "disturbed.witness_rows", "disturbed.noncompliant_rows"):
        assert len(dispatchers[name].signatures) == 1, name
