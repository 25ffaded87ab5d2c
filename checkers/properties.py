"""Moved to :mod:`checkers.testing.properties`; this name keeps users' suites running."""

from checkers.testing.properties import *  # noqa: F401,F403
from checkers.testing.properties import __all__  # noqa: F401
