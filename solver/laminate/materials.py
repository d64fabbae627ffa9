"""Ply materials: typical presets and custom constants.

Units follow the wire format: moduli in MPa, density in kg/m^3, thermal expansion in 1/K.
Index 1 is along the fiber, 2 across it (in the ply's plane). The presets are typical
handbook values for unidirectional plies at about 60 % fiber volume; they are good for
designing with, but a real part should use its supplier's data sheet (a custom material).

Only ratios of moduli change a panel's shape (unless gravity or loads act), so the presets'
main job is to give realistic E1/E2, G12/E2 and nu12.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

__all__ = ["PRESETS", "Material", "resolve_material", "is_isotropic"]

#: Relative tolerance of the isotropy test (E1 == E2 and G12 == E / (2 (1 + nu))).
ISOTROPY_RTOL = 1e-6

FIELDS = ("E1", "E2", "G12", "nu12", "density", "alpha1", "alpha2")


def is_isotropic(E1: float, E2: float, G12: float, nu12: float) -> bool:
    """True if E1 == E2 and G12 == E1 / (2 (1 + nu12)), to :data:`ISOTROPY_RTOL`."""
    return math.isclose(E1, E2, rel_tol=ISOTROPY_RTOL) and math.isclose(
        G12, E1 / (2.0 * (1.0 + nu12)), rel_tol=ISOTROPY_RTOL
    )


@dataclass(frozen=True)
class Material:
    """In-plane elastic and thermal constants of one ply (material frame: 1 = fiber)."""

    E1: float  # MPa, along the fiber
    E2: float  # MPa, across the fiber
    G12: float  # MPa, in-plane shear
    nu12: float  # major Poisson ratio (strain in 2 from stress in 1)
    density: float  # kg/m^3
    alpha1: float = 0.0  # 1/K, along the fiber
    alpha2: float = 0.0  # 1/K, across the fiber
    name: str = "custom"
    isotropic: bool = field(default=False, init=False)

    def __post_init__(self):
        object.__setattr__(self, "isotropic", is_isotropic(self.E1, self.E2, self.G12, self.nu12))

    @property
    def nu21(self) -> float:
        """Minor Poisson ratio, nu21 = nu12 E2 / E1 (reciprocity)."""
        return self.nu12 * self.E2 / self.E1

    def Q(self) -> np.ndarray:
        """Plane-stress reduced stiffness (3, 3) in the material frame, MPa.

        Voigt order (11, 22, 12) with engineering shear strain gamma12 = 2 eps12:
        ``sigma = Q @ [eps11, eps22, gamma12]``.
        """
        d = 1.0 - self.nu12 * self.nu21
        q11 = self.E1 / d
        q22 = self.E2 / d
        q12 = self.nu12 * self.E2 / d
        return np.array([[q11, q12, 0.0], [q12, q22, 0.0], [0.0, 0.0, self.G12]])

    def as_dict(self) -> dict:
        """The seven wire-format constants."""
        return {k: getattr(self, k) for k in FIELDS}


def _isotropic(name: str, E: float, nu: float, density: float, alpha: float) -> Material:
    return Material(E, E, E / (2.0 * (1.0 + nu)), nu, density, alpha, alpha, name=name)


PRESETS: dict[str, Material] = {
    # AS4/3501-6 carbon/epoxy, Vf ~ 0.63. I. M. Daniel & O. Ishai, "Engineering Mechanics
    # of Composite Materials", 2nd ed., Oxford UP 2006, Appendix A, Table A.4 (properties of
    # unidirectional composites): E1 = 142 GPa, E2 = 10.3 GPa, G12 = 7.2 GPa, nu12 = 0.27,
    # density 1.58 g/cm^3, alpha1 = -0.9e-6 /K, alpha2 = 27e-6 /K.
    "carbon_epoxy": Material(
        E1=142_000.0,
        E2=10_300.0,
        G12=7_200.0,
        nu12=0.27,
        density=1580.0,
        alpha1=-0.9e-6,
        alpha2=27.0e-6,
        name="carbon_epoxy",
    ),
    # E-glass/epoxy (Scotchply 1002), Vf ~ 0.45. A. K. Kaw, "Mechanics of Composite
    # Materials", 2nd ed., CRC 2006, Table 2.1 (after S. W. Tsai & H. T. Hahn, "Introduction
    # to Composite Materials", Technomic 1980): E1 = 38.6 GPa, E2 = 8.27 GPa, G12 = 4.14 GPa,
    # nu12 = 0.26, alpha1 = 8.6e-6 /K, alpha2 = 22.1e-6 /K; specific gravity 1.8 (Tsai & Hahn).
    "glass_epoxy": Material(
        E1=38_600.0,
        E2=8_270.0,
        G12=4_140.0,
        nu12=0.26,
        density=1800.0,
        alpha1=8.6e-6,
        alpha2=22.1e-6,
        name="glass_epoxy",
    ),
    # Kevlar 49 aramid/epoxy, Vf = 0.6. Elastic constants and density: C. Zweben (1989), as
    # tabulated in P. K. Mallick, "Fiber-Reinforced Composites", 3rd ed., CRC 2007 (typical
    # Kevlar 49/epoxy unidirectional properties): E1 = 76 GPa, E2 = 5.5 GPa, G12 = 2.1 GPa,
    # nu12 = 0.34, density 1.38 g/cm^3. Thermal expansion: W. D. Callister, "Materials
    # Science and Engineering", 7th ed., Wiley 2007, Table B.6 (aramid/epoxy, Vf = 0.6):
    # alpha1 = -4.0e-6 /K, alpha2 = 70e-6 /K.
    "aramid_epoxy": Material(
        E1=76_000.0,
        E2=5_500.0,
        G12=2_100.0,
        nu12=0.34,
        density=1380.0,
        alpha1=-4.0e-6,
        alpha2=70.0e-6,
        name="aramid_epoxy",
    ),
    # Cast epoxy resin (no fibers): isotropic, G12 = E / (2 (1 + nu)). Mid-range values of
    # P. K. Mallick, "Fiber-Reinforced Composites", 3rd ed., CRC 2007, Table 2.x (properties of
    # cast epoxy resin at 23 C): modulus 2.75-4.10 GPa, Poisson ratio 0.2-0.33, density
    # 1.2-1.3 g/cm^3, thermal expansion 50-80e-6 /K. Chosen: E = 3.5 GPa, nu = 0.33,
    # density 1250 kg/m^3, alpha = 65e-6 /K.
    "isotropic_resin": _isotropic(
        "isotropic_resin", E=3_500.0, nu=0.33, density=1250.0, alpha=65.0e-6
    ),
}


def resolve_material(spec) -> Material:
    """A :class:`Material` from a preset name, a mapping of the seven constants, or a model.

    ``spec`` may be a preset name (``"carbon_epoxy"``...), a :class:`Material`, a mapping with
    ``E1, E2, G12, nu12, density`` and optionally ``alpha1, alpha2`` (default 0), or any
    object with those attributes (e.g. the scene's pydantic custom material).
    """
    if isinstance(spec, Material):
        return spec
    if isinstance(spec, str):
        try:
            return PRESETS[spec]
        except KeyError:
            raise ValueError(
                f"unknown material preset {spec!r}; valid presets are: {', '.join(sorted(PRESETS))}"
            ) from None
    if not isinstance(spec, Mapping):
        if hasattr(spec, "model_dump"):
            spec = spec.model_dump()
        else:
            spec = {k: getattr(spec, k) for k in FIELDS if hasattr(spec, k)}
    missing = [k for k in ("E1", "E2", "G12", "nu12", "density") if k not in spec]
    if missing:
        raise ValueError(f"custom material is missing {', '.join(missing)}")
    vals = {k: float(spec.get(k, 0.0)) for k in FIELDS}
    return Material(**vals, name=str(spec.get("name", "custom")))
