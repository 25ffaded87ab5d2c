"""Moved to :mod:`checkers.testing.strategies`; this name keeps users' suites running."""

from checkers.testing.strategies import *  # noqa: F401,F403
from checkers.testing.strategies import __all__  # noqa: F401
