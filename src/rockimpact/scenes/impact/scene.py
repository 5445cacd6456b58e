"""The coupled impact's scene: every value of the paper's reference test, checked before any
work, read from and written to scene files (TOML; ``theta0`` in degrees there).

Coordinates: z up, the free surface at z = 0, the DEM box centred on the z axis. The far
field is any registered backend (:mod:`rockimpact.farfield.backends`): ``"fe"``,
``"fd"``, or ``"rigid"`` fixed walls that show what radiation changes.

Impedance: ``impedance = "paper"`` keeps Table 2's E; ``"matched"`` takes E from the
stratum's measured P-wave speed and density (and the stratum's density for the far field).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from ... import constants as paper
from ...dem.laws import HertzMindlin, LinearCoulomb
from ...dem.neighbours import FAST_SKIN_STEPS, check_fast_skin
from ...errors import ParameterError, check_fraction, check_nonnegative, check_positive
from ...farfield.backends import far_field_backend
from ...farfield.mesh import check_far_field_geometry
from ...materials import ElasticMaterial
from ...units import in_unit


@dataclass
class ImpactScene:
    """Every value of the coupled impact, the paper's by default (SI units, angles in rad;
    scene files give ``theta0`` in degrees).

    Attributes
    ----------
    height : float
        Fall height H [m]; V0 = sqrt(2 g H).
    theta0 : float
        Inclination of the velocity from the downward vertical, towards +x [rad].
    block_radius, block_mass : float
        R [m], m [kg] (Listolade: 0.45 m, 850 kg).
    dem_width, dem_depth : float
        DEM box b x b x depth [m] (the paper: a 4 m cube).
    d50 : float
        Median grain diameter [m].
    cu : float
        D60/D10 [-].
    grain_density : float
        rho_s [kg/m3].
    kn_over_d : float
        K_n/D50 [Pa].
    kt_ratio : float
        k_s/K_n [-].
    friction : float
        mu of the impact [-].
    restitution : float
        Normal restitution e_n of the impact's contact dashpots; 1 (none) is the paper's
        choice, where friction is the only dissipation in the stratum [-].
    deposition_friction : float
        mu0 of the pluviation [-].
    fall_height : float
        Fall of the pluviation's rain [m].
    rain_stiffness : float
        The contacts' stiffness while the pluviation's grains rain, a fraction of the
        law's, in (0, 1] [-]: 0.25 makes the stratum in 0.6 of the steps, a little denser
        (e 0.003 lower at the paper's scale: :class:`~rockimpact.generate.Pluviation`,
        docs/strata.rst); 1 (the default) makes the strata of before.
    farfield : str
        A registered far-field backend (:func:`~rockimpact.farfield.far_field_names`):
        "fe" (scikit-fem elements), "fd" (FLAC-style zones), "rigid" (fixed walls), or a
        user's.
    thickness : float
        Far field beyond the DEM box, L [m].
    element_size : float
        l [m].
    young, poisson, farfield_density, k0 : float
        Far field E [Pa], nu [-], rho [kg/m3] and K0 [-] (Table 2).
    impedance : str
        "paper" (Table 2's E and rho) or "matched" (from the stratum's measured P-wave speed
        and density).
    subcycle : int
        DEM steps per far-field step [-].
    safety : float
        DEM time step as a fraction of the critical one [-].
    fast_skin : float
        From the launch on, a grain fast at a neighbour rebuild gets a Verlet half-skin of
        what it travels in 40 steps, up to this many times the common one [-] (>= 1; 1: one
        skin for all): the few grains the block throws then set off fewer rebuilds
        (:class:`~rockimpact.operations.SetFastSkin`). The results move by round-off alone,
        as with the thread count, so it is not part of the scene's identity.
    equilibrium_time : float
        Stage iii's joint relaxation [s].
    max_time : float
        Longest impact [s]; the run stops earlier once the block has left the soil.
    sample_every : int
        Steps between probe and energy samples [-] (the block is sampled every step).
    seed : int
        Seed of the pluviation.
    contact : str
        The grains' contact law: "linear" (the paper's: K_n/D50 and k_t/k_n above) or
        "hertz" (Hertz-Mindlin of ``grain_shear_modulus`` and ``grain_poisson``: the paper's
        Appendix B).
    grain_shear_modulus : float
        G of the grains' solid under ``contact = "hertz"`` [Pa] (a placeholder of
        crushing.md 6.2: 10 GPa carries a P-wave of 285-370 m/s by effective-medium theory).
    grain_poisson : float
        nu of the grains' solid under ``contact = "hertz"`` [-].
    crushable : int
        1: the grains break during the impact (:mod:`rockimpact.dem.crushing`; needs
        ``contact = "hertz"``), 0: they do not.
    sigma_lim0 : float
        Their limit contact stress at the diameter ``strength_d0`` [Pa] (crushing.md 6.3's
        placeholder for G = 10 GPa).
    strength_d0 : float
        d_0 [m] (0.21 mm x 250).
    size_exp : float
        sigma_lim ~ d^(-size_exp) [-].
    strength_cv : float
        Coefficient of variation of the grains' strengths [-].
    comminution_limit : float
        d_lim: grains smaller than this never break [m] (a quarter of 52.5 mm).
    field_every : float
        Record the grains' velocity field in the section y = 0 (the paper's Fig. 7) every
        this long from the launch [s]; 0: not recorded.
    """

    height: float = paper.FALL_HEIGHT
    theta0: float = 0.0
    block_radius: float = paper.BLOCK_RADIUS
    block_mass: float = paper.BLOCK_MASS
    dem_width: float = paper.DEM_WIDTH
    dem_depth: float = paper.DEM_WIDTH
    d50: float = paper.D50
    cu: float = paper.CU
    grain_density: float = paper.GRAIN_DENSITY
    kn_over_d: float = paper.KN_OVER_D50
    kt_ratio: float = paper.KT_RATIO
    friction: float = paper.FRICTION
    restitution: float = 1.0
    deposition_friction: float = 0.0
    fall_height: float = 0.2
    rain_stiffness: float = 1.0
    farfield: str = "fe"
    thickness: float = paper.FARFIELD_THICKNESS
    element_size: float = paper.ELEMENT_SIZE
    young: float = paper.FARFIELD_YOUNG
    poisson: float = paper.FARFIELD_POISSON
    farfield_density: float = paper.FARFIELD_DENSITY
    k0: float = paper.K0
    impedance: str = "paper"
    subcycle: int = 1
    safety: float = 0.25
    fast_skin: float = 2.0
    equilibrium_time: float = 0.05
    max_time: float = 0.15
    sample_every: int = 20
    seed: int = paper.STRATUM_SEED
    contact: str = "linear"
    grain_shear_modulus: float = 10e9
    grain_poisson: float = 0.25
    crushable: int = 0
    sigma_lim0: float = 2.6e9
    strength_d0: float = 0.0525
    size_exp: float = 0.3
    strength_cv: float = 0.3
    comminution_limit: float = 0.013
    field_every: float = 0.0

    def __post_init__(self):
        for f in fields(self):  # and store plain Python numbers (the cache keys hash them)
            kind = KINDS[f.type]
            setattr(self, f.name, _checked_kind(f.name, getattr(self, f.name), kind,
                                                UNITS[f.name]))
        for name in NONNEGATIVE:
            check_nonnegative(name, getattr(self, name), UNITS[name])
        for name in POSITIVE:
            check_positive(name, getattr(self, name), UNITS[name])
        if not 0.0 <= self.theta0 < 0.5 * math.pi:
            raise ParameterError(f"theta0 must lie in [0, pi/2) [rad] (here, in Python, radians; "
                                 f"scene files and --theta take degrees), got {self.theta0:g} "
                                 "[rad]")
        check_fraction("rain_stiffness", self.rain_stiffness, "the law's stiffness")
        check_fraction("safety", self.safety, "the critical time step")
        check_fast_skin(self.fast_skin, FAST_SKIN_STEPS)
        if self.contact not in CONTACTS:
            raise ParameterError(f"contact must be one of {list(CONTACTS)}, got {self.contact!r}")
        if self.crushable not in (0, 1):
            raise ParameterError(f"crushable must be 0 or 1, got {self.crushable}")
        if self.crushable and self.contact != "hertz":
            raise ParameterError("crushable = 1 needs contact = 'hertz' (the breakage "
                                 f"criterion is a Hertz contact pressure), got contact = "
                                 f"{self.contact!r}")
        if self.field_every > self.max_time:
            raise ParameterError(f"field_every {self.field_every:g} s is longer than the impact "
                                 f"(max_time {self.max_time:g} s): no field would be recorded")
        self._check_components()
        far_field_backend(self.farfield)  # a registered backend, or an error that lists them
        if self.impedance not in ("paper", "matched"):
            raise ParameterError(f"impedance must be 'paper' or 'matched', got {self.impedance!r}")
        if 2.0 * self.block_radius >= self.dem_width:
            raise ParameterError(f"the block (diameter {2 * self.block_radius:g} m) is wider than "
                                 f"the DEM box (dem_width {self.dem_width:g} m)")
        check_far_field_geometry(self.dem_width, self.dem_depth, self.element_size,
                                 self.thickness)

    def _check_components(self) -> None:
        """The components check the rest (restitution, Cu, Poisson's ratio) with their units;
        the box is checked here, to name the scene's keys."""
        from ...generate import PSD

        d_max = PSD(self.d50, self.cu).d_max
        for name in ("dem_width", "dem_depth"):
            if getattr(self, name) < 4.0 * d_max:
                raise ParameterError(f"{name} {getattr(self, name):g} m is smaller than four of "
                                     f"the largest grains ({4.0 * d_max:g} m)")
        _ = self.pluviation(), self.law, self.breakage()  # built to be checked
        ElasticMaterial(self.young, self.poisson, self.farfield_density)

    # ------------------------------------------------------------ scene files
    @classmethod
    def from_toml(cls, path, scale: str | None = None, quality: str | None = None,
                  **overrides) -> "ImpactScene":
        """Read a scene file: keys as the attributes, ``theta0`` in degrees; an unknown key
        is refused by name, before any work. ``scale``, ``quality`` and ``overrides`` (SI,
        radians) win over the file."""
        from ...io.toml import read_toml

        return cls.from_dict(read_toml(path, "scene file"), scale, quality, **overrides)

    @classmethod
    def from_dict(cls, data: dict, scale: str | None = None, quality: str | None = None,
                  **overrides) -> "ImpactScene":
        """A scene from scene-file keys (``theta0`` in degrees) on top of the values of
        ``scale`` or of the preset ``quality`` (:mod:`~rockimpact.scenes.impact.quality`;
        either given here replaces the file's ``scale`` and ``quality``; "paper" by
        default; a preset refuses a scale given beside it, and a resolution key of its own
        given with another value), then ``overrides``."""
        known = {f.name for f in fields(cls)} | {"scale", "quality"}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ParameterError(f"unknown scene key(s) {unknown}; known: {sorted(known)}")
        if scale is None and quality is None:  # else the caller's replace the file's
            scale, quality = data.get("scale"), data.get("quality")
        if scale is not None and scale not in SCALES:
            raise ParameterError(f"scale must be one of {sorted(SCALES)}, got {scale!r}")
        data = {k: _with_unit(k, v) for k, v in data.items()}
        if quality is not None:
            from .quality import quality_values

            given = {k: v for k, v in {**data, **overrides}.items()
                     if k not in ("scale", "quality")}
            values = quality_values(quality, scale, given)
        else:
            values = dict(SCALES[scale or "paper"])
        values.update({k: v for k, v in data.items() if k not in ("scale", "quality")})
        values.update(overrides)
        if "theta0" in data and "theta0" not in overrides:
            degrees = _checked_kind("theta0", data["theta0"], float, "deg")
            check_theta0_degrees("theta0", degrees)
            values["theta0"] = math.radians(degrees)
        return cls(**values)

    def to_toml(self) -> str:
        """The scene as a TOML file (``theta0`` in degrees)."""
        lines = ["# rockimpact impact scene (SI units; theta0 in degrees)"]
        for k, v in asdict(self).items():
            if k == "theta0":
                v = float(f"{math.degrees(v):.12g}")  # 30, not 29.999999999999996
            lines.append(f"{k} = {json.dumps(v)}")
        return "\n".join(lines) + "\n"

    def identity(self) -> dict:
        """The values that define the scene (SI): every key, less the law's keys of a linear
        scene and the crushing keys of grains that do not break, so that the keys added for
        Hertzian and crushable grains leave the runs of the others under their names (and
        ``field_every`` of a run that records no velocity field, ``rain_stiffness`` of a
        stratum rained at full stiffness); never ``fast_skin``, which moves results by
        round-off alone."""
        values = asdict(self)
        unused = ["fast_skin"]
        unused += [] if self.contact == "hertz" else ["contact", *HERTZ_KEYS]
        unused += [] if self.crushable else ["crushable", *CRUSHING_KEYS]
        unused += [] if self.field_every else ["field_every"]
        unused += [] if self.rain_stiffness < 1.0 else ["rain_stiffness"]
        return {k: v for k, v in values.items() if k not in unused}

    # ------------------------------------------------------------ components
    def pluviation(self):
        from ...generate import PSD, Pluviation

        hertz = ({"young": self.grain_young, "poisson": self.grain_poisson}
                 if self.contact == "hertz" else {})
        return Pluviation(PSD(self.d50, self.cu), (self.dem_width, self.dem_width, self.dem_depth),
                          friction=self.deposition_friction, fall_height=self.fall_height,
                          kn_over_d=self.kn_over_d, kt_ratio=self.kt_ratio,
                          density=self.grain_density, rain_stiffness=self.rain_stiffness,
                          **hertz)

    @property
    def grain_young(self) -> float:
        """E = 2 G (1 + nu) of the grains' solid under ``contact = "hertz"`` [Pa]."""
        return 2.0 * self.grain_shear_modulus * (1.0 + self.grain_poisson)

    @property
    def law(self):
        """The impact's contact law: Table 3's linear law, or Hertz-Mindlin (``contact``);
        dashpots only if ``restitution`` < 1."""
        if self.contact == "hertz":
            return HertzMindlin(young=self.grain_young, poisson=self.grain_poisson,
                                friction=self.friction, restitution=self.restitution)
        return LinearCoulomb(kn_over_d=self.kn_over_d, kt_ratio=self.kt_ratio,
                             friction=self.friction, restitution=self.restitution)

    def breakage(self):
        """The impact's :class:`~rockimpact.dem.crushing.Breakage` (its strengths and
        rotations seeded by the scene's seed, its step never lowered: the impact's step is
        set for the smallest fragment), or None if the grains do not break."""
        if not self.crushable:
            return None
        from ...dem.crushing import Breakage, GrainStrength

        strength = GrainStrength(self.sigma_lim0, self.strength_d0, size_exp=self.size_exp,
                                 variability=self.strength_cv)
        return Breakage(strength, self.comminution_limit, seed=self.seed, safety=self.safety)


#: Units of the scene's keys (SI; theta0 in rad here, in degrees in scene files).
UNITS = {
    "height": "m", "theta0": "rad", "block_radius": "m", "block_mass": "kg", "dem_width": "m",
    "dem_depth": "m", "d50": "m", "cu": "-", "grain_density": "kg/m3", "kn_over_d": "Pa",
    "kt_ratio": "-", "friction": "-", "restitution": "-", "deposition_friction": "-",
    "fall_height": "m", "rain_stiffness": "-", "farfield": "", "thickness": "m",
    "element_size": "m", "young": "Pa", "poisson": "-", "farfield_density": "kg/m3", "k0": "-",
    "impedance": "", "subcycle": "-", "safety": "-", "fast_skin": "-", "equilibrium_time": "s",
    "max_time": "s",
    "sample_every": "steps", "seed": "-", "contact": "", "grain_shear_modulus": "Pa",
    "grain_poisson": "-", "crushable": "-", "sigma_lim0": "Pa", "strength_d0": "m",
    "size_exp": "-", "strength_cv": "-", "comminution_limit": "m", "field_every": "s",
}
#: The grains' contact laws, and the keys only Hertz-Mindlin reads
CONTACTS = ("linear", "hertz")
HERTZ_KEYS = ("grain_shear_modulus", "grain_poisson")
#: The keys only crushable grains read
CRUSHING_KEYS = ("sigma_lim0", "strength_d0", "size_exp", "strength_cv", "comminution_limit")
#: Python kind of each annotation: scene values are checked against it and converted.
KINDS = {"float": float, "int": int, "str": str}
#: Keys that may be zero, and keys that must be positive (others have their own checks).
NONNEGATIVE = ("friction", "deposition_friction", "fall_height", "equilibrium_time", "seed",
               "size_exp", "strength_cv", "field_every")
POSITIVE = ("height", "block_radius", "block_mass", "dem_width", "dem_depth", "d50",
            "grain_density", "kn_over_d", "kt_ratio", "rain_stiffness", "thickness",
            "element_size", "young", "farfield_density", "k0", "subcycle", "safety",
            "max_time", "sample_every", "grain_shear_modulus", "sigma_lim0", "strength_d0",
            "comminution_limit")


def check_theta0_degrees(name: str, degrees: float) -> None:
    """The inclination in degrees, as the user typed it: in [0, 90)."""
    if not 0.0 <= degrees < 90.0:
        raise ParameterError(f"{name} must lie in [0, 90) [deg], got {degrees:g} [deg]")


#: The scene's keys that hold a number (of any unit): only these take a value with a unit.
_NUMBER_KEYS = frozenset(f.name for f in fields(ImpactScene) if f.type == "float")


def _with_unit(name: str, value):
    """A scene file's ``value`` of key ``name``: text such as "4.9 m" or "20 deg" for a
    number key becomes a number in the key's file unit (degrees for theta0, SI otherwise)."""
    if name == "crushable" and isinstance(value, bool):  # crushable = true
        return int(value)
    unit = "deg" if name == "theta0" else UNITS.get(name, "")
    if not isinstance(value, str) or name not in _NUMBER_KEYS or not unit:
        return value
    return in_unit(name, value, unit)


def _checked_kind(name: str, value, kind: type, unit: str):
    """``value`` as a ``kind`` (text, a whole number or a number), or a ParameterError that
    names the key, its unit and the value."""
    number = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_))
    whole = number and isinstance(value, (int, np.integer))
    ok = isinstance(value, str) if kind is str else whole if kind is int else number
    if not ok:
        what = "text" if kind is str else "a whole number" if kind is int else "a number"
        units = f" [{unit}]" if unit else ""
        hint = (" (a number in the unit shown; a scene file also takes a value with its unit, "
                "e.g. '4.9 m')") if isinstance(value, str) else ""
        raise ParameterError(f"{name} must be {what}{units}, got {value!r}{hint}")
    return kind(value)


#: Scales for ``--scale``: the paper's reference test, a demo that runs in minutes, and the
#: paper's crushable grains (Appendix B).
SCALES = {
    "paper": {},
    "demo": {"dem_width": 2.0, "dem_depth": 1.5, "thickness": 1.0, "element_size": 0.5,
             "equilibrium_time": 0.03, "max_time": 0.12},
    # Appendix B: crushable Fontainebleau sand upscaled 250 times (D50 0.21 mm, Cu 1.5 and
    # rho_s 2650 recalled: crushing.md 6.1), Table 5's far field, b = 3 m, L = 6 m
    "appendix-b": {"contact": "hertz", "crushable": 1, "d50": 0.0525, "cu": 1.5,
                   "grain_density": 2650.0, "dem_width": 3.0, "dem_depth": 3.0,
                   "thickness": 6.0, "young": 150e6},
}


def scene_dict(scene: ImpactScene) -> dict:
    """The scene as stored with its results (SI, radians)."""
    return {"scene": "impact", **asdict(scene)}
