"""Errors of our own: one type per kind of bad input.

Every user-facing command catches :class:`AAMError` once and prints its message as a
single line with exit status 2, so each message must name the problem on its own.
"""

from __future__ import annotations

__all__ = [
    "AAMError",
    "LatticeError",
    "ConfigurationError",
    "RulesError",
    "TraceError",
    "OptionError",
    "ResolverError",
    "InvalidMoveError",
]


class AAMError(Exception):
    """Base class of every bad-input error the toolkit raises on purpose."""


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
