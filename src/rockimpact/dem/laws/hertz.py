"""The Hertz-Mindlin law (Mindlin 1949; Tsuji et al. 1992 damping; the EDEM/LIGGGHTS form)::

    S_n = 2 E* sqrt(R* delta),  S_t = 8 G* sqrt(R* delta)
    f_el = 4/3 E* sqrt(R*) delta^1.5,  c = 2 sqrt(5/6) beta sqrt(S m*)  (each direction)

(so c_n = coef delta^(1/4), which the slider's second-order dashpot integrates over the
step; unclipped, this damping gives exactly the restitution e that beta is set from:
1e-9 by an ODE solve, tests/test_contact_laws.py)

with the shared slider of :mod:`.slider`; 1/E* = (1 - nu_i^2)/E_i + (1 - nu_j^2)/E_j,
1/G* = 2(2 - nu_i)(1 + nu_i)/E_i + (same j); rigid partners (walls, the block) contribute
nothing to 1/E* and 1/G*.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from ... import constants
from ...errors import check_nonnegative, check_positive, check_range
from ...jit import DEM_OPTIONS
from ...roles import ContactLaw
from .linear import check_dashpot, check_restitution, dashpot_stability
from .slider import spring_dashpot_slider, spring_dashpot_slider_reference

# the law's parameter vector
ESTAR = 0  #: effective Young's modulus E* [Pa]
GSTAR = 1  #: effective shear modulus G* [Pa]
MU = 2  #: Coulomb friction coefficient [-]
BETA = 3  #: beta = -ln e / sqrt(pi^2 + ln^2 e) [-]
SECOND_ORDER = 4  #: 1: the second-order normal dashpot, 0: the half-step one
N_PARAMETERS = 5

TSUJI = 2.0 * math.sqrt(5.0 / 6.0)  #: Tsuji damping factor 2 sqrt(5/6)


@numba.njit(inline="always", **DEM_OPTIONS)
def hertz_force(delta, nx, ny, nz, vx, vy, vz, un, sx, sy, sz, r_eff, m_eff, P, dt):
    """One contact of overlap ``delta`` [m] (the law's :attr:`ContactLaw.force`; ``delta``
    <= 0: within half a step of touching, the dashpot alone)."""
    a = math.sqrt(r_eff * delta) if delta > 0.0 else 0.0
    kt = 8.0 * P[GSTAR] * a
    if P[BETA] > 0.0:
        # c_n = TSUJI beta sqrt(S_n m*) = coef delta^(1/4), S_n = 2 E* sqrt(R* delta)
        coef = TSUJI * P[BETA] * math.sqrt(2.0 * P[ESTAR] * math.sqrt(r_eff) * m_eff)
        ct = TSUJI * P[BETA] * math.sqrt(kt * m_eff)
    else:
        coef = 0.0
        ct = 0.0
    return spring_dashpot_slider((4.0 / 3.0) * P[ESTAR] * a * delta, delta, un, kt, coef,
                                 0.25, ct, P[MU], nx, ny, nz, vx, vy, vz, sx, sy, sz, dt,
                                 P[SECOND_ORDER] > 0.0)


@numba.njit(inline="always", **DEM_OPTIONS)
def hertz_energy(delta, sx, sy, sz, r_eff, P):
    """Elastic energy of one contact [J]: 8/15 E* sqrt(R* delta) delta^2 + S_t s.s / 2."""
    if delta <= 0.0:
        return 0.0
    a = math.sqrt(r_eff * delta)
    return (8.0 / 15.0) * P[ESTAR] * a * delta * delta + 4.0 * P[GSTAR] * a * (
        sx * sx + sy * sy + sz * sz)


def hertz_force_reference(delta, n, v, un, s, r_eff, m_eff, P, dt):
    """NumPy twin of :func:`hertz_force`, vectorised over contacts."""
    a = np.sqrt(r_eff * np.maximum(delta, 0.0))
    kt = 8.0 * P[GSTAR] * a
    coef = TSUJI * P[BETA] * np.sqrt(2.0 * P[ESTAR] * np.sqrt(r_eff) * m_eff)
    ct = TSUJI * P[BETA] * np.sqrt(kt * m_eff)
    return spring_dashpot_slider_reference((4.0 / 3.0) * P[ESTAR] * a * delta, delta, un, kt,
                                           coef, 0.25, ct, P[MU], n, v, s, dt,
                                           P[SECOND_ORDER] > 0)


def hertz_energy_reference(delta, s, r_eff, P):
    """NumPy twin of :func:`hertz_energy`, summed over contacts (delta <= 0 counts zero)."""
    d = np.maximum(delta, 0.0)
    a = np.sqrt(r_eff * d)
    e = (8.0 / 15.0) * P[ESTAR] * a * d**2 + 4.0 * P[GSTAR] * a * np.einsum("ij,ij->i", s, s)
    return float(np.sum(np.where(delta > 0, e, 0.0)))


@dataclass(frozen=True)
class HertzMindlin(ContactLaw):
    """Hertz normal force, Mindlin tangential stiffness with a Coulomb cap, Tsuji-type
    damping (module docstring).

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
    dashpot : {"second-order", "half-step"}
        The normal dashpot's scheme (:class:`~.linear.LinearCoulomb`).
    """

    young: float
    poisson: float
    friction: float = constants.FRICTION
    restitution: float = 1.0
    dashpot: str = "second-order"

    force = staticmethod(hertz_force)
    force_reference = staticmethod(hertz_force_reference)
    energy = staticmethod(hertz_energy)
    energy_reference = staticmethod(hertz_energy_reference)

    def __post_init__(self):
        check_positive("young", self.young, "Pa")
        check_range("poisson", self.poisson, -1.0, 0.5, "-", closed=False)
        check_nonnegative("friction", self.friction, "-")
        check_restitution(self.restitution)
        check_dashpot(self.dashpot)

    def effective_moduli(self, partner: str = "grain") -> tuple[float, float]:
        """(E*, G*) [Pa] against another grain or a rigid body."""
        e_inv = (1.0 - self.poisson**2) / self.young
        g_inv = 2.0 * (2.0 - self.poisson) * (1.0 + self.poisson) / self.young
        factor = 2.0 if partner == "grain" else 1.0
        return 1.0 / (factor * e_inv), 1.0 / (factor * g_inv)

    def kernel_parameters(self, partner: str = "grain") -> np.ndarray:
        P = np.zeros(N_PARAMETERS)
        P[MU] = self.friction
        if self.restitution < 1.0:
            le = math.log(self.restitution)
            P[BETA] = -le / math.sqrt(le**2 + math.pi**2)
        P[SECOND_ORDER] = float(self.dashpot == "second-order")
        P[ESTAR], P[GSTAR] = self.effective_moduli(partner)
        return P

    def needs_effective_mass(self) -> bool:
        return self.restitution < 1.0

    def has_dashpots(self) -> bool:
        """Second-order dashpots, which read the predicted velocities."""
        return self.restitution < 1.0 and self.dashpot == "second-order"

    def damps_near_touch(self) -> bool:
        """With second-order dashpots, contacts within half a step of touching get their
        impulse (:mod:`.slider`)."""
        return self.has_dashpots()

    def critical_time_step(self, radius_min: float, mass_min: float) -> float:
        """Rayleigh time of the lightest grain (radius ``radius_min`` [m], mass ``mass_min``
        [kg]), pi r sqrt(rho/G) / (0.1631 nu + 0.8766) [s], rho = m / (4/3 pi r^3) (EDEM
        practice: use 0.2-0.4 of it), times the dashpot's factor
        :func:`~.linear.dashpot_stability` at the contact's damping ratio
        zeta = c_n / (2 sqrt(S_n m*)) = sqrt(5/6) beta."""
        g = self.young / (2.0 * (1.0 + self.poisson))
        density = mass_min / (4.0 / 3.0 * math.pi * radius_min**3)
        rayleigh = math.pi * radius_min * math.sqrt(density / g) / (0.1631 * self.poisson + 0.8766)
        zeta = 0.5 * TSUJI * self.kernel_parameters()[BETA]
        return rayleigh * dashpot_stability(zeta, self.dashpot)

    def __str__(self) -> str:
        dashpot = "" if self.dashpot == "second-order" else f", {self.dashpot} dashpot"
        return (f"HertzMindlin(E={self.young:g} Pa, nu={self.poisson:g}, mu={self.friction:g}, "
                f"e={self.restitution:g}{dashpot})")
