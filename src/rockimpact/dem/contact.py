"""Contact laws: parameter objects that configure the kernels' law (dem/kernels.py).

Stiffness of the linear law
---------------------------
Either a constant k_n [N/m], or the paper's size-scaled rule ``kn_over_d`` = K_n/D [Pa]
(Calvetti 2008: keep K_n/D50 constant when D50 changes). Each body acts as a spring
2 (K_n/D) D_i, two in series, so that

    k_n = 2 (K_n/D) D_i D_j / (D_i + D_j) = 4 (K_n/D) R*,   R* = r_i r_j / (r_i + r_j)

(the series-spring convention of YADE's FrictMat). Two equal grains of diameter D get
(K_n/D) D; a grain against a rigid wall (R* = r) gets 2 (K_n/D) D; a grain of D = 0.09 m
against the paper's block (R = 0.45 m) gets 1.82 (K_n/D) D.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError, check_nonnegative, check_positive, check_range
from ..roles import ContactLaw
from . import kernels as lc


def damping_ratio(restitution: float) -> float:
    """Damping ratio zeta of a linear spring-dashpot giving restitution ``restitution``:
    zeta = -ln e / sqrt(pi^2 + ln^2 e) [-]."""
    check_range("restitution", restitution, 0.0, 1.0, "-", closed=True)
    if restitution == 0.0:
        raise ParameterError("restitution must be > 0 (e = 0 needs infinite damping) [-]")
    le = math.log(restitution)
    return -le / math.sqrt(math.pi**2 + le**2)


def restitution_from_damping(zeta: float) -> float:
    """e = exp(-pi zeta / sqrt(1 - zeta^2)) for zeta < 1 [-]."""
    return math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta**2))


@dataclass(frozen=True)
class LinearCoulomb(ContactLaw):
    """Linear spring in the normal direction, linear spring with a Coulomb slider in the
    tangential one (Cundall & Strack 1979), optional viscous dashpots.

    Parameters
    ----------
    kn : float, optional
        Constant normal stiffness [N/m]. Give this or ``kn_over_d``.
    kn_over_d : float, optional
        K_n/D, the size-scaled stiffness [Pa] (the paper: 90e6); see the module docstring.
    kt_ratio : float
        k_t / k_n [-] (the paper: 0.25).
    friction : float
        Coulomb coefficient mu [-] (the paper: 0.35).
    restitution : float
        Normal restitution e set by dashpots, 1 for none (the paper's choice) [-].
    """

    kn: float | None = None
    kn_over_d: float | None = None
    kt_ratio: float = 0.25
    friction: float = 0.35
    restitution: float = 1.0

    def __post_init__(self):
        if (self.kn is None) == (self.kn_over_d is None):
            raise ParameterError("LinearCoulomb takes exactly one of kn [N/m] or kn_over_d [Pa]")
        if self.kn is not None:
            check_positive("kn", self.kn, "N/m")
        else:
            check_positive("kn_over_d", self.kn_over_d, "Pa")
        check_nonnegative("kt_ratio", self.kt_ratio, "-")
        check_nonnegative("friction", self.friction, "-")
        check_range("restitution", self.restitution, 0.0, 1.0, "-")
        if self.restitution == 0.0:
            raise ParameterError(f"restitution must be > 0, got {self.restitution:g} [-] "
                                 "(0 would need an infinite dashpot)")

    @property
    def damping(self) -> float:
        """Damping ratio zeta of both dashpots [-]."""
        return 0.0 if self.restitution == 1.0 else damping_ratio(self.restitution)

    def normal_stiffness(self, r_eff):
        """k_n [N/m] of a contact with effective radius ``r_eff`` [m]."""
        if self.kn is not None:
            return np.full_like(np.asarray(r_eff, dtype=float), self.kn)
        return 4.0 * self.kn_over_d * np.asarray(r_eff, dtype=float)

    def kernel_parameters(self, partner: str = "grain") -> np.ndarray:
        P = np.zeros(lc.N_PARAMS)
        P[lc.P_MODEL] = lc.MODEL_LINEAR
        P[lc.P_KN] = self.kn or 0.0
        P[lc.P_KAPPA] = self.kn_over_d or 0.0
        P[lc.P_KT_RATIO] = self.kt_ratio
        P[lc.P_MU] = self.friction
        P[lc.P_DAMP] = self.damping
        return P

    def critical_time_step(self, radius_min: float, mass_min: float) -> float:
        """t_crit = sqrt(m_min / k_n,max) [s], k_n,max the stiffest contact of the lightest
        grain (against a rigid wall in the scaled rule).

        Time steps are chosen as a fraction of it (dem_performance.md: 0.1-0.2; a single
        undamped contact is stable up to 2 sqrt(m*/k), i.e. 1.41 t_crit for a grain pair);
        ``benchmarks/dem_stability.py`` measures where a dense bed breaks.
        """
        k = float(self.normal_stiffness(radius_min))
        return math.sqrt(mass_min / k)

    def __str__(self) -> str:
        k = f"kn={self.kn:g} N/m" if self.kn is not None else f"kn/D={self.kn_over_d:g} Pa"
        return f"LinearCoulomb({k}, kt/kn={self.kt_ratio:g}, mu={self.friction:g}, e={self.restitution:g})"


@dataclass(frozen=True)
class HertzMindlin(ContactLaw):
    """Hertz normal force, Mindlin tangential stiffness with a Coulomb cap, Tsuji-type
    damping (the EDEM/LIGGGHTS form).

    f_n = 4/3 E* sqrt(R*) delta^(3/2); S_t = 8 G* sqrt(R* delta);
    1/E* = (1 - nu_i^2)/E_i + (1 - nu_j^2)/E_j, 1/G* = 2(2 - nu_i)(1 + nu_i)/E_i + (same j);
    rigid partners (walls, the block) contribute nothing to 1/E* and 1/G*.

    Parameters
    ----------
    young : float
        Young's modulus of the grain solid E [Pa].
    poisson : float
        Poisson's ratio nu in (-1, 0.5) [-].
    friction : float
        Coulomb coefficient mu [-].
    restitution : float
        Normal restitution e, 1 for none [-].
    """

    young: float
    poisson: float
    friction: float = 0.35
    restitution: float = 1.0

    def __post_init__(self):
        check_positive("young", self.young, "Pa")
        check_range("poisson", self.poisson, -1.0, 0.5, "-", closed=False)
        check_nonnegative("friction", self.friction, "-")
        check_range("restitution", self.restitution, 0.0, 1.0, "-")
        if self.restitution == 0.0:
            raise ParameterError("restitution must be > 0 [-]")

    def effective_moduli(self, partner: str = "grain") -> tuple[float, float]:
        """(E*, G*) [Pa] against another grain or a rigid body."""
        e_inv = (1.0 - self.poisson**2) / self.young
        g_inv = 2.0 * (2.0 - self.poisson) * (1.0 + self.poisson) / self.young
        factor = 2.0 if partner == "grain" else 1.0
        return 1.0 / (factor * e_inv), 1.0 / (factor * g_inv)

    def kernel_parameters(self, partner: str = "grain") -> np.ndarray:
        P = np.zeros(lc.N_PARAMS)
        P[lc.P_MODEL] = lc.MODEL_HERTZ
        P[lc.P_MU] = self.friction
        if self.restitution < 1.0:
            le = math.log(self.restitution)
            P[lc.P_DAMP] = -le / math.sqrt(le**2 + math.pi**2)
        P[lc.P_ESTAR], P[lc.P_GSTAR] = self.effective_moduli(partner)
        return P

    def critical_time_step(self, radius_min: float, mass_min: float) -> float:
        """Rayleigh time of the lightest grain (radius ``radius_min`` [m], mass ``mass_min``
        [kg]), pi r sqrt(rho/G) / (0.1631 nu + 0.8766) [s], rho = m / (4/3 pi r^3) (EDEM
        practice: use 0.2-0.4 of it)."""
        g = self.young / (2.0 * (1.0 + self.poisson))
        density = mass_min / (4.0 / 3.0 * math.pi * radius_min**3)
        return math.pi * radius_min * math.sqrt(density / g) / (0.1631 * self.poisson + 0.8766)

    def __str__(self) -> str:
        return (f"HertzMindlin(E={self.young:g} Pa, nu={self.poisson:g}, mu={self.friction:g}, "
                f"e={self.restitution:g})")
