"""The abstract base classes of every pluggable role (docs/extending.rst).

A component declares its role by the class it derives from; :class:`~rockimpact.Simulation`
calls it in that role's phase. Each class here is the whole contract its callers use:
nothing outside a component touches its other attributes. Methods take named objects and
return named objects; units are SI.
"""

from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, ClassVar

import numpy as np

from .errors import ParameterError

if TYPE_CHECKING:  # annotations only: the roles import no engine
    from .dem.walls import FacetWall
    from .materials import ElasticMaterial


class ContactLaw(ABC):
    """The force of one contact, from its geometry and history.

    A law is one class, a frozen dataclass of its parameters. It supplies four functions as
    class attributes (``force = staticmethod(my_force)``), written once for the scalar
    contact and compiled by Numba, and their NumPy twins, vectorised over K contacts:

    ``force(delta, nx, ny, nz, vx, vy, vz, un, sx, sy, sz, r_eff, m_eff, P, dt)``
        Numba, ``inline="always"``. One contact of overlap ``delta`` > 0 [m] (the kernels
        call the law only for overlapping pairs, and for pairs about to touch or just apart
        if :meth:`damps_near_touch`), unit normal n from the grain to its
        partner, relative velocity v of the grain's contact point at the half step [m/s],
        the normal approach speed ``un`` predicted at the end of the step [m/s] (what a
        dashpot reads: :mod:`rockimpact.dem.laws.slider`), tangential history
        s [m], effective radius ``r_eff`` [m] and mass ``m_eff`` [kg], the law's parameter
        vector ``P`` (:meth:`kernel_parameters`) and the step ``dt`` [s]. Returns
        ``(fx, fy, fz, sx, sy, sz, e_friction, e_damping)``: the force on the grain [N] (its
        partner receives the opposite), the new history [m], and the energy the contact
        dissipated in this step by friction and by viscous damping [J].
    ``force_reference(delta, n, v, un, s, r_eff, m_eff, P, dt)``
        Its NumPy twin: ``delta``, ``un``, ``r_eff``, ``m_eff`` (K,); ``n``, ``v``, ``s``
        (K, 3).
        Returns (force (K, 3), history (K, 3), e_friction, e_damping) with the energies
        summed over the contacts.
    ``energy(delta, sx, sy, sz, r_eff, P)``
        Numba. Elastic energy stored in one contact [J] (0 for ``delta`` <= 0), so that the
        ledger closes.
    ``energy_reference(delta, s, r_eff, P)``
        Its NumPy twin, summed over the contacts.

    The force kernels (:mod:`rockimpact.dem.kernels.forces`) are compiled once per law
    class with that class's functions inlined: a new law needs no kernel edits.
    """

    force: ClassVar[Callable]
    force_reference: ClassVar[Callable]
    energy: ClassVar[Callable]
    energy_reference: ClassVar[Callable]

    #: The functions a law class supplies.
    FUNCTIONS = ("force", "force_reference", "energy", "energy_reference")

    def __new__(cls, *args, **kwargs):
        missing = [n for n in ContactLaw.FUNCTIONS if not callable(getattr(cls, n, None))]
        if missing:
            raise TypeError(f"contact law {cls.__name__} does not define {missing} (class "
                            "attributes: rockimpact.roles.ContactLaw)")
        return super().__new__(cls)

    @abstractmethod
    def kernel_parameters(self, partner: str) -> np.ndarray:
        """The float vector ``P`` the law's functions read, for a contact with ``partner``
        in {"grain", "rigid"} (a wall or the block)."""

    @abstractmethod
    def critical_time_step(self, radius_min: float, mass_min: float) -> float:
        """The critical step [s] of the stiffest contact of the lightest grain (radius
        ``radius_min`` [m], mass ``mass_min`` [kg])."""

    def needs_effective_radius(self) -> bool:
        """Whether ``force`` reads ``r_eff`` (otherwise the pair kernel passes 0 and saves a
        division per contact)."""
        return True

    def needs_effective_mass(self) -> bool:
        """Whether ``force`` reads ``m_eff`` (dashpots; otherwise 0 is passed)."""
        return True

    def has_dashpots(self) -> bool:
        """Whether ``force`` has dashpots, which read ``un``, the approach speed predicted
        at the end of the step (the integrator predicts it only then)."""
        return True

    def damps_near_touch(self) -> bool:
        """Whether the kernels also call ``force`` for contacts within half a step of
        touching, with ``delta`` <= 0 (``-|v_n| dt/2 < delta``), for the dashpot's impulse over
        the part of the step the contact lasts (``spring_dashpot_slider`` does it: no
        spring, no friction). A law with dashpots built on the slider says yes; one that
        cannot take ``delta`` <= 0 keeps the default."""
        return False

    def replace(self, **changes) -> "ContactLaw":
        """The same law with ``changes`` to its parameters (e.g. ``friction=0.35``); a
        parameter the law does not have is refused by name."""
        known = {f.name for f in dataclasses.fields(self)} if dataclasses.is_dataclass(self) else set()
        unknown = sorted(set(changes) - known)
        if unknown:
            raise ParameterError(f"contact law {type(self).__name__} has no parameter(s) "
                                 f"{unknown}; it has {sorted(known)}")
        return dataclasses.replace(self, **changes)


class Generator(ABC):
    """Builds a :class:`~rockimpact.state.ParticleState` offline, before a run.

    A generator whose ``resumable`` is True also takes ``checkpoint`` (a path) in
    :meth:`generate`: it writes its state there as it works and, given one it wrote,
    goes on from it to the packing of the uninterrupted run."""

    #: Whether :meth:`generate` takes ``checkpoint=`` and goes on from it
    resumable = False

    @abstractmethod
    def generate(self, seed: int):
        """A new packing (and its report) for random ``seed``."""


@dataclass
class NodalLoads:
    """Forces on far-field nodes for one step: the DEM's on the interface (the coupler's),
    or any other (a footing, a pulse).

    Attributes
    ----------
    node_ids : (k,) int array
        Far-field nodes that carry a load.
    forces : (k, 3) float array
        Nodal forces [N].
    """

    node_ids: np.ndarray
    forces: np.ndarray


@dataclass
class InterfaceSurface:
    """The far field's surface that faces the grains, as triangles.

    Attributes
    ----------
    nodes : (k,) int array
        The far-field nodes under the surface's vertices.
    triangles : (t, 3) int array
        Vertex indices into ``nodes``, ordered so that (b - a) x (c - a) points towards the
        grains.
    positions : (k, 3) float array
        Where the vertices are now [m].
    """

    nodes: np.ndarray
    triangles: np.ndarray
    positions: np.ndarray


@dataclass
class FarFieldEnergy:
    """A far field's energy ledger [J]: ``kinetic``, ``strain``, the energy its dashpots
    absorbed (``dashpot``, radiated) and the ``external_work`` of every load on it (its
    static loads and the interface's). ``balance`` stays at its initial value."""

    kinetic: float
    strain: float
    dashpot: float
    external_work: float

    @property
    def balance(self) -> float:
        return self.kinetic + self.strain + self.dashpot - self.external_work


class FarField(ABC):
    """The continuum around the DEM box, as the coupler and the recorders use it.

    A backend registers itself by name in :mod:`rockimpact.farfield.backends`, which the
    command line, the scene checks and the docs read.

    Attributes
    ----------
    mesh : FarFieldMesh or None
        The mesh the fields live on, if any (for ParaView output).
    """

    mesh = None

    @abstractmethod
    def stable_time_step(self) -> float:
        """Largest stable step of its scheme [s] (``math.inf`` if none)."""

    def stable_time_step_bound(self) -> float:
        """A cheap lower bound of :meth:`stable_time_step` [s]: when it already exceeds
        every other limit, the exact step need not be computed (the step itself here)."""
        return self.stable_time_step()

    @abstractmethod
    def interface(self, boundary: str = "interface") -> InterfaceSurface:
        """The surface ``boundary`` that faces the grains, where it is now."""

    @abstractmethod
    def node_velocity(self) -> np.ndarray:
        """Nodal velocities (nn, 3) at the last half step [m/s]."""

    @abstractmethod
    def node_displacement(self) -> np.ndarray:
        """Nodal displacements (nn, 3) [m]."""

    @abstractmethod
    def advance(self, dt: float, loads: NodalLoads) -> float:
        """Advance by ``dt`` [s] under the interface ``loads``; returns their work over the
        step [J] (the far field's own measure of it, at its mean nodal velocity)."""

    @abstractmethod
    def energy(self) -> FarFieldEnergy:
        """The ledger after the last step [J]."""


class Absorber(ABC):
    """Damping of a lumped-mass far field: a dashpot coefficient per degree of freedom (the
    far field treats it semi-implicitly, dt/2 C beside the mass)."""

    @abstractmethod
    def coefficients(self, mesh, material: "ElasticMaterial", mass: np.ndarray) -> np.ndarray:
        """Dashpot coefficient per dof (3 nn,) [N s/m] for the far field's ``mesh``,
        ``material`` and lumped ``mass`` per dof (3 nn,) [kg]."""


class Coupler(ABC):
    """Passes grain forces to the far field and the far field's motion back to the walls the
    grains touch.

    Attributes
    ----------
    far_field : FarField
        The far field it couples.
    subcycle : int
        DEM steps per far-field step (the simulation's critical step divides the far
        field's stable step by it).
    """

    far_field: FarField
    subcycle: int = 1

    @property
    @abstractmethod
    def walls(self) -> list["FacetWall"]:
        """The walls the grains see (the simulation adds them to its facet walls)."""

    @property
    @abstractmethod
    def work_sent(self) -> float:
        """Work of the grains on the far field since the start [J]."""

    @abstractmethod
    def advance(self, dt: float) -> None:
        """One DEM step of ``dt`` [s]: send the walls' loads, advance the far field (when its
        clock is due), move the walls with it."""


class Macroelement(ABC):
    """Solves a whole impact from launch conditions (no grains)."""

    @abstractmethod
    def solve(self, launch):
        """The impact's time history and summary for ``launch``."""


class Recorder(ABC):
    """Samples read-only state when its trigger fires.

    Subclasses set ``self.trigger`` (a :class:`~rockimpact.triggers.Trigger`) and implement
    :meth:`record`; ``Simulation`` calls it with a :class:`~rockimpact.simulation.Snapshot`,
    which carries everything a recorder may read (state views, contacts, far-field fields,
    the energy ledgers).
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
    """Changes state or components when its trigger fires, at the start of a step (or at
    once, through :meth:`rockimpact.Simulation.apply`, between runs)."""

    trigger = None

    @abstractmethod
    def apply(self, sim) -> None:
        """Change ``sim``'s state or components through their public attributes (e.g.
        ``sim.law = ...``); the simulation refreshes what depends on them."""
