"""The one place for option bounds: what every command and the API accept, and why.

Every integer option has an upper bound that follows from the model or from the data
types the engines store it in, and a probability is refused before it is read when its
text would make an exact rational too large to compute with or to print.  The commands
(:mod:`checkers.cli.common`'s argparse types) and the API (:mod:`checkers.api`) check
options here, once, with the same messages; ``docs/hardening.md`` lists the bounds.

* ``fuel`` ≤ :data:`MAX_FUEL` (32,767): the compiled kernel records each aircraft's
  ``flown`` (its landing time, ``F`` if it never lands, SPEC §10) as a 16-bit integer;
  a larger fuel would wrap silently.  It also bounds the CPU time of one configuration's
  backward induction in the probability engine (:math:`O(F·E·P)`).
* ``delays`` K ≤ N·F: a schedule is a set of distinct pairs ``(t, i)`` with ``t < F``
  and ``i < N`` (SPEC §10), so no schedule holds more than N·F delays and a larger K
  means the same as K = N·F.
* ``sample`` ≤ the number of configurations: drawn without replacement
  (:meth:`models.traffic.ConfigurationSpace.sample_indices` refuses more).
* ``runs`` ≤ :data:`MAX_RUNS` (10⁹) per configuration and p: the simulate engine's
  Wilson interval is then narrower than 10⁻⁴ at any confidence it takes, and 10⁹ runs
  are hours of one core per configuration already.
* a probability (``--p-delay``, ``--max-p``) has at most :data:`MAX_PROBABILITY_DIGITS`
  (1,000) digits in each number it is written with, and a decimal exponent within
  ±:data:`MAX_PROBABILITY_EXPONENT` (1,000): ``1e-5000`` would be the rational
  1/10⁵⁰⁰⁰, whose text Python refuses to write (4,300 digits at most), and ``1e-99999999``
  would take minutes to build.

Bounds on the lattice's size and on N follow from the kernel's data types and are the
kernel's (:mod:`checkers.explore.kernel`).  Numbers inside files are bounded per field
(``t < fuel``, ``i < N``), where the file is parsed (:mod:`checkers.traces.format`).

May import: ``models`` only (the API, the probability engines and ``checkers.cli`` use it).
"""

from __future__ import annotations

import math
import re
from typing import Any, Mapping

from models.errors import OptionError, verbatim

__all__ = [
    "MAX_FUEL",
    "MAX_RUNS",
    "MAX_PROBABILITY_DIGITS",
    "MAX_PROBABILITY_EXPONENT",
    "MAXIMA",
    "whole",
    "number",
    "flag",
    "max_delays",
    "check_delays",
    "check_probability_text",
    "bounds_table",
    "brief",
]

#: The kernel stores each aircraft's ``flown`` (≤ F) as an int16.
MAX_FUEL = 2**15 - 1
#: Runs per configuration and p of ``--engine simulate``.
MAX_RUNS = 10**9
#: Digits of each number a probability is written with (numerator, denominator, decimal).
MAX_PROBABILITY_DIGITS = 1000
#: Largest magnitude of a probability's decimal exponent (``1e-1000`` is the smallest power).
MAX_PROBABILITY_EXPONENT = 1000

#: The fixed upper bounds, by option name as the API spells it (the others depend on N,
#: F or the space: :func:`max_delays`, the sample's space).
MAXIMA: Mapping[str, int] = {"fuel": MAX_FUEL, "runs": MAX_RUNS}


def _named(name: str) -> str:
    """``name`` as a message names an option: in braces, spelled by whoever prints the message
    (:func:`models.errors.name_options`: ``fuel`` through the API, ``--fuel`` by a command)."""
    return "{" + name + "}"


def whole(value: Any, *, name: str, minimum: int, maximum: int | None = None) -> int:
    """``value`` if it is an ``int`` (not a ``bool``, not text) in ``minimum .. maximum``.

    ``maximum=None`` takes :data:`MAXIMA`'s bound for ``name`` if it has one.  The message
    names the option in braces (``{fuel}``): ``str(error)`` reads ``fuel``, a command prints
    ``--fuel``.

    Raises
    ------
    OptionError
        One line naming the option, the value (its digit count if it is huge) and the range.
    """
    shown = _named(name)
    if maximum is None:
        maximum = MAXIMA.get(name)
    if isinstance(value, bool) or not isinstance(value, int):
        raise OptionError(f"{shown} must be a whole number of at least {minimum}, not {brief(value)}")
    if value < minimum:
        raise OptionError(f"{shown} must be a whole number of at least {minimum}, not {brief(value)}")
    if maximum is not None and value > maximum:
        raise OptionError(f"{shown} {brief(value)} is too large: at most {maximum:,}{_why(name)}")
    return value


def _why(name: str) -> str:
    return {
        "fuel": " (the kernel records flown edges as 16-bit integers; see docs/hardening.md)",
        "runs": " per configuration and p (see docs/hardening.md)",
    }.get(name, "")


def brief(value: Any) -> str:
    """``value`` for a one-line message: a huge integer as its digit count (``str`` of one of
    more than 4,300 digits raises ``ValueError``), long text cut to 60 characters."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 200:
        if value.bit_length() < 14000:  # str() of more than 4,300 digits raises ValueError
            return f"a {len(str(abs(value))):,}-digit number"
        return f"a number of about {int(value.bit_length() * math.log10(2)) + 1:,} digits"
    text = repr(value)
    return verbatim(text if len(text) <= 60 else text[:57] + "...")  # the user's braces are not options


def number(value: Any, *, name: str) -> float:
    """``value`` if it is an ``int`` or a finite ``float`` (not a ``bool``, not text)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise OptionError(f"{_named(name)} must be a finite number, not {brief(value)}")
    return value


def flag(value: Any, *, name: str) -> bool:
    """``value`` if it is a ``bool`` (``"yes"`` and ``1`` are refused: a flag is True or False)."""
    if not isinstance(value, bool):
        raise OptionError(f"{_named(name)} is a flag: True or False, not {brief(value)}")
    return value


def max_delays(n: int, fuel: int) -> int:
    """The most delays a schedule can hold: distinct pairs ``(t, i)``, ``t < F``, ``i < N`` (SPEC §10)."""
    return n * fuel


def check_delays(k: int, *, n: int, fuel: int, name: str = "delays") -> int:
    """``k`` if ``1 ≤ k ≤ N·F`` (:func:`max_delays`); else :class:`OptionError`."""
    whole(k, name=name, minimum=1, maximum=None)
    if k > max_delays(n, fuel):
        raise OptionError(f"{_named(name)} {brief(k)} is too large: a schedule holds at most N·F = "
                          f"{n}·{fuel} = {max_delays(n, fuel):,} delays (distinct (t, aircraft) pairs, SPEC §10)")
    return k


_DECIMAL = re.compile(r"[+-]?(?P<int>[0-9_]*)(?:\.(?P<frac>[0-9_]*))?(?:[eE](?P<exp>[+-]?[0-9_]+))?")


def check_probability_text(text: str, *, option: str) -> None:
    """Refuse a probability's text before :class:`fractions.Fraction` reads it.

    Each number of ``text`` (a decimal, or the two sides of ``a/b``) may have at most
    :data:`MAX_PROBABILITY_DIGITS` digits and a decimal exponent within
    ±:data:`MAX_PROBABILITY_EXPONENT`.  Text that is no number at all passes: the parser
    refuses it with its own message.

    Raises
    ------
    OptionError
        For too many digits or too large an exponent.
    """
    for part in text.strip().split("/"):
        m = _DECIMAL.fullmatch(part.strip())
        if m is None:
            continue
        digits = sum(c.isdigit() for c in (m["int"] or "") + (m["frac"] or ""))
        if digits > MAX_PROBABILITY_DIGITS:
            raise OptionError(f"{option}: a probability written with {digits:,} digits, more than "
                              f"{MAX_PROBABILITY_DIGITS:,}")
        exp = (m["exp"] or "0").replace("_", "")
        body = exp.lstrip("+-").lstrip("0")
        if len(body) > 6 or (body and int(body) > MAX_PROBABILITY_EXPONENT):
            raise OptionError(f"{option}: the exponent of {brief(part.strip())} is beyond ±"
                              f"{MAX_PROBABILITY_EXPONENT:,} (the smallest power written is 1e-"
                              f"{MAX_PROBABILITY_EXPONENT})")


def bounds_table() -> list[tuple[str, str, str]]:
    """``(option, bound, why)`` rows: the table of ``docs/hardening.md`` (its test compares them)."""
    return [
        ("fuel", f"1 .. {MAX_FUEL:,}", "the kernel records flown edges as 16-bit integers"),
        ("delays", "1 .. N·fuel", "a schedule holds distinct (t, aircraft) pairs, t < F (SPEC §10)"),
        ("sample", "1 .. the number of configurations", "drawn without replacement"),
        ("runs", f"1 .. {MAX_RUNS:,}", "per configuration and p of --engine simulate"),
        ("probability digits", f"≤ {MAX_PROBABILITY_DIGITS:,} per number", "exact rationals stay printable"),
        ("probability exponent", f"−{MAX_PROBABILITY_EXPONENT:,} .. {MAX_PROBABILITY_EXPONENT:,}",
         "1e-5000 is a 5,001-digit denominator"),
    ]
