"""Progress on stderr: one rule for every long run (rate and remaining time, via tqdm)."""

from __future__ import annotations

import sys
from typing import Iterable, Iterator, TypeVar

__all__ = ["show_progress", "progress", "progress_bar"]

T = TypeVar("T")


def show_progress(asked: bool | None, *, json_output: bool = False) -> bool:
    """The one rule for whether a bar shows: ``--progress`` / ``--no-progress`` if given, else
    when stderr is a terminal — unless the JSON summary goes to a pipe or file (a script is
    reading; its own terminal need not fill with bars)."""
    if asked is not None:
        return asked
    return sys.stderr.isatty() and not (json_output and not sys.stdout.isatty())


def progress(items: Iterable[T], *, total: int | None, enabled: bool, desc: str) -> Iterator[T]:
    """``items`` with a progress bar (rate, remaining time) on stderr when ``enabled``."""
    if not enabled:
        return iter(items)
    from tqdm import tqdm

    return iter(tqdm(items, total=total, desc=desc, file=sys.stderr, **_BAR))


# One look for every bar: configurations per second and remaining time.  The file is
# looked up at each call (sys.stderr may be replaced after import, e.g. by a test).
_BAR = {"unit": "cfg", "smoothing": 0.1, "mininterval": 0.5}


class _NoBar:
    def update(self, n: int = 1) -> None:
        pass

    def close(self) -> None:
        pass


def progress_bar(*, total: int | None, initial: int = 0, enabled: bool, desc: str):
    """A manually updated bar (``update(n)``, ``close()``); ``initial`` counts work already done.

    For runs whose items arrive in batches or partly from a store, where wrapping an
    iterator with :func:`progress` would misstate the rate.
    """
    if not enabled:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, desc=desc, file=sys.stderr, **_BAR)
