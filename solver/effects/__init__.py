"""Optional effects: only those a scene names are simulated.

One module per effect, each an :class:`~solver.effects.base.Effect`: :mod:`.thermal`
(eigenstrain), :mod:`.gravity` (dead loads), :mod:`.supports` (held DOFs), :mod:`.ground`
(a barrier). Their schemas are in :mod:`.models`. A scene without effects pays nothing: no
term, no mask, no extra mesh constraint.
"""

from .base import Build, Effect
from .gravity import Gravity
from .ground import Ground
from .supports import Supports
from .thermal import Thermal

__all__ = ["Build", "Effect", "active"]

#: scene.effects key -> implementation, in the order their hooks run
REGISTRY: dict[str, type[Effect]] = {
    "thermal": Thermal, "gravity": Gravity, "supports": Supports, "ground": Ground}


def active(spec) -> list[Effect]:
    """The effects ``spec`` (a :class:`solver.effects.models.Effects`) names, in hook order."""
    return [cls(getattr(spec, key)) for key, cls in REGISTRY.items()
            if getattr(spec, key) is not None]
