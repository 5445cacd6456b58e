"""Materials: SI parameters checked at construction, derived constants as methods.

Conventions (docs/notation.rst): E Young's modulus, nu Poisson's ratio, rho density,
lambda and G (= mu_L) the Lame constants, c_p and c_s the P and S wave speeds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from . import constants
from .errors import check_positive, check_range


@dataclass(frozen=True)
class ElasticMaterial:
    """An isotropic linear elastic continuum (the far field, a rigid-body's rock).

    Parameters
    ----------
    young : float
        Young's modulus E [Pa].
    poisson : float
        Poisson's ratio nu, in (-1, 0.5) [-].
    density : float
        Mass density rho [kg/m3].
    """

    young: float
    poisson: float
    density: float

    def __post_init__(self):
        check_positive("young", self.young, "Pa")
        check_range("poisson", self.poisson, -1.0, 0.5, "-", closed=False)
        check_positive("density", self.density, "kg/m3")

    @property
    def shear_modulus(self) -> float:
        """G = E / (2 (1 + nu)) [Pa]."""
        return self.young / (2.0 * (1.0 + self.poisson))

    @property
    def lame_lambda(self) -> float:
        """lambda = E nu / ((1 + nu)(1 - 2 nu)) [Pa]."""
        nu = self.poisson
        return self.young * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))

    @property
    def p_wave_modulus(self) -> float:
        """M = lambda + 2 G = E (1 - nu) / ((1 + nu)(1 - 2 nu)) [Pa]."""
        return self.lame_lambda + 2.0 * self.shear_modulus

    @property
    def p_wave_speed(self) -> float:
        """c_p = sqrt(M / rho) [m/s]."""
        return math.sqrt(self.p_wave_modulus / self.density)

    @property
    def s_wave_speed(self) -> float:
        """c_s = sqrt(G / rho) [m/s]."""
        return math.sqrt(self.shear_modulus / self.density)

    @classmethod
    def from_p_wave_speed(cls, speed: float, poisson: float, density: float) -> "ElasticMaterial":
        """The material with P-wave speed ``speed`` [m/s].

        E = rho c_p^2 (1 + nu)(1 - 2 nu) / (1 - nu); the source paper prints the factor
        rho as 1/rho, a typo (docs/notes/validation.md).
        """
        check_positive("speed", speed, "m/s")
        nu = poisson
        return cls(density * speed**2 * (1 + nu) * (1 - 2 * nu) / (1 - nu), poisson, density)


@dataclass(frozen=True)
class GrainMaterial:
    """The solid of the grains.

    Parameters
    ----------
    density : float
        Solid density rho_s [kg/m3] (the paper: 2690).
    young : float
        Young's modulus of the grain solid [Pa]; used by Hertz-Mindlin contacts only.
    poisson : float
        Poisson's ratio of the grain solid [-]; used by Hertz-Mindlin contacts only.
    """

    density: float = constants.GRAIN_DENSITY
    young: float = 70e9
    poisson: float = 0.25

    def __post_init__(self):
        check_positive("density", self.density, "kg/m3")
        check_positive("young", self.young, "Pa")
        check_range("poisson", self.poisson, -1.0, 0.5, "-", closed=False)

    def sphere_mass(self, radius):
        """Mass of spheres of ``radius`` [m]: 4/3 pi r^3 rho_s [kg]."""
        return 4.0 / 3.0 * math.pi * radius**3 * self.density
