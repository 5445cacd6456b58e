"""The abstract base classes of every pluggable role (docs/extending.rst).

A component declares its role by the class it derives from; :class:`~rockimpact.Simulation`
calls it in that role's phase. Methods take named objects and return named objects.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np


class ContactLaw(ABC):
    """Forces and torques from contact geometry and history.

    The law is a set of numbers for the kernels (:meth:`kernel_parameters`), one vector per
    kind of partner: another grain, or a rigid body (a wall or the block). The kernels in
    :mod:`rockimpact.dem.kernels` evaluate every law; the law only configures them.
    """

    @abstractmethod
    def kernel_parameters(self, partner: str) -> np.ndarray:
        """The (8,) float vector of the kernels for ``partner`` in {"grain", "rigid"}."""

    @abstractmethod
    def critical_time_step(self, radius_min: float, mass_min: float) -> float:
        """The critical step [s] of the stiffest, lightest contact of the assembly."""


class Generator(ABC):
    """Builds a :class:`~rockimpact.state.ParticleState` offline, before a run."""

    @abstractmethod
    def generate(self, seed: int):
        """A new packing (and its report) for random ``seed``."""


@dataclass
class InterfaceLoads:
    """Loads the DEM puts on the far field in one step.

    Attributes
    ----------
    node_ids : (k,) int array
        Far-field nodes that carry a load.
    forces : (k, 3) float array
        Nodal forces [N].
    """

    node_ids: np.ndarray
    forces: np.ndarray


class FarField(ABC):
    """Advances the elastic continuum around the DEM box by one step."""

    @abstractmethod
    def stable_time_step(self) -> float:
        """Largest stable step of the explicit scheme [s]."""

    @abstractmethod
    def advance(self, dt: float, loads: InterfaceLoads) -> None:
        """Advance by ``dt`` [s] under the interface ``loads``."""


class Absorber(ABC):
    """Boundary damping of the far field."""

    @abstractmethod
    def damping_forces(self, velocity: np.ndarray) -> np.ndarray:
        """Nodal dashpot forces [N] for nodal ``velocity`` [m/s]."""


class Coupler(ABC):
    """Passes grain forces to the far field and the far field's motion back to wall facets."""

    @abstractmethod
    def send(self, sim) -> InterfaceLoads:
        """Interface loads from the grains' forces on the wall facets of the last step."""

    @abstractmethod
    def receive(self, sim) -> None:
        """Move the wall facets with the far field's interface nodes."""

    def advance(self, sim, dt: float) -> None:
        """One exchange of a step of ``dt`` [s]: send, advance ``sim.farfield``, receive."""
        sim.farfield.advance(dt, self.send(sim))
        self.receive(sim)


class Macroelement(ABC):
    """Solves a whole impact from launch conditions (no grains)."""

    @abstractmethod
    def solve(self, launch):
        """The impact's time history and summary for ``launch``."""


class Recorder(ABC):
    """Samples read-only state when its trigger fires.

    Subclasses set ``self.trigger`` (a :class:`~rockimpact.triggers.Trigger`) and implement
    :meth:`record`; ``Simulation`` calls it with a :class:`~rockimpact.simulation.Snapshot`.
    """

    trigger = None

    @abstractmethod
    def record(self, snapshot) -> None:
        """Store what this recorder measures from ``snapshot``."""

    def finish(self, snapshot) -> None:
        """Called at the end of every ``Simulation.run``, also one stopped by an exception
        such as Ctrl-C (e.g. to record the last state or close a file). It may be called more
        than once, and ``record`` may follow it in a later run."""


class Operation(ABC):
    """Changes state when its trigger fires, at the start of a step."""

    trigger = None

    @abstractmethod
    def apply(self, sim) -> None:
        """Change ``sim``'s state or components."""
