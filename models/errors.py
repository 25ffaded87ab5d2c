"""Errors of our own: one type per kind of bad input.

Every user-facing command catches :class:`AAMError` once and prints its message as a
single line with exit status 2, so each message must name the problem on its own.
"""

from __future__ import annotations

import re
from typing import Collection, Mapping

__all__ = [
    "name_options",
    "verbatim",
    "declare_option_names",
    "AAMError",
    "LatticeError",
    "ConfigurationError",
    "RulesError",
    "TraceError",
    "OptionError",
    "ResolverError",
    "InvalidMoveError",
]


#: An option named in a message: ``{sample}`` or, with the value given, ``{sample:K}``
#: (digits too: ``{smt2}``, ``{z3}``).
_NAMED = re.compile(r"\{\{|\}\}|\{([a-z][a-z0-9_]*)(?::([^{}]*))?\}")
#: The option names a toolkit error may spell (``checkers.vocabulary`` declares them); until
#: then every lower-case identifier in braces is one.
_DECLARED: frozenset[str] | None = None


def declare_option_names(names: Collection[str]) -> None:
    """Make ``names`` the only words in braces that an error's message spells as options (the
    vocabulary of :mod:`checkers.vocabulary`); other braces are left as they are."""
    global _DECLARED
    _DECLARED = frozenset(names)


def verbatim(text: object) -> str:
    """``text`` (a path, a value the user gave) for a message, its braces doubled so that they
    are never read as options: ``verbatim("runs/{n}")`` reads ``runs/{n}`` in every spelling."""
    return str(text).replace("{", "{{").replace("}", "}}")


def name_options(template: str, spelling: Mapping[str, str] | None = None, *,
                 names: Collection[str] | None = None) -> str:
    """``template`` with each option it names in braces spelled out.

    A message names an option in braces, ``{p_delay}`` (or ``{sample:K}`` with the value
    given), never as a command-line flag.  Without ``spelling`` each reads as its own name,
    the library's parameter (``p_delay``, ``sample=K``); a command passes its spelling once,
    at its one error handler (``--p-delay``, ``--sample K``).  ``names`` limits which braces
    are options (others are left as they are).

    Parameters
    ----------
    template : str
        The message, options in braces.
    spelling : mapping of str to str, optional
        How the caller spells each option; an option it does not list is its own name.
    names : collection of str, optional
        The option names to spell; by default every lower-case identifier in braces.

    Returns
    -------
    str
        The message as the caller reads it.  :math:`O(\\text{len(template)})`.

    Examples
    --------
    >>> name_options("{seed} needs {sample}")
    'seed needs sample'
    >>> name_options("{seed} needs {sample}", {"seed": "--seed", "sample": "--sample"})
    '--seed needs --sample'
    """

    def one(match: re.Match[str]) -> str:
        name, value = match.group(1), match.group(2)
        if name is None:  # a doubled brace: the literal one (verbatim)
            return str(match.group(0))[0]
        if names is not None and name not in names:
            return str(match.group(0))
        if spelling is None or name not in spelling:
            return name if value is None else f"{name}={value}"
        return spelling[name] if value is None else f"{spelling[name]} {value}"

    return _NAMED.sub(one, template)


class AAMError(Exception):
    """Base class of every bad-input error the toolkit raises on purpose.

    Its message names options in braces (:func:`name_options`): ``str(error)`` reads them as
    the library's parameter names, and :meth:`spelled` as a command's flags, so the library
    never needs to know how a command spells an option.
    """

    def __str__(self) -> str:
        return self.spelled()

    def spelled(self, spelling: Mapping[str, str] | None = None) -> str:
        """The message with its options spelled by ``spelling`` (by their names without it)."""
        return name_options(super().__str__(), spelling, names=_DECLARED)


class LatticeError(AAMError):
    """A lattice spec or lattice file is malformed (unknown shape, disconnected, ...)."""


class ConfigurationError(AAMError):
    """A traffic configuration or its parameters (N, minimum length, index) is invalid."""


class RulesError(AAMError):
    """A right-of-way rules file or table is malformed."""


class TraceError(AAMError):
    """A counterexample trace file does not parse or is inconsistent."""


class OptionError(AAMError):
    """A command-line option is out of range or inconsistent with another."""


class ResolverError(AAMError):
    """An unknown resolver name, or a resolver that cannot run here."""


class InvalidMoveError(RuntimeError):
    """A resolver chose a move that is not a lattice edge.

    Not an :class:`AAMError`: it is a bug in a resolver, never bad user input, so it
    keeps its traceback.
    """
