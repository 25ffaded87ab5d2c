"""The one strict JSON reader of input files: traces, rules files, lattice vertex files.

Python's :func:`json.loads` accepts ``{"lookahead": 2, "lookahead": 1}`` (the last value
wins, although TOML refuses the same table), and raises a bare ``ValueError`` for an
integer of more than 4,300 digits (``sys.get_int_max_str_digits``).  :func:`loads` refuses
both with the caller's error class (one line), as well as invalid JSON and nesting too
deep to parse.  An integer too long for Python is too long for every field of these
files: their numbers are bounded per field (``t < fuel``, an aircraft ``< N``, an index
``<`` the number of configurations), far below that.
"""

from __future__ import annotations

import json
from typing import Any

from .errors import AAMError

__all__ = ["loads"]


class _Duplicate(Exception):
    def __init__(self, key: str) -> None:
        super().__init__(key)
        self.key = key


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _Duplicate(key)
        out[key] = value
    return out


def loads(text: str, *, what: str, kind: str, error: type[AAMError]) -> Any:
    """``text`` parsed as JSON; ``error`` (one line: ``what`` names the file, ``kind`` what it should be).

    Raises
    ------
    AAMError
        ``error``: invalid JSON, a key twice in one object, an integer of more digits than
        Python converts, nesting deeper than the parser recurses.
    """
    try:
        return json.loads(text, object_pairs_hook=_no_duplicates)
    except _Duplicate as exc:
        raise error(f"{what}: key {exc.key!r} appears twice in one object (JSON would keep the last "
                    "silently)") from None
    except json.JSONDecodeError as exc:
        raise error(f"{what} is not valid JSON: {exc}") from None
    except RecursionError:
        raise error(f"{what} is nested too deeply to be a {kind}") from None
    except ValueError as exc:  # "Exceeds the limit (4300 digits) for integer string conversion"
        raise error(f"{what}: a number too long to be any field of a {kind} ({_first_line(exc)})") from None


def _first_line(exc: BaseException) -> str:
    text = str(exc).split(";")[0]
    return text[:120]
