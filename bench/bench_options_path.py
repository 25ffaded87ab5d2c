"""The path of check-safety's parsed options (issue 32): the modules they pass through until an engine runs.

A profiler records, from ``check-safety``'s parse until ``Engine.run`` (``run_smc``) starts, every call of a
toolkit function that is handed the options or what was built from them (the argparse
namespace, :class:`~checkers.api.SafetyOptions`, the resolved
:class:`~checkers.api.SafetyRequest`, the engines' :class:`~checkers.engines.base.Request`);
property reads of a request are not calls that hand it on.  Consecutive calls in one module
are one visit; a *return* is a visit to a module the path had already left.

    python bench/bench_options_path.py            # a few option sets
    python bench/bench_options_path.py --n 4 --delays 1

The count is of the code as it runs, a check on reading it; the auto engine walk
(``--engine auto``) visits each engine it passes over, by design.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
from types import FrameType
from typing import Any

from checkers.api import SafetyOptions
from checkers.cli import check_safety
from checkers.engines.base import Engine, Request

try:
    from checkers.api import SafetyRequest
    CARRIERS: tuple[type, ...] = (argparse.Namespace, SafetyOptions, SafetyRequest, Request)
except ImportError:  # a checkout before the options were resolved once
    CARRIERS = (argparse.Namespace, SafetyOptions, Request)

PROJECT = ("checkers", "models", "resolvers", "proofs")
CASES = (["--n", "3"], ["--n", "2", "--delays", "1", "--engine", "explicit"], ["--n", "2", "--results", "/dev/null"],
         ["--n", "4", "--smc", "--epsilon", "0.2"], ["--n", "2", "--all-priorities"], ["--n", "2-3"])


def _is_property(frame: FrameType) -> bool:
    owner = frame.f_locals.get("self")
    return owner is not None and isinstance(type(owner).__dict__.get(frame.f_code.co_name), property)


def path(argv: list[str]) -> list[tuple[str, list[str]]]:
    """The visits (module, functions) of the options of ``check-safety argv`` until an engine runs."""
    calls: list[tuple[str, str]] = []
    done = [False]

    def profile(frame: FrameType, event: str, arg: Any) -> None:
        module = frame.f_globals.get("__name__", "")
        if done[0] or event != "call" or not module.startswith(PROJECT) or _is_property(frame):
            return
        code = frame.f_code
        given = [frame.f_locals.get(n) for n in code.co_varnames[:code.co_argcount + code.co_kwonlyargcount]]
        if not any(isinstance(v, CARRIERS) for v in given):
            return
        calls.append((module, code.co_name))
        if code.co_name == "run_smc" or code.co_name == "run" and isinstance(frame.f_locals.get("self"), Engine):
            done[0] = True

    check_safety.build_parser()  # import and build the parser first: the help text is not the options' path
    sys.setprofile(profile)
    try:
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            check_safety.main(["--no-progress", *argv])
    finally:
        sys.setprofile(None)
    visits: list[tuple[str, list[str]]] = []
    for module, name in calls:
        if visits and visits[-1][0] == module:
            visits[-1][1].append(name)
        else:
            visits.append((module, [name]))
    return visits


def main() -> None:
    for argv in [sys.argv[1:]] if sys.argv[1:] else CASES:
        visits = path(argv)
        modules = [m for m, _ in visits]
        returns = sum(1 for i, m in enumerate(modules) if m in modules[:i])
        print(f"check-safety {' '.join(argv)}: {len(set(modules))} modules, {len(visits)} visits, {returns} returns")
        for module, names in visits:
            print(f"    {module.removeprefix('checkers.'):<22} {', '.join(dict.fromkeys(names))}")


if __name__ == "__main__":
    main()
