"""BIMPAM's inputs: the 18 constitutive parameters (seed paper Table 4), the open choices of
the reconstruction (docs/notes/bimpam.md §6) as named options, the block and the launch.

SI units and radians throughout; :meth:`BIMPAMParameters.from_table` takes Table 4's units
(kN/m3, degrees, percent).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from .. import constants
from ..errors import ParameterError, check_nonnegative, check_positive, check_range
from . import constitutive as K

G = constants.GRAVITY  # [m/s2]


#: The units of Table 4 where they differ from SI radians: what ``from_table`` reads.
TABLE_UNITS = {"gamma": "kN/m3", "phi": "deg", "delta": "deg", "Dr0": "%"}


@dataclass(frozen=True)
class BIMPAMParameters:
    """The 18 parameters of BIMPAM, defaults from the seed paper's Table 4.

    Attributes
    ----------
    gamma : float
        Unit weight of the stratum gamma [N/m3] (17.2 kN/m3).
    phi : float
        Critical-state friction angle phi' [rad] (35 deg).
    Dr0 : float
        Initial relative density [-] (0.90).
    k_E, n_E : float
        Janbu modulus number and exponent [-]: E = k_E p_a (p'/p_a)^n_E (1200, 0.4).
    nu : float
        Poisson's ratio of the far field [-] (0.25).
    eta_N, eta_T, eta_R : float
        Radiation-damping coefficients [-]: C = eta K a / V_s (0.85, 0, 0).
    beta : float
        Shape exponent of the Nova-Montrasio yield family [-] (0.9).
    delta : float
        Friction angle of the yield cone [rad], mu = tan(delta) (30 deg).
    psi : float
        Moment coefficient of the yield cone [-] (0.33).
    alpha_vt, alpha_vr : float
        Hardening weights of the tangential slip and of B times the rotation [-]
        (2.53, 0.1).
    gamma_v : float
        Perzyna fluidity of the exponential branch [1/s] (9.1).
    c_v : float
        Fluidity of the linear branch [1/s] (2).
    Delta1, Delta2 : float
        Steepness and threshold of the exponential branch [-] (5, 0.8).
    """

    gamma: float = 17.2e3
    phi: float = math.radians(35.0)
    Dr0: float = 0.90
    k_E: float = 1200.0
    n_E: float = 0.4
    nu: float = 0.25
    eta_N: float = 0.85
    eta_T: float = 0.0
    eta_R: float = 0.0
    beta: float = 0.9
    delta: float = math.radians(30.0)
    psi: float = 0.33
    alpha_vt: float = 2.53
    alpha_vr: float = 0.1
    gamma_v: float = 9.1
    c_v: float = 2.0
    Delta1: float = 5.0
    Delta2: float = 0.8

    def __post_init__(self):
        check_positive("gamma (unit weight)", self.gamma, "N/m3")
        check_range("phi (critical-state friction angle)", self.phi, 0.0, math.pi / 2, "rad",
                    closed=False)
        check_range("Dr0 (relative density)", self.Dr0, 0.0, 1.0, "-")
        check_positive("k_E (Janbu modulus number)", self.k_E, "-")
        check_range("n_E (Janbu exponent)", self.n_E, 0.0, 1.0, "-")
        check_range("nu (Poisson's ratio)", self.nu, 0.0, 0.5, "-", closed=False)
        for name in ("eta_N", "eta_T", "eta_R", "alpha_vt", "alpha_vr", "Delta1", "Delta2"):
            check_nonnegative(name, getattr(self, name), "-")
        check_nonnegative("c_v (fluidity)", self.c_v, "1/s")
        check_range("beta (yield-shape exponent)", self.beta, 0.5, 2.0, "-")
        check_range("delta (cone friction angle)", self.delta, 0.0, math.pi / 2, "rad",
                    closed=False)
        check_positive("psi (moment coefficient)", self.psi, "-")
        check_positive("gamma_v (fluidity)", self.gamma_v, "1/s")

    @classmethod
    def from_table(cls, **values) -> "BIMPAMParameters":
        """Parameters given in Table 4's units: gamma [kN/m3], phi and delta [deg], Dr0 [%];
        the others as in the class."""
        scale = {"gamma": 1e3, "phi": math.pi / 180, "delta": math.pi / 180, "Dr0": 0.01}
        try:
            return cls(**{k: v * scale.get(k, 1.0) for k, v in values.items()})
        except ParameterError as e:  # say it again in the units the values were given in
            name = str(e).split()[0]
            if name in scale and name in values:
                raise ParameterError(f"{e}; as given in Table 4's units: {name} = "
                                     f"{values[name]:g} [{TABLE_UNITS[name]}]") from None
            raise

    def as_table(self) -> dict:
        """The parameters in Table 4's units (inverse of :meth:`from_table`, units in
        :data:`TABLE_UNITS` where they differ from the class's)."""
        scale = {"gamma": 1e-3, "phi": 180 / math.pi, "delta": 180 / math.pi, "Dr0": 100.0}
        return {k: v * scale.get(k, 1.0) for k, v in asdict(self).items()}

    def replace(self, **changes) -> "BIMPAMParameters":
        """A copy with ``changes`` (validated)."""
        return type(self)(**{**asdict(self), **changes})


#: The open choices of the reconstruction (docs/notes/bimpam.md §6): option -> allowed values, the
#: first being the spec's default.
CHOICES = {
    "nucleus": ("G1", "G2"),                       # §6.1 viscous nucleus
    "length": ("radius", "footprint"),             # §6.2 Perzyna length L = R or B
    "confinement": ("contact", "geostatic"),       # §6.3 p' in the Janbu modulus
    "capacity_angle": ("bolton", "critical"),      # §6.4 phi_M of V_M (Dr0's route)
    "hardening": ("exponential", "ploughing"),     # §6.5 closure of rho_c
    "potential": ("associated", "no_dilatancy"),   # §6.6 plastic potential
    "sliding": ("tangential", "strict"),           # §6.7 what sliding inhibits
    "slide_test": ("return", "trial"),             # §6.7 when sliding starts
    "direction": ("implicit", "explicit"),         # §6.13 flow direction of the update
    "dashpot": ("series", "parallel"),             # §6.9 dashpot placement
    "footprint": ("geometric", "hertz"),           # §6.10 footprint radius
    "lever": ("centre", "cap_centroid"),           # §6.11 lever arm R - u or R - u/2
}
_OPTION_SLOTS = {"nucleus": K.P_NUCLEUS, "length": K.P_LENGTH, "confinement": K.P_CONFINE,
                 "hardening": K.P_HARDEN, "potential": K.P_POTENTIAL, "sliding": K.P_SLIDING,
                 "dashpot": K.P_DASHPOT, "footprint": K.P_FOOTPRINT, "lever": K.P_LEVER,
                 "slide_test": K.P_SLIDE_TEST, "direction": K.P_DIRECTION}


_OPTION_UNITS = {"p_a": "Pa", "p_ref": "Pa", "p_min": "Pa", "rest_speed": "m/s",
                 "rest_time": "s"}


@dataclass(frozen=True)
class BIMPAMOptions:
    """The reconstruction's open choices (docs/notes/bimpam.md §6; see :data:`CHOICES`, defaults
    first) and the constants it fixed that Table 4 does not hold.

    Attributes
    ----------
    nucleus, length, confinement, capacity_angle, hardening, potential, sliding, slide_test,
    direction, dashpot, footprint, lever : str
        One of :data:`CHOICES` each.
    unloading_stiffness : float
        Ratio of unloading to loading normal stiffness [-] (§6 item 12; 1 = same law).
    tip_rounding : float
        r0 of the rounded tip r_e = sqrt(r^2 + r0^2) - r0 of the yield family, r = sqrt(h^2 +
        m^2)/xi [-] (0.01; 0 is the Nova-Montrasio family itself, whose corner at h = m = 0
        makes the implicit update fall back to frozen directions near the tip).
    p_a : float
        Reference pressure of Janbu's law [Pa] (100 kPa).
    K0 : float
        Earth-pressure coefficient of the geostatic floor of p' [-] (0.9, the DEM's).
    p_ref : float
        Mean stress of Bolton's dilatancy index [Pa] (400 kPa).
    b_min_ratio : float
        Smallest footprint width over the block radius [-] (0.2).
    p_min : float
        Floor of the confining pressure [Pa] (1 kPa).
    rho_c_min : float
        Floor of the hardening variable rho_c [-] (1e-3; rho_c = 0 at first contact).
    newton_tolerance : float
        Newton tolerance relative to the norm of the trial force [-] (1e-9).
    dt_safety : float
        Fraction of the shortest period allowed as step [-] (0.05).
    rest_speed, rest_time : float
        The block is at rest when slower than rest_speed [m/s] for rest_time [s]
        (1 mm/s, 5 ms).
    """

    nucleus: str = "G1"
    length: str = "radius"
    confinement: str = "contact"
    capacity_angle: str = "bolton"
    hardening: str = "exponential"
    potential: str = "associated"
    sliding: str = "tangential"
    slide_test: str = "return"
    direction: str = "implicit"
    dashpot: str = "series"
    footprint: str = "geometric"
    lever: str = "centre"
    unloading_stiffness: float = 1.0
    tip_rounding: float = 0.01
    p_a: float = 100e3
    K0: float = 0.9
    p_ref: float = 400e3
    b_min_ratio: float = 0.2
    p_min: float = 1e3
    rho_c_min: float = 1e-3
    newton_tolerance: float = 1e-9
    dt_safety: float = 0.05
    rest_speed: float = 1e-3
    rest_time: float = 5e-3

    def __post_init__(self):
        for name, allowed in CHOICES.items():
            value = getattr(self, name)
            if value not in allowed:
                raise ParameterError(f"option {name} must be one of {allowed}, got {value!r}")
        for f in fields(self):
            if f.name not in CHOICES and f.name != "tip_rounding":
                check_positive(f.name, getattr(self, f.name), _OPTION_UNITS.get(f.name, "-"))
        check_range("tip_rounding", self.tip_rounding, 0.0, 0.5, "-")
        check_range("rho_c_min", self.rho_c_min, 0.0, 1.0, "-", closed=False)
        check_range("dt_safety", self.dt_safety, 0.0, 0.5, "-")

    def replace(self, **changes) -> "BIMPAMOptions":
        """A copy with ``changes`` (validated)."""
        return type(self)(**{**asdict(self), **changes})


def mobilised_friction(params: BIMPAMParameters, options: BIMPAMOptions) -> float:
    """phi_M [rad] of the bearing capacity (spec §2.5): phi' + 3 deg I_R with Bolton's
    I_R = clip(Dr0 (10 - ln p'_ref[kPa]) - 1, 0, 4), or phi' (option capacity_angle)."""
    if options.capacity_angle == "critical":
        return params.phi
    i_r = min(max(params.Dr0 * (10.0 - math.log(options.p_ref / 1e3)) - 1.0, 0.0), 4.0)
    return params.phi + math.radians(3.0) * i_r


def parameter_vector(params: BIMPAMParameters, options: BIMPAMOptions, radius: float,
                     g: float = G) -> np.ndarray:
    """The kernels' vector (``kernels.P_*``) for a block of ``radius`` [m]."""
    phi_m = mobilised_friction(params, options)
    tan = math.tan(phi_m)
    n_q = math.exp(math.pi * tan) * math.tan(math.pi / 4 + phi_m / 2) ** 2
    n_g = 2.0 * (n_q + 1.0) * tan
    p = np.zeros(K.N_P)
    p[K.P_GAMMA], p[K.P_RHO] = params.gamma, params.gamma / g
    p[K.P_KE], p[K.P_NE], p[K.P_NU] = params.k_E, params.n_E, params.nu
    p[K.P_ETA_N], p[K.P_ETA_T], p[K.P_ETA_R] = params.eta_N, params.eta_T, params.eta_R
    p[K.P_BETA], p[K.P_MU], p[K.P_PSI] = params.beta, math.tan(params.delta), params.psi
    p[K.P_ALPHA_VT], p[K.P_ALPHA_VR] = params.alpha_vt, params.alpha_vr
    p[K.P_GAMMA_V], p[K.P_CV] = params.gamma_v, params.c_v
    p[K.P_D1], p[K.P_D2] = params.Delta1, params.Delta2
    p[K.P_NQ_SQ] = n_q * (1.0 + tan)                      # N_q s_q
    p[K.P_NG_SG] = n_g * 0.6                              # N_gamma s_gamma (B/2 = a folded in)
    p[K.P_DQ] = 2.0 * tan * (1.0 - math.sin(phi_m)) ** 2  # d_q = 1 + P_DQ min(D/B, 1)
    p[K.P_PA], p[K.P_K0] = options.p_a, options.K0
    p[K.P_BMIN] = options.b_min_ratio * radius
    p[K.P_PMIN], p[K.P_G], p[K.P_RHOC_MIN] = options.p_min, g, options.rho_c_min
    p[K.P_UNLOAD], p[K.P_TOL] = options.unloading_stiffness, options.newton_tolerance
    p[K.P_DT_SAFETY] = options.dt_safety
    p[K.P_TIP] = options.tip_rounding
    p[K.P_REST_SPEED], p[K.P_REST_TIME] = options.rest_speed, options.rest_time
    for name, slot in _OPTION_SLOTS.items():
        p[slot] = float(CHOICES[name].index(getattr(options, name)))
    return p


@dataclass(frozen=True)
class MacroBlock:
    """The rigid block of BIMPAM.

    Attributes
    ----------
    radius : float
        Radius of a sphere, or the major semi-axis A of a 2-D ellipse [m] (0.45).
    mass : float
        Mass [kg] (850).
    aspect_ratio : float
        A / C >= 1, the ellipse's semi-axes ratio [-] (1: sphere). [G] (spec §2.10)
    orientation : float
        Angle of the major axis from the stratum surface at first contact [rad] (0).
    inertia : float or None
        Moment of inertia about the out-of-plane axis [kg m2]; default (2/5) m R^2 for a
        sphere, m (A^2 + C^2) / 5 for an ellipse.
    """

    radius: float = constants.BLOCK_RADIUS
    mass: float = constants.BLOCK_MASS
    aspect_ratio: float = 1.0
    orientation: float = 0.0
    inertia: float | None = None

    def __post_init__(self):
        check_positive("block radius", self.radius, "m")
        check_positive("block mass", self.mass, "kg")
        if not (math.isfinite(self.aspect_ratio) and self.aspect_ratio >= 1.0):
            raise ParameterError(f"block aspect_ratio must be >= 1, got {self.aspect_ratio:g} [-]")
        check_range("block orientation", self.orientation, -math.pi, math.pi, "rad")
        if self.inertia is not None:
            check_positive("block inertia", self.inertia, "kg m2")

    @property
    def semi_axes(self) -> tuple[float, float]:
        """(A, C) [m]."""
        return self.radius, self.radius / self.aspect_ratio

    @property
    def moment_of_inertia(self) -> float:
        """J [kg m2]."""
        if self.inertia is not None:
            return self.inertia
        a, c = self.semi_axes
        return self.mass * (a * a + c * c) / 5.0

    def vector(self) -> np.ndarray:
        """(mass, J, A, C, orientation) for the kernels."""
        a, c = self.semi_axes
        return np.array([self.mass, self.moment_of_inertia, a, c, self.orientation])


@dataclass(frozen=True)
class Launch:
    """How the block arrives at first contact (spec §2.11).

    Give the fall ``height`` H [m] (V0 = sqrt(2 g H)) or the ``speed`` V0 [m/s].

    Attributes
    ----------
    theta0 : float
        Inclination of the velocity from the stratum's normal [rad], in [0, pi/2).
    height : float or None
        Fall height [m].
    speed : float or None
        Impact speed V0 [m/s].
    spin : float
        Initial spin about the out-of-plane axis [rad/s], forward rolling positive (0).
    slope : float
        Inclination of the stratum [rad], in [0, pi/2) (0: horizontal).
    """

    theta0: float = 0.0
    height: float | None = None
    speed: float | None = None
    spin: float = 0.0
    slope: float = 0.0

    def __post_init__(self):
        if (self.height is None) == (self.speed is None):
            raise ParameterError("give exactly one of height [m] and speed [m/s] for a launch")
        if self.height is not None:
            check_positive("fall height", self.height, "m")
        else:
            check_positive("impact speed", self.speed, "m/s")
        check_range("theta0 (inclination from the normal)", self.theta0, 0.0, math.pi / 2,
                    "rad")
        if self.theta0 >= math.pi / 2:
            raise ParameterError(f"theta0 must be below pi/2 (90 deg), got {self.theta0:g} [rad]")
        if not math.isfinite(self.spin):
            raise ParameterError(f"spin must be finite, got {self.spin:g} [rad/s]")
        check_range("slope", self.slope, 0.0, math.pi / 2, "rad")
        if self.slope >= math.pi / 2:
            raise ParameterError(f"slope must be below pi/2 (90 deg), got {self.slope:g} [rad]")

    @property
    def v0(self) -> float:
        """Impact speed V0 [m/s]."""
        return self.speed if self.speed is not None else math.sqrt(2.0 * G * self.height)

    def vector(self) -> np.ndarray:
        """(V0, theta0, spin, slope) for the kernels."""
        return np.array([self.v0, self.theta0, self.spin, self.slope])
