"""What the API modules share: the base of every report, refusing unknown options, the whole-number check,
the lattice option, HTML tables."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, TypeVar, cast

from models.errors import OptionError

from checkers import limits

if TYPE_CHECKING:
    from models.lattice import Lattice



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


def _whole(value: Any, name: str, minimum: int) -> int:
    """``value`` if it is an ``int`` (never text or a bool) ``≥ minimum`` within its bound
    (:mod:`checkers.limits`); refused naming ``{name}`` in braces, so that the API reads the
    parameter and a command its flag."""
    return limits.whole(value, name=name, minimum=minimum)


def _sample(value: Any, name: str) -> int | None:
    """A sample size: ``None`` (every configuration) or a whole number ≥ 1."""
    return None if value is None else _whole(value, name, 1)


def _progress(progress: Any) -> bool:
    """``progress=None``: progress bars when stderr is a terminal (the commands' default, the one
    rule of :func:`checkers.progress.show_progress`)."""
    from checkers.progress import show_progress

    return show_progress(None if progress is None else limits.flag(progress, name="progress"))


def _path_input(value: Any) -> Any:
    """A path-like input for :func:`~checkers.atomic.check_distinct` (a Lattice object is no file)."""
    return value if isinstance(value, (str, Path)) else None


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



class CommandReport:
    """The base of a command's report: :meth:`to_dict` is exactly what the command prints with
    ``--json`` (so a notebook and a script see the same figures), :meth:`to_json` is that text,
    and Jupyter shows the top-level figures as a table.

    Subclasses are frozen dataclasses and define :meth:`to_dict`; a command is then
    ``parse -> one API call -> print(report.to_json() if --json else its text)``.
    """

    def to_dict(self) -> dict[str, Any]:
        raise NotImplementedError

    def to_json(self) -> str:
        import json

        return json.dumps(self.to_dict())

    def _repr_html_(self) -> str:
        rows: list[tuple[str, object]] = [(k, v) for k, v in self.to_dict().items()
                                          if v is None or isinstance(v, (str, int, float, bool))]
        return _html_table(rows, caption=type(self).__name__)


def _rules(value: Any) -> Any:
    """The ``rules`` option: a rules file (TOML or JSON) read, or a :class:`~resolvers.rules.RightOfWay` as it is."""
    from resolvers.rules import RightOfWay, load_rules

    if isinstance(value, RightOfWay):
        return value
    if isinstance(value, (str, Path)):
        return load_rules(str(value))
    raise OptionError(f"{{rules}} must be a rules file or a RightOfWay, not {type(value).__name__}")
