"""The coupled DEM-far-field impact, built by the source paper's five stages (Sect. 3.1.1):

i.   the far-field region: a hexahedral mesh around and below the DEM box (b x b x depth),
     ``thickness`` L beyond it, elements of edge l (farfield/mesh.py);
ii.  the stratum, pluviated into the DEM box with mu0 while the far field is rigid (the
     pluviation's box walls), from the stratum cache; its density and K0 are measured;
iii. the far field gets its elastic properties and the K0 geostatic stress with its outer
     faces fixed (farfield/geostatic.py), and is coupled to the grains through the
     wall-zone coupler; both relax together (contact dashpots and a mass-proportional
     far-field damping, both removed afterwards) until the interface is in equilibrium;
iv.  dashpots on the outer faces (Lysmer-Kuhlemeyer), their edges pinned, the recorded
     reactions applied; the grains' friction raised to mu, their dashpots removed unless
     ``restitution`` < 1 (the paper: friction is the only dissipation in the DEM);
v.   the block created in contact with the surface at the impact point, V0 = sqrt(2 g H)
     inclined theta0 from the downward vertical towards +x.

Coordinates: z up, the free surface at z = 0, the DEM box centred on the z axis. With
``farfield = "rigid"`` the far field is replaced by fixed walls on the DEM box (no
absorption), to show what radiation changes.

Impedance: the far field's P-wave speed and density are reported beside the stratum's
measured ones (a floor pulse through the packing, :func:`~rockimpact.measure.p_wave_speed`,
measured once and cached with the packing). ``impedance = "paper"`` keeps Table 2's E;
``"matched"`` takes E from the stratum's measured speed and density (and the stratum's
density for the far field).
"""

from __future__ import annotations

import json
import math
import time as _time
import tomllib
from dataclasses import asdict, dataclass, fields, replace

import numpy as np

from ..coupling.energy import coupled_energy
from ..dem.block import launch_velocity, sphere_block
from ..dem.contact import LinearCoulomb
from ..dem.walls import box_planes
from ..errors import ParameterError, check_nonnegative, check_positive, check_range
from ..farfield.mesh import check_far_field_geometry
from ..materials import ElasticMaterial
from ..measure.recorders import BlockRecorder, CoupledEnergyRecorder, ProbeRecorder
from ..simulation import Simulation
from ..triggers import At, Every, When
from .drop import resting_height

G = 9.81

#: The paper's measurement spheres (Sect. 4): radius 10 D50, centres at z/R = -1.33 below
#: the impact point and x/R = 0, 1.11, 2.22, 3.33; the coordination probe at z/R = -1.78.
PROBES_X_OVER_R = (0.0, 1.11, 2.22, 3.33)
PROBES_Z_OVER_R = -1.33
COORDINATION_Z_OVER_R = -1.78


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
    farfield : str
        "fe" (scikit-fem elements), "fd" (FLAC-style zones) or "rigid" (fixed walls).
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
    equilibrium_time : float
        Stage iii's joint relaxation [s].
    max_time : float
        Longest impact [s]; the run stops earlier once the block has left the soil.
    sample_every : int
        Steps between probe and energy samples [-] (the block is sampled every step).
    seed : int
        Seed of the pluviation.
    """

    height: float = 4.9
    theta0: float = 0.0
    block_radius: float = 0.45
    block_mass: float = 850.0
    dem_width: float = 4.0
    dem_depth: float = 4.0
    d50: float = 0.09
    cu: float = 1.5
    grain_density: float = 2690.0
    kn_over_d: float = 90e6
    kt_ratio: float = 0.25
    friction: float = 0.35
    restitution: float = 1.0
    deposition_friction: float = 0.0
    fall_height: float = 0.2
    farfield: str = "fe"
    thickness: float = 6.0
    element_size: float = 0.5
    young: float = 100e6
    poisson: float = 0.25
    farfield_density: float = 1720.0
    k0: float = 0.9
    impedance: str = "paper"
    subcycle: int = 1
    safety: float = 0.25
    equilibrium_time: float = 0.05
    max_time: float = 0.15
    sample_every: int = 20
    seed: int = 1

    def __post_init__(self):
        for f in fields(self):  # and store plain Python numbers (the cache keys hash them)
            kind = KINDS[f.type]
            setattr(self, f.name, _checked_kind(f.name, getattr(self, f.name), kind,
                                                UNITS[f.name]))
        for name in NONNEGATIVE:
            check_nonnegative(name, getattr(self, name), UNITS[name])
        for name in POSITIVE:
            check_positive(name, getattr(self, name), UNITS[name])
        check_range("theta0", self.theta0, 0.0, 0.5 * math.pi, "rad")
        self._check_components()
        if self.farfield not in ("fe", "fd", "rigid"):
            raise ParameterError(f"farfield must be 'fe', 'fd' or 'rigid', got {self.farfield!r}")
        if self.impedance not in ("paper", "matched"):
            raise ParameterError(f"impedance must be 'paper' or 'matched', got {self.impedance!r}")
        if 2.0 * self.block_radius >= self.dem_width:
            raise ParameterError(f"the block (diameter {2 * self.block_radius:g} m) is wider than "
                                 f"the DEM box (dem_width {self.dem_width:g} m)")
        if self.farfield != "rigid":
            check_far_field_geometry(self.dem_width, self.dem_depth, self.element_size,
                                     self.thickness)

    def _check_components(self) -> None:
        """The components check the rest (restitution, Cu, Poisson's ratio) with their units;
        the box is checked here, to name the scene's keys."""
        from ..generate import PSD

        d_max = PSD(self.d50, self.cu).d_max
        for name in ("dem_width", "dem_depth"):
            if getattr(self, name) < 4.0 * d_max:
                raise ParameterError(f"{name} {getattr(self, name):g} m is smaller than four of "
                                     f"the largest grains ({4.0 * d_max:g} m)")
        _ = self.pluviation(), self.law  # built to be checked
        ElasticMaterial(self.young, self.poisson, self.farfield_density)

    # ------------------------------------------------------------ scene files
    @classmethod
    def from_toml(cls, path, scale: str | None = None, **overrides) -> "ImpactScene":
        """Read a scene file: keys as the attributes, ``theta0`` in degrees; an unknown key
        is refused by name, before any work. ``scale`` and ``overrides`` (SI, radians) win
        over the file."""
        with open(path, "rb") as f:
            try:
                data = tomllib.load(f)
            except tomllib.TOMLDecodeError as e:
                raise ParameterError(f"scene file {path} is not valid TOML: {e}") from None
        return cls.from_dict(data, scale, **overrides)

    @classmethod
    def from_dict(cls, data: dict, scale: str | None = None, **overrides) -> "ImpactScene":
        """A scene from scene-file keys (``theta0`` in degrees) on top of the values of
        ``scale`` (or the file's ``scale``; "paper" by default), then ``overrides``."""
        known = {f.name for f in fields(cls)} | {"scale"}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ParameterError(f"unknown scene key(s) {unknown}; known: {sorted(known)}")
        scale = scale or data.get("scale", "paper")
        if scale not in SCALES:
            raise ParameterError(f"scale must be one of {sorted(SCALES)}, got {scale!r}")
        values = dict(SCALES[scale])
        values.update({k: v for k, v in data.items() if k != "scale"})
        values.update(overrides)
        if "theta0" in data and "theta0" not in overrides:
            values["theta0"] = math.radians(_checked_kind("theta0", data["theta0"], float, "deg"))
        return cls(**values)

    def to_toml(self) -> str:
        """The scene as a TOML file (``theta0`` in degrees)."""
        lines = ["# rockimpact impact scene (SI units; theta0 in degrees)"]
        for k, v in asdict(self).items():
            if k == "theta0":
                v = float(f"{math.degrees(v):.12g}")  # 30, not 29.999999999999996
            lines.append(f"{k} = {json.dumps(v)}")
        return "\n".join(lines) + "\n"

    # ------------------------------------------------------------ components
    def pluviation(self):
        from ..generate import PSD, Pluviation

        return Pluviation(PSD(self.d50, self.cu), (self.dem_width, self.dem_width, self.dem_depth),
                          friction=self.deposition_friction, fall_height=self.fall_height,
                          kn_over_d=self.kn_over_d, kt_ratio=self.kt_ratio,
                          density=self.grain_density)

    @property
    def law(self) -> LinearCoulomb:
        """The impact's contact law (Table 3; dashpots only if ``restitution`` < 1)."""
        return LinearCoulomb(kn_over_d=self.kn_over_d, kt_ratio=self.kt_ratio,
                             friction=self.friction, restitution=self.restitution)


#: Units of the scene's keys (SI; theta0 in rad here, in degrees in scene files).
UNITS = {
    "height": "m", "theta0": "rad", "block_radius": "m", "block_mass": "kg", "dem_width": "m",
    "dem_depth": "m", "d50": "m", "cu": "-", "grain_density": "kg/m3", "kn_over_d": "Pa",
    "kt_ratio": "-", "friction": "-", "restitution": "-", "deposition_friction": "-",
    "fall_height": "m", "farfield": "", "thickness": "m", "element_size": "m", "young": "Pa",
    "poisson": "-", "farfield_density": "kg/m3", "k0": "-", "impedance": "", "subcycle": "-",
    "safety": "-", "equilibrium_time": "s", "max_time": "s", "sample_every": "steps",
    "seed": "-",
}
#: Python kind of each annotation: scene values are checked against it and converted.
KINDS = {"float": float, "int": int, "str": str}
#: Keys that may be zero, and keys that must be positive (others have their own checks).
NONNEGATIVE = ("friction", "deposition_friction", "fall_height", "equilibrium_time", "seed")
POSITIVE = ("height", "block_radius", "block_mass", "dem_width", "dem_depth", "d50",
            "grain_density", "kn_over_d", "kt_ratio", "thickness", "element_size", "young",
            "farfield_density", "k0", "subcycle", "safety", "max_time", "sample_every")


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
        hint = " (a plain number, in the unit shown)" if isinstance(value, str) else ""
        raise ParameterError(f"{name} must be {what}{units}, got {value!r}{hint}")
    return kind(value)


#: Scales for ``--scale``: the paper's reference test, and a demo that runs in minutes.
SCALES = {
    "paper": {},
    "demo": {"dem_width": 2.0, "dem_depth": 1.5, "thickness": 1.0, "element_size": 0.5,
             "equilibrium_time": 0.03, "max_time": 0.12},
}


# ---------------------------------------------------------------- the stages
@dataclass
class Prepared:
    """What the stages built: the simulation with its block, and the stages' reports."""

    sim: Simulation
    scene: ImpactScene
    stratum: dict
    impedance: dict
    stages: dict


def stratum_impedance(scene: ImpactScene, packing, report: dict) -> dict:
    """The stratum's P-wave speed under the impact's law (a floor pulse timed between two
    slabs at 25 % and 70 % of its depth) and its bulk density, cached with the packing
    [m/s, kg/m3]."""
    from ..io.packings import cached_json
    from ..measure.waves import p_wave_speed

    def measure():
        depth = scene.dem_depth
        w = p_wave_speed(packing.copy(), scene.law,
                         box_planes((0, 0, 0), (scene.dem_width, scene.dem_width, 10 * depth)),
                         heights=(0.25 * depth, 0.7 * depth), slab=max(0.1, 1.2 * scene.d50),
                         settle=0.0)
        return {"speed": w.speed}

    parameters = {"packing": scene.pluviation().parameters(), "law": str(scene.law)}
    speed = cached_json("wave", parameters, scene.seed, measure)["speed"]
    return {"stratum_p_wave_speed": speed, "stratum_density": report["density"]}


def far_field_material(scene: ImpactScene, impedance: dict) -> ElasticMaterial:
    """Table 2's material, or the one whose P-wave speed and density match the stratum's."""
    if scene.impedance == "paper":
        return ElasticMaterial(scene.young, scene.poisson, scene.farfield_density)
    return ElasticMaterial.from_p_wave_speed(impedance["stratum_p_wave_speed"], scene.poisson,
                                             impedance["stratum_density"])


def prepare(scene: ImpactScene, progress: bool = False, backend: str = "numba") -> Prepared:
    """Stages i-v: a simulation whose block has just touched the stratum."""
    from ..io.packings import cached_packing

    stages = {}
    start = _time.perf_counter()
    # ii. the stratum (cached), in the box's coordinates, then moved under z = 0
    packing, report, cached = cached_packing(scene.pluviation(), scene.seed, progress=progress)
    stages["stratum_seconds"], stages["stratum_cached"] = _time.perf_counter() - start, cached
    impedance = stratum_impedance(scene, packing, report)
    b, depth = scene.dem_width, scene.dem_depth
    packing.position -= np.array([0.5 * b, 0.5 * b, depth])
    settle_law = replace(scene.law, friction=scene.deposition_friction, restitution=0.5)
    t0 = _time.perf_counter()
    if scene.farfield == "rigid":
        planes = box_planes((-0.5 * b, -0.5 * b, -depth), (0.5 * b, 0.5 * b, 10 * depth))
        sim = Simulation(packing, settle_law, planes=planes, safety=scene.safety,
                         backend=backend, max_initial_overlap=0.05)
        state = None
    else:
        sim, state = _coupled(scene, packing, settle_law, impedance, backend)
    # iii. joint relaxation to equilibrium across the interface
    if scene.equilibrium_time > 0:
        sim.run(until=At(seconds=sim.time + scene.equilibrium_time), progress=progress)
    stages["equilibrium_seconds"] = _time.perf_counter() - t0
    stages["equilibrium_steps"] = sim.step
    stages["equilibrium_kinetic_per_grain"] = float(
        0.5 * np.mean(sim.particles.mass * np.sum(sim.particles.velocity**2, axis=1)))
    if sim.farfield is not None:
        stages["equilibrium_far_field_kinetic"] = sim.farfield.energy().kinetic
    # iv. dashpots, pinned edges, friction mu, contact dashpots as the scene says (none by default)
    if state is not None:
        from ..farfield.absorbing import LysmerKuhlemeyer
        from ..farfield.geostatic import switch_to_absorbing

        # the supports now also carry the grains' weight and the strain of stage iii: the
        # reactions to apply are those of this state, K u - f_static at the fixed dofs
        ff = sim.farfield
        state.reactions = np.where(ff.fixed, ff.internal_force() - ff.f_static, 0.0)
        switch_to_absorbing(ff, state, LysmerKuhlemeyer())
    sim.law = scene.law
    sim.refresh()
    # v. the block, lowered onto the first grain it meets at the impact point
    z_c = resting_height(sim.particles, np.zeros(2), scene.block_radius) + 1e-6
    block = sphere_block(scene.block_radius, scene.block_mass, (0.0, 0.0, z_c),
                         launch_velocity(scene.height, scene.theta0))
    sim.add_block(block)
    stratum = {k: report[k] for k in ("n_grains", "void_ratio", "k0", "coordination", "density",
                                      "d10", "d50", "d60", "seed")}
    return Prepared(sim, scene, stratum, impedance, stages)


def _coupled(scene, packing, settle_law, impedance, backend):
    from ..coupling.wallzone import WallZoneCoupler
    from ..farfield.geostatic import start_geostatic
    from ..farfield.mesh import build_far_field_mesh
    from ..farfield.solver import FAR_FIELDS

    # i. the far-field region
    mesh = build_far_field_mesh(scene.dem_width, scene.dem_depth, scene.element_size,
                                thickness=scene.thickness)
    material = far_field_material(scene, impedance)
    ff = FAR_FIELDS[scene.farfield](mesh, material)
    # iii. K0 geostatic stress with the outer faces fixed; the grains load the interface
    state = start_geostatic(ff, scene.k0, interface_load=False)
    # a mass-proportional damping of about half the critical at the fundamental mode
    # (a quarter wave through the far field's depth) lets it settle; stage iv replaces it
    omega = 2.0 * math.pi * material.p_wave_speed / (4.0 * (scene.dem_depth + scene.thickness))
    ff.damping = omega * ff.mass
    coupler = WallZoneCoupler(ff, subcycle=scene.subcycle)
    sim = Simulation(packing, settle_law, farfield=ff, coupler=coupler, safety=scene.safety,
                     backend=backend, max_initial_overlap=0.05)
    return sim, state


# ---------------------------------------------------------------- the run
@dataclass
class ImpactRun:
    """A finished (or interrupted) coupled impact: the tables, the summary, the stages."""

    prepared: Prepared
    tables: dict
    summary: dict
    interrupted: bool = False


def probe_centres(scene: ImpactScene, surface: float) -> np.ndarray:
    """The paper's measurement spheres that fit in the DEM box, and the coordination probe
    (last) [m]."""
    R = scene.block_radius
    radius = probe_radius(scene)
    xs = [x for x in PROBES_X_OVER_R if x * R + radius <= 0.5 * scene.dem_width]
    centres = [(x * R, 0.0, surface + PROBES_Z_OVER_R * R) for x in xs]
    centres.append((0.0, 0.0, surface + COORDINATION_Z_OVER_R * R))
    return np.array(centres)


def probe_radius(scene: ImpactScene) -> float:
    """10 D50, or less where the DEM box is too small for it [m]."""
    return min(10.0 * scene.d50, 0.25 * scene.dem_width, 0.3 * scene.dem_depth)


def run(scene: ImpactScene, progress: bool = False, backend: str = "numba",
        prepared: Prepared | None = None) -> ImpactRun:
    """Prepare (stages i-v) and run the impact until the block leaves the soil or
    ``max_time``. A KeyboardInterrupt ends the run early, with what was recorded."""
    prepared = prepared or prepare(scene, progress, backend)
    sim = prepared.sim
    surface = sim.block.position[2] - scene.block_radius
    block = BlockRecorder(Every())
    energy = CoupledEnergyRecorder(Every(steps=scene.sample_every))
    probes = ProbeRecorder(probe_centres(scene, surface), probe_radius(scene),
                           Every(steps=scene.sample_every))
    sim.recorders += [block, energy, probes]
    e_start = coupled_energy(sim).total
    z0, v0 = sim.block.position[2], sim.block.velocity.copy()
    step0, t_start = sim.step, sim.time

    def rebounded(s):  # moving up, no longer touched
        return s.block.velocity[2] > 0 and np.linalg.norm(s.block.force) == 0.0

    interrupted = False
    t0 = _time.perf_counter()
    try:
        sim.run(until=When(rebounded) | At(seconds=sim.time + scene.max_time), progress=progress)
    except KeyboardInterrupt:  # the recorders have finished: their files are closed
        interrupted = True
    tables = {"block": block.table, "energy": energy.table, "probes": probes.table}
    summary = summarize(prepared, block.table, energy.table, z0, v0, e_start)
    summary.update({"seconds": _time.perf_counter() - t0, "interrupted": interrupted,
                    "steps": sim.step - step0, "impact_time": sim.time - t_start})
    return ImpactRun(prepared, tables, summary, interrupted)


def summarize(prepared: Prepared, block, energy, z0: float, v0, e_start: float) -> dict:
    """The BIMPAM summary keys that a DEM run defines, the energy split at the end, the
    impedance, and the run's size."""
    sim, scene = prepared.sim, prepared.scene
    t = block["t"] - block["t"][0] + sim.dt if len(block) else np.zeros(1)
    az, ax = (block["az"], block["ax"]) if len(block) else (np.zeros(1), np.zeros(1))
    kz, kx = int(np.argmax(az)), int(np.argmax(np.abs(ax)))
    touching = np.flatnonzero(np.abs(block["V"]) > 0) if len(block) else np.zeros(0, int)
    b = sim.block
    e_in = 0.5 * b.mass * float(v0 @ v0)
    spin = block["spin"] if len(block) else np.zeros(1)
    rot = 0.4 * b.mass * b.radius**2 * 0.5 * spin**2
    last = {c: float(energy[c][-1]) for c in energy.columns} if len(energy) else {}
    ff = sim.farfield
    from ..macro.sweep import labiouse_modulus

    out = {
        "a_z_peak_g": float(az[kz] / G), "t_az_peak": float(t[kz]),
        "a_x_peak_g": float(abs(ax[kx]) / G), "t_ax_peak": float(t[kx]),
        "u_z_max": float(z0 - block["z"].min()) if len(block) else 0.0,
        "u_x_final": float(b.position[0]), "v_x_final": float(b.velocity[0]),
        "v_z_final": float(b.velocity[2]),
        "e_z": (abs(float(b.velocity[2]) / v0[2])
                if abs(v0[2]) > 1e-12 * np.linalg.norm(v0) else None),
        "e_x": abs(float(b.velocity[0]) / v0[0]) if abs(v0[0]) > 1e-12 else None,
        "rot_energy_ratio": float(rot.max() / e_in),
        "contact_duration": float(t[touching[-1]]) if touching.size else 0.0,
        "e_kin_in": e_in,
        "labiouse_me": labiouse_modulus(b.mass * float(az[kz]), scene.height, b.mass, b.radius),
        "energy_error": (last["total"] - e_start) / e_in if last else 0.0,
        "energy": {k: v for k, v in last.items() if k != "t"},
        "n_grains": len(sim.particles), "dt": sim.dt,
        "farfield": scene.farfield, "impedance_choice": scene.impedance,
        "stratum": prepared.stratum, "stages": prepared.stages,
        **prepared.impedance,
    }
    if ff is not None:
        m = ff.material
        out.update({"farfield_p_wave_speed": m.p_wave_speed, "farfield_density": m.density,
                    "farfield_young": m.young, "farfield_elements": ff.mesh.n_elements})
    return out


def bimpam_beside(scene: ImpactScene):
    """BIMPAM's prediction of the same launch (the paper's calibrated parameters)."""
    from ..macro import BIMPAM, Launch, MacroBlock

    model = BIMPAM(MacroBlock(radius=scene.block_radius, mass=scene.block_mass))
    return model.solve(Launch(theta0=scene.theta0, height=scene.height))


def scene_dict(scene: ImpactScene) -> dict:
    return {"scene": "impact", **asdict(scene)}
