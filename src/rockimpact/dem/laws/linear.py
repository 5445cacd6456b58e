"""The linear Coulomb law (Cundall & Strack 1979): a linear normal spring, a linear
tangential spring with a Coulomb slider, optional viscous dashpots.

Stiffness: either a constant k_n [N/m], or the paper's size-scaled rule ``kn_over_d`` =
K_n/D [Pa] (Calvetti 2008: keep K_n/D50 constant when D50 changes). Each body acts as a
spring 2 (K_n/D) D_i, two in series, so that

    k_n = 2 (K_n/D) D_i D_j / (D_i + D_j) = 4 (K_n/D) R*,   R* = r_i r_j / (r_i + r_j)

(the series-spring convention of YADE's FrictMat). Two equal grains of diameter D get
(K_n/D) D; a grain against a rigid wall (R* = r) gets 2 (K_n/D) D; a grain of D = 0.09 m
against the paper's block (R = 0.45 m) gets 1.82 (K_n/D) D. Then::

    k_t = (k_t/k_n) k_n,   f_el = k_n delta,   c = 2 zeta sqrt(k m*)  (each direction)

and the shared slider of :mod:`.slider`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from ... import constants
from ...errors import ParameterError, check_nonnegative, check_positive, check_range
from ...jit import DEM_OPTIONS
from ...roles import ContactLaw
from .slider import spring_dashpot_slider, spring_dashpot_slider_reference

# the law's parameter vector
KN = 0  #: constant normal stiffness [N/m] (0 with the scaled rule)
KAPPA = 1  #: K_n/D [Pa]; > 0 selects k_n = 4 kappa R*
KT_RATIO = 2  #: k_t / k_n [-]
MU = 3  #: Coulomb friction coefficient [-]
ZETA = 4  #: damping ratio zeta of both dashpots [-]
SECOND_ORDER = 5  #: 1: the second-order normal dashpot, 0: the half-step one
N_PARAMETERS = 6


@numba.njit(inline="always", **DEM_OPTIONS)
def linear_force(delta, nx, ny, nz, vx, vy, vz, un, sx, sy, sz, r_eff, m_eff, P, dt):
    """One contact of overlap ``delta`` > 0 [m] (the law's :attr:`ContactLaw.force`)."""
    if P[KAPPA] > 0.0:
        kn = 4.0 * P[KAPPA] * r_eff
    else:
        kn = P[KN]
    kt = P[KT_RATIO] * kn
    if P[ZETA] > 0.0:
        cn = 2.0 * P[ZETA] * math.sqrt(kn * m_eff)
        ct = 2.0 * P[ZETA] * math.sqrt(kt * m_eff)
    else:
        cn = 0.0
        ct = 0.0
    f_el = kn * delta if delta > 0.0 else 0.0
    return spring_dashpot_slider(f_el, delta, un, kt, cn, 0.0, ct, P[MU], nx, ny, nz,
                                 vx, vy, vz, sx, sy, sz, dt, P[SECOND_ORDER] > 0.0)


@numba.njit(inline="always", **DEM_OPTIONS)
def linear_energy(delta, sx, sy, sz, r_eff, P):
    """Elastic energy of one contact [J]: k_n delta^2 / 2 + k_t s.s / 2."""
    if delta <= 0.0:
        return 0.0
    kn = 4.0 * P[KAPPA] * r_eff if P[KAPPA] > 0.0 else P[KN]
    return 0.5 * kn * delta * delta + 0.5 * P[KT_RATIO] * kn * (sx * sx + sy * sy + sz * sz)


def _stiffness(r_eff, P):
    return 4.0 * P[KAPPA] * r_eff if P[KAPPA] > 0 else np.full_like(r_eff, P[KN])


def linear_force_reference(delta, n, v, un, s, r_eff, m_eff, P, dt):
    """NumPy twin of :func:`linear_force`, vectorised over contacts."""
    kn = _stiffness(r_eff, P)
    kt = P[KT_RATIO] * kn
    cn = 2.0 * P[ZETA] * np.sqrt(kn * m_eff)
    ct = 2.0 * P[ZETA] * np.sqrt(kt * m_eff)
    return spring_dashpot_slider_reference(kn * np.maximum(delta, 0.0), delta, un, kt, cn,
                                           0.0, ct, P[MU], n, v, s, dt, P[SECOND_ORDER] > 0)


def linear_energy_reference(delta, s, r_eff, P):
    """NumPy twin of :func:`linear_energy`, summed over contacts (delta <= 0 counts zero)."""
    d = np.maximum(delta, 0.0)
    kn = _stiffness(np.asarray(r_eff, dtype=float) * np.ones_like(d), P)
    e = 0.5 * kn * d**2 + 0.5 * P[KT_RATIO] * kn * np.einsum("ij,ij->i", s, s)
    return float(np.sum(np.where(delta > 0, e, 0.0)))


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


#: The normal dashpots a law offers (:mod:`.slider`): second order (the default), or the
#: half-step one (first order, more stable: a device's, a pluviation's).
DASHPOTS = ("second-order", "half-step")


def check_dashpot(dashpot: str) -> None:
    if dashpot not in DASHPOTS:
        raise ParameterError(f"dashpot must be one of {list(DASHPOTS)}, got {dashpot!r}")


def dashpot_stability(zeta: float, dashpot: str = "second-order") -> float:
    """The fraction of the undamped stable step [-] that a contact of damping ratio
    ``zeta`` keeps: sqrt(1 + 4 zeta^2) - 2 zeta under the slider's second-order dashpot,
    sqrt(1 + zeta^2) - zeta (Belytschko) under the half-step one. For the second-order one
    the step's amplification matrix (state x, v, F) has the characteristic polynomial
    -lam^3 + lam^2 (2 - w^2 - 3 w zeta) + lam (4 w zeta - 1) - w zeta, w = omega dt, whose
    root lam = -1 lies at w = 2 (sqrt(1 + 4 zeta^2) - 2 zeta) (tests/test_contact_laws.py
    runs both sides of it, for both dashpots)."""
    k = 2.0 if dashpot == "second-order" else 1.0
    return math.sqrt(1.0 + k * k * zeta * zeta) - k * zeta


def check_restitution(restitution: float) -> None:
    """A restitution in (0, 1] [-], with a message that names it."""
    check_range("restitution", restitution, 0.0, 1.0, "-")
    if restitution == 0.0:
        raise ParameterError(f"restitution must be > 0, got {restitution:g} [-] "
                             "(0 would need an infinite dashpot)")


@dataclass(frozen=True)
class LinearCoulomb(ContactLaw):
    """Linear spring in the normal direction, linear spring with a Coulomb slider in the
    tangential one (Cundall & Strack 1979), optional viscous dashpots (module docstring).

    Parameters
    ----------
    kn : float, optional
        Constant normal stiffness [N/m]. Give this or ``kn_over_d``.
    kn_over_d : float, optional
        K_n/D, the size-scaled stiffness [Pa] (the paper: 90e6).
    kt_ratio : float
        k_t / k_n [-] (the paper: 0.25).
    friction : float
        Coulomb coefficient mu [-] (the paper: 0.35).
    restitution : float
        Normal restitution e set by dashpots, 1 for none (the paper's choice) [-].
    dashpot : {"second-order", "half-step"}
        The normal dashpot's scheme (:mod:`.slider`): second order (e within 0.5 % at the
        default step), or the half-step one, first order but more stable and cheaper, for
        dashpots that are only a device.
    """

    kn: float | None = None
    kn_over_d: float | None = None
    kt_ratio: float = constants.KT_RATIO
    friction: float = constants.FRICTION
    restitution: float = 1.0
    dashpot: str = "second-order"

    force = staticmethod(linear_force)
    force_reference = staticmethod(linear_force_reference)
    energy = staticmethod(linear_energy)
    energy_reference = staticmethod(linear_energy_reference)

    def __post_init__(self):
        if (self.kn is None) == (self.kn_over_d is None):
            raise ParameterError("LinearCoulomb takes exactly one of kn [N/m] or kn_over_d [Pa]")
        if self.kn is not None:
            check_positive("kn", self.kn, "N/m")
        else:
            check_positive("kn_over_d", self.kn_over_d, "Pa")
        check_nonnegative("kt_ratio", self.kt_ratio, "-")
        check_nonnegative("friction", self.friction, "-")
        check_restitution(self.restitution)
        check_dashpot(self.dashpot)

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
        P = np.zeros(N_PARAMETERS)
        P[KN] = self.kn or 0.0
        P[KAPPA] = self.kn_over_d or 0.0
        P[KT_RATIO] = self.kt_ratio
        P[MU] = self.friction
        P[ZETA] = self.damping
        P[SECOND_ORDER] = float(self.dashpot == "second-order")
        return P

    def needs_effective_radius(self) -> bool:
        return self.kn_over_d is not None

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
        """t_crit = sqrt(m_min / k_n,max) (sqrt(1 + 4 zeta^2) - 2 zeta) [s], k_n,max the
        stiffest contact of the lightest grain (against a rigid wall in the scaled rule);
        the factor is the dashpots' (:func:`dashpot_stability`).

        Time steps are chosen as a fraction of it (dem_performance.md: 0.1-0.2; a single
        undamped contact is stable up to 2 sqrt(m*/k), i.e. 1.41 t_crit for a grain pair);
        ``benchmarks/dem_stability.py`` measures where a dense bed breaks.
        """
        k = float(self.normal_stiffness(radius_min))
        return math.sqrt(mass_min / k) * dashpot_stability(self.damping, self.dashpot)

    def __str__(self) -> str:
        k = f"kn={self.kn:g} N/m" if self.kn is not None else f"kn/D={self.kn_over_d:g} Pa"
        dashpot = "" if self.dashpot == "second-order" else f", {self.dashpot} dashpot"
        return (f"LinearCoulomb({k}, kt/kn={self.kt_ratio:g}, mu={self.friction:g}, "
                f"e={self.restitution:g}{dashpot})")
