"""Resolvers decide: one module per resolver, one registry (:mod:`resolvers.registry`)."""

from .base import Resolver
from .registry import make_resolver, register, resolver_names
from .rules import DEFAULT_RULES, RightOfWay, load_rules

__all__ = [
    "Resolver",
    "make_resolver",
    "register",
    "resolver_names",
    "DEFAULT_RULES",
    "RightOfWay",
    "load_rules",
]
