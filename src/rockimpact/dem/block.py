"""The rigid block: a sphere with six degrees of freedom, kept out of the grain grid.

It is tested against its own candidate grains (dem/neighbours.py). Its contacts use the
grains' law with the block as a rigid partner of radius R: with the size-scaled linear
rule k_n = 4 (K_n/D) R*, R* = r R / (r + R) (dem/laws/linear.py); its mass enters the
effective mass m* = m_g m / (m_g + m) of the dashpots.
"""

from __future__ import annotations

import math

import numpy as np

from .. import constants
from ..errors import check_nonnegative, check_range
from ..state import BlockState


def launch_velocity(height: float, theta: float, g: float = constants.GRAVITY) -> np.ndarray:
    """Velocity (3,) [m/s] of a block that fell ``height`` [m], inclined ``theta`` [rad] from
    the downward vertical towards +x: V0 = sqrt(2 g H)."""
    check_nonnegative("height", height, "m")
    check_range("theta", theta, 0.0, 0.5 * math.pi, "rad")
    v0 = math.sqrt(2.0 * g * height)
    return np.array([v0 * math.sin(theta), 0.0, -v0 * math.cos(theta)])


def sphere_block(radius: float, mass: float, position, velocity=(0.0, 0.0, 0.0),
                 angular_velocity=(0.0, 0.0, 0.0)) -> BlockState:
    """A solid sphere block of ``radius`` [m] and ``mass`` [kg] (I = 2/5 m R^2) at
    ``position`` [m] moving with ``velocity`` [m/s]."""
    return BlockState(position=np.asarray(position, float), velocity=np.asarray(velocity, float),
                      radius=radius, mass=mass, angular_velocity=np.asarray(angular_velocity, float))


def rebounded(sim) -> bool:
    """Whether the block of ``sim`` moves up and nothing touches it (an impact's end)."""
    b = sim.block
    return b.velocity[2] > 0 and np.linalg.norm(b.force) == 0.0
