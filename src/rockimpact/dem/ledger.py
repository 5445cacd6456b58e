"""The energy ledger of the grains and the block.

    balance = kinetic + rotational + elastic + potential + friction + damping - wall_work
              + breakage

Kinetic, rotational and potential energy are read from the state; the elastic energy of the
contacts from the law; friction and damping are booked by the contact kernels each step;
``wall_work`` is the work done on the grains by moving facet walls and by grains of
prescribed motion (``FIXED``), whose own energy is left out; ``breakage`` is the energy the
splits of crushed grains took out of the others (:mod:`rockimpact.dem.crushing`: the
fines' share of the parents' kinetic and potential energy, and the contacts' elastic energy
the inscribed fragments released). In an exact integration the
balance stays at its initial value; its drift is the ledger's ``error``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class EnergyBudget:
    """The energy ledger of the grains and the block [J] (module docstring); ``error`` is the
    balance's drift since the start of the first run."""

    kinetic: float
    rotational: float
    elastic: float
    potential: float
    friction: float
    damping: float
    wall_work: float
    breakage: float = 0.0
    error: float = 0.0

    @property
    def balance(self) -> float:
        return (self.kinetic + self.rotational + self.elastic + self.potential + self.friction
                + self.damping - self.wall_work + self.breakage)


class GrainLedger:
    """The booked terms of the ledger: friction and damping dissipated [J], work of walls and
    of grains of prescribed motion on the grains [J], the energy taken by breakage [J], and the
    balance at the start."""

    breakage = 0.0  # a ledger pickled before breakage was booked reads back with none

    def __init__(self, kernels):
        self.kernels = kernels  # grain_energies: Numba (dem.kernels), or its NumPy twin
        self.friction = 0.0
        self.damping = 0.0
        self.wall_work = 0.0
        self.breakage = 0.0
        self.start: float | None = None
        self._fixed_power = 0.0

    def book(self, friction: float = 0.0, damping: float = 0.0, wall_work: float = 0.0,
             breakage: float = 0.0) -> None:
        """Add a step's dissipation [J], wall work [J] and breakage [J]."""
        self.friction += friction
        self.damping += damping
        self.wall_work += wall_work
        self.breakage += breakage

    def book_fixed_power(self, power: float, dt: float) -> None:
        """Grains of prescribed motion act like moving walls: the power they deliver to the
        rest, -(contact force on them) . v [W], integrated over ``dt`` [s] by the trapezoidal
        rule (velocity Verlet's rule for the kinetic energy)."""
        self.wall_work += 0.5 * (self._fixed_power + power) * dt
        self._fixed_power = power

    def budget(self, particles, block, gravity: np.ndarray, elastic: float) -> EnergyBudget:
        """The ledger now, with the contacts' ``elastic`` energy [J]."""
        p = particles
        # grains of prescribed motion are drivers, booked as work
        kin, rot, pot = self.kernels.grain_energies(p.mass, p.inertia, p.velocity,
                                                    p.angular_velocity, p.position, p.flags,
                                                    np.asarray(gravity, dtype=np.float64))
        if block is not None:
            kin += 0.5 * block.mass * float(block.velocity @ block.velocity)
            rot += 0.5 * block.inertia * float(block.angular_velocity @ block.angular_velocity)
            pot -= block.mass * float(block.position @ gravity)
        budget = EnergyBudget(kin, rot, elastic, pot, self.friction, self.damping,
                              self.wall_work, self.breakage)
        if self.start is not None:
            budget.error = budget.balance - self.start
        return budget
