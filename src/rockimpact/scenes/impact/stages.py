"""The coupled impact built by the source paper's five stages (Sect. 3.1.1), each a set of
components or an operation a reader can follow:

i.   the far-field region: a hexahedral mesh around and below the DEM box (b x b x depth),
     ``thickness`` L beyond it, elements of edge l, and the scene's far-field backend on it;
ii.  the stratum, pluviated into the DEM box with mu0 while the far field is rigid (the
     pluviation's box walls), from the stratum cache; its density and K0 are measured;
iii. the far field is coupled to the grains through the wall-zone coupler;
     :class:`~rockimpact.farfield.geostatic.StartGeostatic` gives it the K0 initial stress
     with its outer faces fixed and :class:`~rockimpact.farfield.geostatic.SetDamping` a
     mass-proportional settling damping; both relax together (contact dashpots of
     restitution 0.5) for ``equilibrium_time``;
iv.  :class:`~rockimpact.farfield.geostatic.SwitchToAbsorbing` (Lysmer-Kuhlemeyer dashpots
     on the outer faces, their edges pinned, the recorded reactions applied, the settling
     damping released), :class:`~rockimpact.operations.RaiseFriction` to mu and
     :class:`~rockimpact.operations.SetRestitution` to the scene's (1: the paper's, where
     friction is the only dissipation in the DEM);
v.   :class:`~rockimpact.operations.LaunchBlock`: the block created in contact with the
     surface at the impact point, V0 = sqrt(2 g H) inclined theta0 from the downward
     vertical towards +x, and :class:`~rockimpact.operations.SetFastSkin`: the grains it
     throws get their own Verlet skins (``fast_skin``; round-off alone).

A far-field backend without the staged start (``geostatic = False`` in its registry entry,
e.g. "rigid") takes stages iii-iv without the K0 stress and the switch.

Stage iii reads nothing of the launch: its end is kept in the cache
(:mod:`rockimpact.io.equilibria`) and a run of the same stratum and settings starts from
there (the same tables, bit for bit), unless asked for a fresh one.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass

import numpy as np

from ...coupling.wallzone import WallZoneCoupler
from ...dem.checks import critical_time_step
from ...dem.walls import box_planes
from ...errors import ParameterError
from ...farfield.absorbing import LysmerKuhlemeyer, MassProportionalDamping
from ...farfield.backends import far_field_backend
from ...farfield.geostatic import SetDamping, StartGeostatic, SwitchToAbsorbing
from ...farfield.mesh import build_far_field_mesh
from ...materials import ElasticMaterial
from ...operations import LaunchBlock, RaiseFriction, SetFastSkin, SetRestitution
from ...roles import Operation
from ...simulation import Simulation
from ...state import BlockState
from ...triggers import At
from .scene import ImpactScene

#: Restitution of the contact dashpots while stage iii settles the stratum [-].
SETTLING_RESTITUTION = 0.5

#: The scene's keys that stages i-iii never read: the launch and what the impact records.
LAUNCH_KEYS = ("height", "theta0", "max_time", "sample_every", "field_every")


@dataclass
class Prepared:
    """What the stages built: the simulation with its block just launched, the far field's
    material and whether it took the staged (geostatic) start, and the stages' reports."""

    sim: Simulation
    scene: ImpactScene
    material: ElasticMaterial
    stratum: dict
    impedance: dict
    stages: dict

    @property
    def staged(self) -> bool:
        """Whether the far field took the staged (geostatic) start."""
        return far_field_backend(self.scene.farfield).geostatic


@dataclass
class Stratum:
    """Stage ii's packing, at rest in its box's coordinates, and where it came from.

    Attributes
    ----------
    packing : ParticleState
    report : dict
        Its pluviation report (grains, void ratio, K0, density [kg/m3], ...).
    parameters : dict
        The pluviation's parameters (its cache key with the seed).
    seed : int
    source : str
        "cache", "pluviated", or the file it was read from.
    """

    packing: object
    report: dict
    parameters: dict
    seed: int
    source: str

    @property
    def key(self) -> str:
        """The cache key of its parameters and seed."""
        from ...io.packings import cache_key

        return cache_key(self.parameters, self.seed)


def _check_field_every(scene: ImpactScene, dt: float) -> None:
    """The velocity field's samples must lie at least two steps apart, so that each takes
    its own instant (checked once the step is known, before stage iii)."""
    if scene.field_every and scene.field_every < 2.0 * dt:
        raise ParameterError(f"field_every {scene.field_every:g} s is shorter than two time "
                             f"steps (dt = {dt:.3g} s): the field's samples would merge")


def pluviated_stratum(scene: ImpactScene, progress: bool = False) -> Stratum:
    """The scene's stratum from the cache, pluviated into it the first time."""
    from ...io.packings import cached_packing

    plu = scene.pluviation()
    packing, report, cached = cached_packing(plu, scene.seed, progress=progress)
    return Stratum(packing, report, plu.parameters(), scene.seed,
                   "cache" if cached else "pluviated")


def stratum_from_file(path, scene: ImpactScene) -> Stratum:
    """A packing written by ``rockimpact stratum --out`` (or :func:`save_packing`), checked
    to fill the scene's DEM box (dem_width x dem_width x dem_depth). Its grains (sizes,
    masses) are taken as they are; the scene's contact law acts on them."""
    from pathlib import Path

    from ...io.packings import load_packing

    path = Path(path)
    if not path.is_file():
        raise ParameterError(f"--stratum {path}: no such file")
    try:
        packing, parameters, report, seed = load_packing(path)
    except (OSError, KeyError, ValueError) as error:
        raise ParameterError(f"--stratum {path} is not a packing written by 'rockimpact "
                             f"stratum --out' ({type(error).__name__}: {error})") from None
    size = [float(v) for v in parameters.get("size", ())]
    box = [scene.dem_width, scene.dem_width, scene.dem_depth]
    if len(size) != 3 or not np.allclose(size, box, rtol=1e-9):
        def dims(values):
            return " x ".join(f"{v:g}" for v in values)

        raise ParameterError(f"--stratum {path} holds a packing of {dims(size)} m; the scene's "
                             f"DEM box is {dims(box)} m (dem_width, dem_depth)")
    return Stratum(packing, report, parameters, seed, str(path))


def stratum_p_wave_speed(packing, law, width: float, depth: float, d50: float,
                         backend: str = "numba") -> float:
    """The P-wave speed [m/s] of a stratum ``packing`` in a box ``width`` x ``width`` x
    ``depth`` [m] of grains of median diameter ``d50`` [m] under ``law``: a floor pulse
    timed between two slabs (at least 0.1 m and 1.2 D50 thick) at 25 % and 70 % of the
    depth, without settling first (the packing is changed neither by it nor by the law)."""
    from ...measure.waves import p_wave_speed

    return p_wave_speed(packing.copy(), law, box_planes((0, 0, 0), (width, width, 10 * depth)),
                        heights=(0.25 * depth, 0.7 * depth), slab=max(0.1, 1.2 * d50),
                        settle=0.0, backend=backend).speed


def stratum_impedance(scene: ImpactScene, stratum: Stratum, backend: str = "numba") -> dict:
    """The stratum's P-wave speed under the impact's law (:func:`stratum_p_wave_speed`) and
    its bulk density, cached with the packing [m/s, kg/m3]."""
    from ...io.packings import cached_json

    def measure():
        return {"speed": stratum_p_wave_speed(stratum.packing, scene.law, scene.dem_width,
                                              scene.dem_depth, scene.d50, backend)}

    parameters = wave_parameters(stratum.parameters, scene.law)
    speed = cached_json("wave", parameters, stratum.seed, measure)["speed"]
    return {"stratum_p_wave_speed": speed, "stratum_density": stratum.report["density"]}


def wave_parameters(packing_parameters: dict, law) -> dict:
    """What a stratum's P-wave speed depends on: its packing's parameters and the law (the
    cache key of the measurement, with the seed)."""
    return {"packing": packing_parameters, "law": str(law)}


def stratum_is_ready(scene: ImpactScene) -> bool:
    """Whether the cache holds the scene's stratum and its P-wave speed under the scene's
    law (stage ii then costs a read)."""
    from ...io.packings import is_cached, is_cached_json

    plu = scene.pluviation()
    return (is_cached(plu, scene.seed)
            and is_cached_json("wave", wave_parameters(plu.parameters(), scene.law), scene.seed))


def far_field_material(scene: ImpactScene, impedance: dict) -> ElasticMaterial:
    """Table 2's material, or the one whose P-wave speed and density match the stratum's."""
    if scene.impedance == "paper":
        return ElasticMaterial(scene.young, scene.poisson, scene.farfield_density)
    return ElasticMaterial.from_p_wave_speed(impedance["stratum_p_wave_speed"], scene.poisson,
                                             impedance["stratum_density"])


def far_field(scene: ImpactScene, material: ElasticMaterial, backend: str):
    """Stage i: the mesh and the scene's far-field backend on it, with the ``backend``
    kernels."""
    mesh = build_far_field_mesh(scene.dem_width, scene.dem_depth, scene.element_size,
                                thickness=scene.thickness)
    return far_field_backend(scene.farfield).build(mesh, material, backend=backend)


def settling_operations(scene: ImpactScene, material: ElasticMaterial,
                        staged: bool) -> list[Operation]:
    """Stage iii's start: the K0 stress with the outer faces fixed (the coupled grains load
    the interface themselves) and a settling damping of about half the critical at the
    fundamental mode (a quarter wave through the far field's depth)."""
    if not staged:
        return []
    omega = 2.0 * math.pi * material.p_wave_speed / (4.0 * (scene.dem_depth + scene.thickness))
    return [StartGeostatic(scene.k0), SetDamping(MassProportionalDamping(omega))]


def impact_operations(scene: ImpactScene, staged: bool) -> list[Operation]:
    """Stages iv and v, in the order they apply when stage iii ends."""
    iv = [SwitchToAbsorbing(LysmerKuhlemeyer())] if staged else []
    iv += [RaiseFriction(scene.friction),
           SetRestitution(scene.restitution, dashpot=scene.law.dashpot)]
    # the fast grains' own skins from the launch on: stage iii, and so a kept end of it,
    # stays the same with any fast_skin
    v = [LaunchBlock(scene.block_radius, scene.block_mass, scene.height, scene.theta0),
         SetFastSkin(scene.fast_skin)]
    breakage = scene.breakage()
    if breakage is not None:  # crushable grains break from the launch on
        v.append(StartBreakage(breakage))
    return iv + v


class StartBreakage(Operation):
    """Add ``breakage`` to the simulation's operations (it then runs every step)."""

    def __init__(self, breakage):
        self.breakage = breakage

    def apply(self, sim) -> None:
        sim.operations.append(self.breakage)


def breakage_of(sim):
    """The simulation's :class:`~rockimpact.dem.crushing.Breakage`, or None."""
    from ...dem.crushing import Breakage

    return next((op for op in sim.operations if isinstance(op, Breakage)), None)


def impact_time_step(scene: ImpactScene, packing, far_field, settling) -> float:
    """The run's step [s]: ``safety`` of the critical step under the impact's law and with
    the scene's block (:func:`~rockimpact.dem.checks.time_step_limits`), whose dashpots
    (none in the paper) set it, not stage iii's settling ones (half-step dashpots, a
    device), which would lower it by 0.81
    (:func:`~rockimpact.dem.laws.linear.dashpot_stability`); capped at the settling law's
    critical step, which stage iii runs under. Known before stage iii, so that the block's
    launch cannot refuse it. Crushable grains count the smallest fragment they can make
    (:meth:`~rockimpact.dem.crushing.Breakage.with_smallest_fragment`), so that no break
    changes the far field's step."""
    block = BlockState(np.zeros(3), np.zeros(3), scene.block_radius, scene.block_mass)
    breakage = scene.breakage()
    grains = packing if breakage is None else breakage.with_smallest_fragment(packing)
    impact, _ = critical_time_step(scene.law, grains, far_field, scene.subcycle, block)
    settle_limit, _ = critical_time_step(settling, packing, far_field, scene.subcycle)
    return min(scene.safety * impact, settle_limit)


def prepare(scene: ImpactScene, progress: bool = False, backend: str = "numba",
            stratum: Stratum | None = None, checkpoints=None,
            reuse_equilibrium: bool = True) -> Prepared:
    """Stages i-v: a simulation whose block has just touched the stratum. ``backend`` picks
    the kernels of the grains and of the far field; ``stratum`` is the scene's own
    (:func:`pluviated_stratum`, the default) or one read by :func:`stratum_from_file`;
    ``checkpoints`` (:class:`~rockimpact.io.checkpoint.Checkpoints`) writes stage iii's
    state as it goes. With ``reuse_equilibrium`` the end of stage iii is read from the
    cache where a run of the same settings kept it (:func:`equilibrium_key_of`), and kept
    there otherwise; ``stages["equilibrium_cached"]`` says which."""
    from ...io.equilibria import equilibria_limit, read_equilibrium

    if reuse_equilibrium:
        equilibria_limit()  # a bad $ROCKIMPACT_EQUILIBRIA_GB is said before any work
    stages = {}
    start = _time.perf_counter()
    # ii. the stratum (cached), in the box's coordinates, then moved under z = 0
    stratum = stratum or pluviated_stratum(scene, progress)
    packing, report = stratum.packing.copy(), stratum.report
    stages["stratum_seconds"] = _time.perf_counter() - start
    stages["stratum_cached"] = stratum.source != "pluviated"
    t0 = _time.perf_counter()
    key = equilibrium_key_of(scene, stratum, backend) if reuse_equilibrium else None
    kept = read_equilibrium(key) if key else None
    if kept is not None:
        return _from_kept(kept["prepared"], scene, stratum, {**stages, "equilibrium_key": key},
                          t0, progress)
    impedance = stratum_impedance(scene, stratum, backend)
    b, depth = scene.dem_width, scene.dem_depth
    packing.position -= np.array([0.5 * b, 0.5 * b, depth])
    t0 = _time.perf_counter()
    # i and iii. the far field, coupled to the grains; both relax together
    material = far_field_material(scene, impedance)
    ff = far_field(scene, material, backend)
    staged = far_field_backend(scene.farfield).geostatic
    settling = scene.law.replace(friction=scene.deposition_friction,
                                 restitution=SETTLING_RESTITUTION, dashpot="half-step")
    sim = Simulation(packing, settling, coupler=WallZoneCoupler(ff, subcycle=scene.subcycle),
                     dt=impact_time_step(scene, packing, ff, settling), backend=backend,
                     max_initial_overlap=0.05)
    _check_field_every(scene, sim.dt)
    sim.apply(*settling_operations(scene, material, staged))
    stages["equilibrium_seconds"] = _time.perf_counter() - t0
    facts = {k: report[k] for k in ("n_grains", "void_ratio", "k0", "coordination", "density",
                                    "d10", "d50", "d60", "seed")}
    facts.update({"source": stratum.source, "cache_key": stratum.key})
    prepared = Prepared(sim, scene, material, facts, impedance, stages)
    return settle(prepared, At(seconds=sim.time + scene.equilibrium_time), progress,
                  checkpoints, keep_as=key)


def equilibrium_key_of(scene: ImpactScene, stratum: Stratum, backend: str) -> str | None:
    """The key under which the end of ``scene``'s stage iii on ``stratum`` is kept
    (:func:`~rockimpact.io.equilibria.equilibrium_key`): the scene's values less
    :data:`LAUNCH_KEYS`, the stratum (its grains, its cache key and report: a file's stratum
    brings its own density and wave speed), the backend and this process's thread count (a
    reduction's order may move the ledgers' last bits). None where the scene's far-field
    backend is built by other code than rockimpact's (a user's, whose code is not in the
    key): its stage iii is never kept."""
    from ...io.equilibria import equilibrium_key
    from ...parallel import threading_report

    if not equilibrium_may_be_kept(scene):
        return None
    settings = {**equilibrium_settings(scene), "stratum_key": stratum.key,
                "stratum_report": stratum.report}
    return equilibrium_key(settings, stratum.packing, backend, threading_report()["threads"])


def equilibrium_may_be_kept(scene: ImpactScene) -> bool:
    """Whether the scene's far-field backend is built by rockimpact's code (or its
    libraries'): another's is not in the key, so its stage iii is never kept."""
    from ...io.equilibria import foreign_modules

    build = far_field_backend(scene.farfield).build
    return not foreign_modules([getattr(build, "__module__", None) or ""])


def equilibrium_settings(scene: ImpactScene) -> dict:
    """The scene's values that stages i-iii read: its identity less :data:`LAUNCH_KEYS`."""
    return {k: v for k, v in scene.identity().items() if k not in LAUNCH_KEYS}


def _keep(prepared: Prepared, until, key: str) -> bool:
    """Keep the end of stage iii under ``key``
    (:func:`~rockimpact.io.equilibria.keep_equilibrium`); whether it was kept."""
    from ...io.equilibria import keep_equilibrium

    sim, scene = prepared.sim, prepared.scene
    state = {"phase": "equilibrium", "sim": sim, "prepared": prepared, "until": until}
    return keep_equilibrium(key, state, sim, scene.to_toml(), scene.seed) is not None


def _from_kept(prepared: Prepared, scene: ImpactScene, stratum: Stratum, stages: dict,
               t0: float, progress: bool = False) -> Prepared:
    """Stages iv and v of ``scene`` from the end of stage iii that another run kept (its
    ``prepared``): the scene, the stratum's source and the stages' reports are this run's,
    stage iii's steps and settling the kept one's (``equilibrium_seconds``: the read's,
    ``equilibrium_seconds_computed``: what stage iii took the run that kept it)."""
    import sys

    from ...io.equilibria import equilibrium_path

    _check_field_every(scene, prepared.sim.dt)
    prepared.scene = scene
    prepared.stratum["source"] = stratum.source
    kept = {k: v for k, v in prepared.stages.items() if k.startswith("equilibrium_")}
    prepared.stages = {**kept, **stages, "equilibrium_cached": True, "equilibrium_kept": True,
                       "equilibrium_seconds": _time.perf_counter() - t0,
                       "equilibrium_seconds_computed": kept["equilibrium_seconds"]}
    if progress:
        print(f"stage iii: its end read from {equilibrium_path(stages['equilibrium_key'])}, "
              "kept by a run of the same stratum and settings (--fresh-equilibrium runs it "
              "again)", file=sys.stderr, flush=True)
    prepared.sim.apply(*impact_operations(scene, prepared.staged))
    return prepared


def settle(prepared: Prepared, until, progress: bool = False, checkpoints=None,
           resumed: bool = False, keep_as: str | None = None) -> Prepared:
    """Stage iii's joint relaxation until the trigger ``until``, from where the simulation
    stands (``resumed``: read from a checkpoint written after a step, before its stop was
    asked), then stages iv and v. ``keep_as``: the key under which the end of stage iii is
    kept in the cache (:mod:`rockimpact.io.equilibria`), None: not kept."""
    from ...io.checkpoint import checkpointing

    sim, scene, stages = prepared.sim, prepared.scene, prepared.stages
    t0 = _time.perf_counter()
    if resumed and until(sim):  # it stopped at the checkpoint's step
        sim.finish_recorders()
    elif scene.equilibrium_time > 0:
        context = {"phase": "equilibrium", "prepared": prepared, "until": until}
        with checkpointing(sim, checkpoints, context, scene.to_toml(), scene.seed):
            sim.run(until=until, progress="stage iii: equilibrium" if progress else False)
    stages["equilibrium_seconds"] += _time.perf_counter() - t0
    stages["equilibrium_steps"] = sim.step
    stages["equilibrium_kinetic_per_grain"] = float(
        0.5 * np.mean(sim.particles.mass * np.sum(sim.particles.velocity**2, axis=1)))
    stages["equilibrium_far_field_kinetic"] = sim.farfield.energy().kinetic
    stages["equilibrium_cached"] = False
    if keep_as is not None:
        stages["equilibrium_key"] = keep_as
        stages["equilibrium_kept"] = _keep(prepared, until, keep_as)
    # iv and v
    sim.apply(*impact_operations(scene, prepared.staged))
    return prepared
