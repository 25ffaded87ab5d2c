"""What the API modules share: refusing unknown options, the whole-number check, the lattice option, HTML tables."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Mapping, TypeVar, cast

from models.dynamics import FUEL_EMERGENCY, LIVELOCK, LOSS_OF_SEPARATION
from models.errors import OptionError

from checkers import limits

if TYPE_CHECKING:
    from models.lattice import Lattice



#: Keys of :meth:`SafetyReport.to_dict` whose values are measurements of the run (time,
#: memory, rates), not results: two runs of the same check differ only in these (at any
#: depth of the dictionary).
VARYING_KEYS = frozenset({
    "elapsed_seconds", "compute_seconds_mean", "states_per_second", "peak_memory_mb", "us_per_configuration",
    "compile_seconds", "solver_seconds", "pan_seconds", "memory_mb", "seconds", "mip_seconds_mean", "threads",
    "version",
})

KINDS = (LOSS_OF_SEPARATION, LIVELOCK, FUEL_EMERGENCY)


_F = TypeVar("_F", bound=Callable[..., Any])


_T = TypeVar("_T")


def _refusing_unknown_options(func: _F) -> _F:
    """``func`` with a call it cannot bind (an unknown or repeated keyword, a missing argument)
    refused as :class:`OptionError`, as :func:`check_safety` refuses one, not ``TypeError``."""
    import functools
    import inspect

    signature = inspect.signature(func)

    @functools.wraps(func)
    def checked(*args: Any, **kwargs: Any) -> Any:
        try:
            signature.bind(*args, **kwargs)
        except TypeError as exc:
            raise OptionError(f"{func.__name__}(): {exc}") from None
        return func(*args, **kwargs)

    return cast(_F, checked)


def _whole(value: Any, name: str, minimum: int, spelling: Mapping[str, str] | None) -> None:
    """An ``int`` (never text or a bool) ``≥ minimum`` and within its bound (:mod:`checkers.limits`)."""
    limits.whole(value, name=name, minimum=minimum, spelling=spelling)


def _lattice(spec: Any) -> Lattice:
    from models.lattice import Lattice, parse_lattice

    if isinstance(spec, Lattice):
        return spec
    if isinstance(spec, (str, Path)):
        return parse_lattice(str(spec))
    raise OptionError(f"lattice must be a spec such as 'hex:2', a vertex file or a Lattice, not {type(spec).__name__}")


def _html_table(rows: list[tuple[str, object]], *, caption: str) -> str:
    from checkers.traces.html import html_table

    return html_table(rows, caption=caption)

