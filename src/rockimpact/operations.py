"""Operations that any scene may use: change the contact law or create the block, on a
trigger or between runs (:meth:`rockimpact.Simulation.apply`)."""

from __future__ import annotations

import math

import numpy as np

from .errors import ParameterError, check_nonnegative, check_positive, check_range
from .dem.block import launch_velocity, sphere_block
from .dem.neighbours import FAST_SKIN_STEPS, check_fast_skin
from .roles import ContactLaw, Operation
from .triggers import Trigger


class SetLaw(Operation):
    """Replace the contact law of every contact by ``law``."""

    def __init__(self, law: ContactLaw, trigger: Trigger | None = None):
        self.law, self.trigger = law, trigger

    def apply(self, sim) -> None:
        sim.law = self.law


class RaiseFriction(Operation):
    """Set the law's Coulomb friction to ``friction`` [-] (the paper raises mu0 to mu once
    the stratum is in place)."""

    def __init__(self, friction: float, trigger: Trigger | None = None):
        check_nonnegative("friction", friction, "-")
        self.friction, self.trigger = float(friction), trigger

    def apply(self, sim) -> None:
        sim.law = sim.law.replace(friction=self.friction)


class SetRestitution(Operation):
    """Set the restitution of the law's contact dashpots to ``restitution`` [-] (1: none,
    the paper's impact; below 1 to let a packing settle), and their scheme to ``dashpot``
    ("second-order" or "half-step", :class:`~rockimpact.LinearCoulomb`) unless None."""

    def __init__(self, restitution: float, trigger: Trigger | None = None,
                 dashpot: str | None = None):
        check_range("restitution", restitution, 0.0, 1.0, "-")
        self.restitution, self.trigger, self.dashpot = float(restitution), trigger, dashpot

    def apply(self, sim) -> None:
        changes = {"restitution": self.restitution}
        if self.dashpot is not None:
            changes["dashpot"] = self.dashpot
        sim.law = sim.law.replace(**changes)


class SetFastSkin(Operation):
    """Give the grains that are fast at a rebuild their own Verlet skins, up to
    ``fast_skin`` x the common one [-] (1: one skin for all), of what they travel in
    ``fast_skin_steps`` steps [-] (:mod:`rockimpact.dem.neighbours`); from the next rebuild
    on. The lists then hold more pairs apart and are rebuilt less often: the results move
    by round-off alone."""

    def __init__(self, fast_skin: float, fast_skin_steps: float = FAST_SKIN_STEPS,
                 trigger: Trigger | None = None):
        check_fast_skin(fast_skin, fast_skin_steps)
        self.fast_skin, self.fast_skin_steps = float(fast_skin), float(fast_skin_steps)
        self.trigger = trigger

    def apply(self, sim) -> None:
        sim.neighbours.set_fast_skin(self.fast_skin, self.fast_skin_steps)


def resting_height(particles, center_xy, radius: float) -> float:
    """Height [m] of the centre of a sphere of ``radius`` [m] lowered vertically at
    ``center_xy`` [m] until it touches its first grain: max of z_g + sqrt((R + r)^2 - rho^2)."""
    rho2 = np.sum((particles.position[:, :2] - np.asarray(center_xy)) ** 2, axis=1)
    reach2 = (radius + particles.radius) ** 2
    under = rho2 < reach2
    if not under.any():
        raise ParameterError(f"no grain lies under a sphere of radius {radius:g} m at "
                             f"(x, y) = {tuple(float(c) for c in center_xy)} [m]")
    return float(np.max(particles.position[under, 2] + np.sqrt(reach2[under] - rho2[under])))


class LaunchBlock(Operation):
    """Create the block in contact with the stratum: a sphere of ``radius`` [m] and ``mass``
    [kg] lowered at ``center_xy`` [m] onto the first grain it meets (a micrometre above it),
    launched at V0 = sqrt(2 g H) from the fall ``height`` [m], inclined ``theta0`` [rad]
    from the downward vertical towards +x.

    Attributes (after it applied): ``position`` and ``velocity`` of the launch [m, m/s].
    """

    def __init__(self, radius: float, mass: float, height: float, theta0: float = 0.0,
                 center_xy=(0.0, 0.0), trigger: Trigger | None = None):
        check_positive("block radius", radius, "m")
        check_positive("block mass", mass, "kg")
        check_nonnegative("height", height, "m")
        check_range("theta0", theta0, 0.0, 0.5 * math.pi, "rad")
        self.radius, self.mass, self.height, self.theta0 = radius, mass, height, theta0
        self.center_xy = np.asarray(center_xy, dtype=float).reshape(2)
        self.trigger = trigger
        self.position = self.velocity = None

    def apply(self, sim) -> None:
        z_c = resting_height(sim.particles, self.center_xy, self.radius) + 1e-6
        self.position = np.array([*self.center_xy, z_c])
        self.velocity = launch_velocity(self.height, self.theta0)
        sim.add_block(sphere_block(self.radius, self.mass, self.position, self.velocity))
