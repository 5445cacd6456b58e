"""The demo: a rigid sphere dropped into the settled benchmark bed (DEM only).

The DEM-only companion of the coupled impact (:mod:`rockimpact.scenes.impact`): the paper's block
(R = 0.45 m, m = 850 kg) launched at V0 = sqrt(2 g H) onto 25,200 grains with the paper's
contact law (K_n/D = 90 MPa, k_t/k_n = 0.25, mu = 0.35, no damping, grain rotations
inhibited), inside the bed's rigid box. It reports the block's peak deceleration and
penetration.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from .. import constants
from ..dem.block import rebounded
from ..dem.laws import LinearCoulomb
from ..errors import ParameterError, check_nonnegative, check_positive
from ..measure import BlockRecorder, EnergyRecorder
from ..operations import LaunchBlock
from ..simulation import Simulation
from ..summary import ImpactSummary
from ..tables import Table
from ..triggers import At, Every, When
from .bed import load_bed

G = constants.GRAVITY


@dataclass
class DropScene:
    """Parameters of the demo drop (SI; the angle in radians).

    Attributes
    ----------
    height : float
        Fall height H [m]; V0 = sqrt(2 g H).
    theta : float
        Inclination of the velocity from the downward vertical [rad].
    block_radius : float
        R [m].
    block_mass : float
        m [kg].
    kn_over_d : float
        K_n/D of the grains' linear law [Pa].
    kt_ratio : float
        k_t/k_n [-].
    friction : float
        mu [-].
    grain_rotation : bool
        Whether grains may rotate (the paper inhibits it).
    settle_time : float
        Relaxation of the bed under the paper's law before the block is created [s].
    max_time : float
        Longest impact simulated [s]; the run stops earlier once the block rebounds free.
    safety : float
        Time step as a fraction of the critical one [-].
    bed : str
        Which shipped bed ("25k").
    """

    height: float = constants.FALL_HEIGHT
    theta: float = 0.0
    block_radius: float = constants.BLOCK_RADIUS
    block_mass: float = constants.BLOCK_MASS
    kn_over_d: float = constants.KN_OVER_D50
    kt_ratio: float = constants.KT_RATIO
    friction: float = constants.FRICTION
    grain_rotation: bool = False
    settle_time: float = 0.02
    max_time: float = 0.15
    safety: float = 0.1
    bed: str = "25k"

    def __post_init__(self):
        check_positive("height", self.height, "m")
        check_nonnegative("settle_time", self.settle_time, "s")
        if not 0.0 <= self.theta < 0.5 * math.pi:
            raise ParameterError(f"theta must lie in [0, pi/2), got {self.theta:g} [rad]")
        check_positive("block_radius", self.block_radius, "m")
        check_positive("block_mass", self.block_mass, "kg")
        check_positive("max_time", self.max_time, "s")

    @property
    def law(self) -> LinearCoulomb:
        return LinearCoulomb(kn_over_d=self.kn_over_d, kt_ratio=self.kt_ratio, friction=self.friction)


def build(scene: DropScene, backend: str = "numba", progress: bool = False) -> Simulation:
    """The settled bed with the block just touching its surface, launched."""
    particles, planes = load_bed(scene.bed, rotation=scene.grain_rotation)
    sim = Simulation(particles, scene.law, planes=planes, safety=scene.safety, backend=backend,
                     max_initial_overlap=0.2)
    if scene.settle_time > 0:
        sim.run(until=At(seconds=scene.settle_time),
                progress="settling" if progress else False)
    length = planes[2].point[0]
    # created in contact at the box's centre: lowered onto the first grain it meets
    sim.apply(LaunchBlock(scene.block_radius, scene.block_mass, scene.height, scene.theta,
                          center_xy=(0.5 * length, 0.5 * length)))
    return sim


@dataclass
class DropRun:
    """A finished drop: the simulation, its block and energy tables, the block's response
    and the run's facts (grains, steps, step [s], wall time [s])."""

    sim: Simulation
    block: Table
    energy: Table
    summary: ImpactSummary
    report: dict


def run(scene: DropScene | None = None, backend: str = "numba",
        progress: bool = False) -> DropRun:
    """Run the drop until the block rebounds free or ``max_time``."""
    scene = scene or DropScene()
    sim = build(scene, backend, progress)
    blk, eng = BlockRecorder(Every()), EnergyRecorder(Every(steps=20))
    sim.recorders += [blk, eng]
    position0, v0 = sim.block.position.copy(), sim.block.velocity.copy()
    start_energy = sim.energy()
    sim.run(until=When(rebounded) | At(seconds=sim.time + scene.max_time),
            progress="impact" if progress else False)
    e_in = 0.5 * sim.block.mass * float(v0 @ v0)
    summary = ImpactSummary.from_block_table(
        blk.table, position0, v0, sim.block.velocity,
        (sim.energy().balance - start_energy.balance) / e_in, sim.dt, sim.block.mass,
        sim.block.radius)
    report = {"n_grains": len(sim.particles), "steps": sim.step, "dt": sim.dt,
              "seconds": sim.wall_seconds}
    return DropRun(sim, blk.table, eng.table, summary, report)


def plot(table, path) -> None:
    """Block deceleration and penetration against time (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = (table["t"] - table["t"][0]) * 1e3
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(6, 5))
    ax1.plot(t, table["az"] / G, color="C3")
    ax1.set_ylabel("$a_z$ [g]")
    ax1.set_title("Rigid sphere dropped into the settled bed (DEM)")
    ax2.plot(t, (table["z"][0] - table["z"]) * 1e3, color="C0")
    ax2.set_ylabel("$u_z$ [mm]")
    ax2.set_xlabel("t [ms]")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def scene_dict(scene: DropScene) -> dict:
    return {"scene": "drop", **asdict(scene)}
