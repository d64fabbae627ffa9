"""The generic solver: a :class:`System` of energy terms, Newton's method with a stability
check (:func:`minimize`), sparse factorizations and load continuation. Nothing here knows
about laminates."""

from .newton import MinimizeResult, minimize
from .system import Assembly, System

__all__ = ["Assembly", "MinimizeResult", "System", "minimize"]
