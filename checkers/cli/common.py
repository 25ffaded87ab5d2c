"""What every command shares: one-line errors, exit codes, progress on stderr."""

from __future__ import annotations

import argparse
import sys
from typing import Callable, TypeVar

from models.errors import AAMError

__all__ = ["EXIT_HOLDS", "EXIT_VIOLATION", "EXIT_USAGE", "EXIT_INCONCLUSIVE", "EXIT_INTERRUPTED", "Parser",
           "entry_point", "int_at_least", "positive_int", "nonnegative_int"]

#: Model-checker convention.
EXIT_HOLDS = 0
EXIT_VIOLATION = 1
EXIT_USAGE = 2
#: Neither holds nor violated: a solver answered unknown, or a result contradicts a proof (a bug).
EXIT_INCONCLUSIVE = 3
EXIT_INTERRUPTED = 130

T = TypeVar("T")


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr and exit status 2."""

    def error(self, message: str):  # noqa: D401 - argparse API
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def int_at_least(minimum: int) -> Callable[[str], int]:
    """An argparse ``type`` accepting integers ``≥ minimum``, with a one-line reason."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{value} must be ≥ {minimum}")
        return value

    return parse


positive_int = int_at_least(1)
nonnegative_int = int_at_least(0)


def entry_point(prog: str, main: Callable[[list[str] | None], int]) -> Callable[[list[str] | None], int]:
    """Wrap ``main`` so that bad input is one line and exit 2, never a traceback."""

    def run(argv: list[str] | None = None) -> int:
        try:
            return main(argv)
        except SystemExit as exc:  # argparse: --help (0) or a usage error (2)
            return exc.code if isinstance(exc.code, int) else EXIT_USAGE
        except AAMError as exc:
            print(f"{prog}: error: {exc}", file=sys.stderr)
            return EXIT_USAGE
        except BrokenPipeError:  # e.g. `check-safety --json | head -1`
            return EXIT_HOLDS

    run.__doc__ = main.__doc__
    return run


