"""What every command shares: the exit-status contract, one-line errors, safe outputs.

The contract (docs/errors.md), kept by :func:`entry_point` and the
helpers below for every command:

* ``0`` the property holds, ``1`` a violation was found, ``3`` inconclusive;
* ``2`` a usage or input error: ONE line on stderr naming the problem, no traceback,
  and no file that was on disk before the command started is changed — every option and
  output path is checked before any output is opened (:func:`check_output_file`,
  :func:`check_output_dir`, :func:`check_distinct`), and outputs are written to a
  temporary file renamed into place once complete (:class:`AtomicText`,
  :func:`atomic_path`, :func:`write_text`) — all of them :mod:`checkers.atomic`'s, the
  one atomic writer, re-exported here;
* ``130`` interrupted (Ctrl-C, SIGTERM, SIGHUP): a partial summary, never a HOLDS verdict
  (:mod:`checkers.interrupts` says why that takes more than Python's KeyboardInterrupt).

A closed pipe (``check-safety --results /dev/stdout | head -1``) stops the output, never
the verdict: :class:`AtomicText` and :func:`emit` drop what can no longer be read, and a
``BrokenPipeError`` that escapes a command is "inconclusive" (3), never "holds" (0).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from typing import Callable, TypeVar

from models.errors import AAMError, OptionError

from checkers import limits

# Re-exported: every command imports its outputs' checks and writers from here.
from checkers._version import __version__
from checkers.atomic import (
    AtomicText,
    atomic_path,
    check_distinct,
    check_output_dir,
    check_output_file,
    write_text,
)
from checkers.cli import FLAGS
from checkers.interrupts import guard_z3_interrupts, interrupted, run_interruptible
from checkers.progress import show_progress  # noqa: F401 - the one progress rule, re-exported for the commands
from checkers.vocabulary import check_seconds, spell  # noqa: F401 - the one seconds check, re-exported for the commands

__all__ = [
    "EXIT_HOLDS",
    "EXIT_VIOLATION",
    "EXIT_USAGE",
    "EXIT_INCONCLUSIVE",
    "EXIT_INTERRUPTED",
    "Parser",
    "entry_point",
    "int_at_least",
    "limited_int",
    "fuel_value",
    "runs_value",
    "FUEL_HELP",
    "positive_int",
    "sample_size",
    "nonnegative_int",
    "positive_float",
    "check_seconds",
    "equipped_value",
    "check_output_file",
    "check_output_dir",
    "check_distinct",
    "AtomicText",
    "atomic_path",
    "write_text",
    "emit",
    "one_line",
    "guard_z3_interrupts",
]

#: Model-checker convention.
EXIT_HOLDS = 0
EXIT_VIOLATION = 1
EXIT_USAGE = 2
#: Neither holds nor violated: a solver answered unknown, an oracle contradiction, a crash.
EXIT_INCONCLUSIVE = 3
#: Interrupted by Ctrl-C (128 + SIGINT), also used for SIGTERM and SIGHUP.
EXIT_INTERRUPTED = 130

T = TypeVar("T")


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr and exit status 2, and which
    knows ``--version`` (``PROG 0.2.0`` on stdout, exit 0), as every command does."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.add_argument("--version", action="version", version=f"{self.prog} {__version__}",
                          help="print the toolkit's version and exit")

    def error(self, message: str):  # noqa: D401 - argparse API
        # the same words as an error of the library's (a value quoted by limits.brief has its braces doubled)
        self.exit(EXIT_USAGE, f"{self.prog}: error: {one_line(spell(message, FLAGS))}\n")


def one_line(text: object) -> str:
    """``text`` on a single line (a message from a library may span several)."""
    return " ".join(str(text).split())


# -- argument types ---------------------------------------------------------------------
def int_at_least(minimum: int) -> Callable[[str], int]:
    """An argparse ``type`` accepting integers ``≥ minimum``, with a one-line reason."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:  # also more than 4,300 digits (Python's limit): too large for any option
            raise argparse.ArgumentTypeError(f"{limits.brief(text)} is not an integer"
                                             + (" of at most 4,300 digits" if text.strip().isdigit() else "")) from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{limits.brief(value)} must be ≥ {minimum}")
        return value

    return parse


def limited_int(name: str, minimum: int = 1) -> Callable[[str], int]:
    """An argparse ``type`` for option ``name``: an integer ``≥ minimum`` and at most its bound in
    :data:`checkers.limits.MAXIMA` (the one table of bounds, shared with the API)."""
    parse_text = int_at_least(minimum)

    def parse(text: str) -> int:
        value = parse_text(text)
        try:
            return limits.whole(value, name=name, minimum=minimum)
        except OptionError as exc:  # argparse names the option itself: the message without its name
            raise argparse.ArgumentTypeError(exc.spelled({name: ""}).strip()) from None

    return parse


#: ``--fuel``: 1 .. :data:`checkers.limits.MAX_FUEL`.
fuel_value = limited_int("fuel")
#: ``--runs``: 1 .. :data:`checkers.limits.MAX_RUNS`.
runs_value = limited_int("runs")
#: The ``--help`` of ``--fuel``, with its bound.
FUEL_HELP = f"edges an aircraft may fly (default 20, at most {limits.MAX_FUEL:,})"


positive_int = int_at_least(1)
nonnegative_int = int_at_least(0)


def sample_size(text: str) -> int | None:
    """A sample-size option (``--fuel-sample``, ``--robustness-sample`` ...): a positive count,
    or ``all`` (exhaustive, ``None``)."""
    return None if text == "all" else positive_int(text)


def equipped_value(text: str) -> list[int] | str:
    """``--equipped`` (check-safety, check-probability, export-model): ``mixed`` or a comma list of
    aircraft indices (``0,2``); the API checks them against N (an empty list, a duplicate or an index >= N is its one-line error)."""
    if text.strip() == "mixed":
        return "mixed"
    parts = [p.strip() for p in text.split(",")] if text.strip() else []
    try:
        return [int(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: give 'mixed' or aircraft indices such as 0,2") from None


def positive_float(text: str) -> float:
    """An argparse ``type``: a finite number > 0 (seconds); ``nan``, ``inf`` and ``-1`` are refused."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number > 0")
    return value


# -- writing: a closed pipe is not an error ---------------------------------------------
def _silence_stdout() -> None:
    """The reader of stdout went away: send the rest to /dev/null (so the interpreter's
    final flush does not fail either)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):  # pragma: no cover - stdout replaced (tests)
        pass


def emit(text: str, *, file=None) -> bool:
    """Print ``text`` (a line) to stdout; ``False`` if the reader has gone away (broken pipe)."""
    stream = sys.stdout if file is None else file
    try:
        print(text, file=stream, flush=True)
    except BrokenPipeError:
        if stream is sys.stdout:
            _silence_stdout()
        return False
    return True


# -- the entry point --------------------------------------------------------------------
def entry_point(prog: str, main: Callable[[list[str] | None], int]) -> Callable[[list[str] | None], int]:
    """Wrap ``main`` so that every way out keeps the exit-status contract.

    Bad input (:class:`AAMError`, argparse) is one line and 2; an :class:`OSError` (a disk
    full, an unreadable file nobody checked) one line and 2; an interrupt one line and 130;
    a closed stdout before the verdict 3; any other exception is a bug: its traceback, a
    last line saying so, and 3 — never 1, which would read as "violation found".
    """

    def run(argv: list[str] | None = None) -> int:
        with run_interruptible():
            try:
                return main(argv)
            except SystemExit as exc:  # argparse: --help (0) or a usage error (2)
                if exc.code is None:
                    return EXIT_HOLDS
                if isinstance(exc.code, int):
                    return exc.code
                print(f"{prog}: error: {one_line(exc.code)}", file=sys.stderr)
                return EXIT_USAGE
            except AAMError as exc:  # the one place where the options a message names get their flags
                print(f"{prog}: error: {one_line(exc.spelled(FLAGS))}", file=sys.stderr)
                return EXIT_USAGE
            except KeyboardInterrupt:
                print(f"{prog}: interrupted", file=sys.stderr)
                return EXIT_INTERRUPTED
            except BrokenPipeError:  # stdout closed before the verdict was printed
                _silence_stdout()
                print(f"{prog}: output closed before the verdict (broken pipe)", file=sys.stderr)
                return EXIT_INCONCLUSIVE
            except MemoryError:
                print(f"{prog}: error: out of memory", file=sys.stderr)
                return EXIT_INCONCLUSIVE
            except OSError as exc:
                where = f" {exc.filename}" if exc.filename else ""
                print(f"{prog}: error:{where} {one_line(exc.strerror or exc)}", file=sys.stderr)
                return EXIT_USAGE
            except Exception:  # a bug: keep its traceback, but never exit 1 ("violation")
                if interrupted():  # the interrupt surfaced as another error (ctypes.ArgumentError)
                    print(f"{prog}: interrupted", file=sys.stderr)
                    return EXIT_INTERRUPTED
                import traceback

                traceback.print_exc()
                print(f"{prog}: internal error (a bug, please report it): no verdict", file=sys.stderr)
                return EXIT_INCONCLUSIVE

    run.__doc__ = main.__doc__
    return run
