"""Energy terms. Each is vectorized over its elements; see :mod:`solver.terms.base`."""

from .anchors import Anchors
from .barrier import GroundBarrier
from .base import Evaluation, Term
from .hinges import Hinges
from .loads import Loads
from .membrane import Membrane
from .shell import Shell
from .springs import Springs

__all__ = ["Anchors", "Evaluation", "GroundBarrier", "Hinges", "Loads", "Membrane", "Shell",
           "Springs", "Term"]
