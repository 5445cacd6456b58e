"""The grains' strength: the breakage criterion of Ciantia et al. (2015), as reconstructed
in ``../shared/reference/crushing.md`` (section 3: the form [R], the algebra [D]).

A grain breaks when the mean Hertz pressure of one of its contacts reaches its limit
strength sigma_lim::

    sigma_F = F_n / (pi a^2) = 4 E* / (3 pi) sqrt(delta / R*)  >=  sigma_lim
    <=>  delta / R* >= (3 pi sigma_lim / (4 E*))^2                  (the kernels' form)
    <=>  F_n >= F_lim = pi^3 sigma_lim^3 (3 R* / (4 E*))^2

with a = (3 F_n R* / (4 E*))^(1/3) the Hertz contact radius, R* and E* the contact's
effective radius and modulus (E* twice as large against a rigid body: walls, the block).
Each grain compares each of its contacts with its own sigma_lim. The size effect and the
variability [R]::

    sigma_lim = sigma_lim,0 (d / d_0)^(-size_exp) xi

so F_lim ~ d^(2 - 3 size_exp) (size_exp = 3/m in Ciantia's reading; 1/m if the nominal
strength F/d^2 is to scale as d^(-3/m)), and xi a random factor of mean 1, drawn for every
grain when it is made: normal with coefficient of variation ``variability`` (truncated at
0.05, redrawn below), or Weibull of modulus ``weibull_modulus`` (then F_lim/d^2 is Weibull
of modulus M/3).

The criterion is a stress: scaling every length (grains, d_0) by alpha leaves each decision
unchanged (crushing.md 3.4).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...errors import ParameterError, check_nonnegative, check_positive

#: The smallest normal factor xi kept (smaller draws are redrawn) [-]
XI_FLOOR = 0.05


@dataclass(frozen=True)
class GrainStrength:
    """The limit contact stress of the grains and its size effect and scatter.

    Parameters
    ----------
    sigma_lim0 : float
        Limit mean contact pressure of a grain of diameter ``d0`` [Pa] (of order GPa for
        quartz: crushing.md 6.3; ``math.inf``: unbreakable).
    d0 : float
        Reference diameter [m].
    size_exp : float
        sigma_lim ~ d^(-size_exp) [-] (3/m, m = 10: 0.3).
    variability : float
        Coefficient of variation of the normal factor xi [-] (0: every grain of one size
        alike).
    weibull_modulus : float, optional
        If given, xi is Weibull of this modulus M (mean 1) instead of normal [-].
    """

    sigma_lim0: float
    d0: float
    size_exp: float = 0.3
    variability: float = 0.3
    weibull_modulus: float | None = None

    def __post_init__(self):
        if not (self.sigma_lim0 > 0 and not math.isnan(self.sigma_lim0)):
            raise ParameterError(f"sigma_lim0 must be positive (inf: unbreakable), got "
                                 f"{self.sigma_lim0:g} [Pa]")
        check_positive("d0", self.d0, "m")
        check_nonnegative("size_exp", self.size_exp, "-")
        check_nonnegative("variability", self.variability, "-")
        if self.weibull_modulus is not None:
            check_positive("weibull_modulus", self.weibull_modulus, "-")

    def mean(self, diameter) -> np.ndarray:
        """sigma_lim,0 (d / d_0)^(-size_exp) [Pa] for ``diameter`` [m]."""
        return self.sigma_lim0 * (np.asarray(diameter, dtype=np.float64) / self.d0) ** (
            -self.size_exp)

    def factors(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """n random factors xi of mean 1 (module docstring) [-]."""
        if self.weibull_modulus is not None:
            m = self.weibull_modulus
            u = 1.0 - rng.uniform(0.0, 1.0, n)  # in (0, 1]
            return (-np.log(u)) ** (1.0 / m) / math.gamma(1.0 + 1.0 / m)
        xi = 1.0 + self.variability * rng.standard_normal(n)
        low = xi < XI_FLOOR
        while low.any():
            xi[low] = 1.0 + self.variability * rng.standard_normal(int(low.sum()))
            low = xi < XI_FLOOR
        return xi

    def draw(self, diameter, rng: np.random.Generator) -> np.ndarray:
        """The limit strengths sigma_lim of grains of ``diameter`` [m], one draw each [Pa]."""
        d = np.atleast_1d(np.asarray(diameter, dtype=np.float64))
        return self.mean(d) * self.factors(d.shape[0], rng)


def limit_force(sigma_lim, r_eff, e_star):
    """F_lim = pi^3 sigma_lim^3 (3 R* / (4 E*))^2 [N]: the normal force at which a contact of
    effective radius ``r_eff`` [m] and modulus ``e_star`` [Pa] reaches ``sigma_lim`` [Pa]."""
    return math.pi**3 * np.asarray(sigma_lim) ** 3 * (3.0 * np.asarray(r_eff)
                                                      / (4.0 * np.asarray(e_star))) ** 2


def overlap_threshold(sigma_lim, e_star):
    """(3 pi sigma_lim / (4 E*))^2 [-]: the delta/R* at which a contact of modulus
    ``e_star`` [Pa] reaches ``sigma_lim`` [Pa] (the kernels' form of the criterion)."""
    return (3.0 * math.pi * np.asarray(sigma_lim, dtype=np.float64)
            / (4.0 * np.asarray(e_star))) ** 2
