"""The world: lattice airspace, traffic configurations, states and common dynamics.

Nothing in this package knows any resolver; resolvers are reached through policies
(functions from state to moves) and, for the explorer, through transition systems.
"""

from .dynamics import LossOfSeparation, Run, simulate, step
from .errors import *  # noqa: F401,F403
from .lattice import DIRECTION_NAMES, DIRECTIONS, NO_VERTEX, Lattice, parse_lattice
from .state import Scenario, State, initial_state
from .traffic import Configuration, ConfigurationSpace, FlightPlan, flight_plans

__all__ = [
    "DIRECTIONS",
    "DIRECTION_NAMES",
    "NO_VERTEX",
    "Lattice",
    "parse_lattice",
    "Configuration",
    "ConfigurationSpace",
    "FlightPlan",
    "flight_plans",
    "Scenario",
    "State",
    "initial_state",
    "LossOfSeparation",
    "Run",
    "simulate",
    "step",
]
