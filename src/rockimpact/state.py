"""State: structure-of-arrays dataclasses that the kernels change in place.

Each field has one writer per phase of :meth:`rockimpact.Simulation.run`; recorders see
read-only views (:func:`read_only`).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field, fields

import numpy as np

from .errors import ParameterError, check_positive
from .flags import FIXED, NO_ROTATION  # noqa: F401 (FIXED is re-exported here)


def _vec(a, n, name):
    a = np.ascontiguousarray(a, dtype=np.float64)
    if a.shape != (n, 3):
        raise ParameterError(f"{name} must have shape ({n}, 3), got {a.shape}")
    return a


@dataclass
class ParticleState:
    """n spherical grains, one row each.

    Attributes
    ----------
    position : (n, 3) float array
        Centres [m].
    velocity : (n, 3) float array
        Translational velocities [m/s].
    angular_velocity : (n, 3) float array
        Angular velocities [rad/s].
    radius : (n,) float array
        Radii [m].
    mass : (n,) float array
        Masses [kg].
    inertia : (n,) float array
        Moments of inertia about the centre [kg m2] (2/5 m r^2 for a solid sphere).
    force : (n, 3) float array
        Resultant force of the last step [N], gravity included.
    torque : (n, 3) float array
        Resultant torque of the last step [N m].
    flags : (n,) uint8 array
        Bit field: ``FIXED`` (prescribed motion: the grain keeps its velocity and the power
        it delivers is booked as work of moving walls), ``NO_ROTATION``.
    ids : (n,) int64 array
        Permanent identifiers; rows are re-sorted in space at neighbour rebuilds, ids are not.
    """

    position: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    force: np.ndarray
    torque: np.ndarray
    flags: np.ndarray
    ids: np.ndarray

    @classmethod
    def spheres(cls, position, radius, density: float, velocity=None, rotation: bool = True):
        """Solid spheres of ``density`` [kg/m3] at ``position`` [m] with ``radius`` [m].

        ``rotation=False`` sets :data:`NO_ROTATION` on every grain.
        """
        position = np.atleast_2d(np.asarray(position, dtype=np.float64))
        n = position.shape[0]
        radius = np.broadcast_to(np.asarray(radius, dtype=np.float64), (n,)).copy()
        check_positive("radius", radius, "m")
        check_positive("density", density, "kg/m3")
        mass = 4.0 / 3.0 * math.pi * radius**3 * density
        state = cls(
            position=position.copy(),
            velocity=np.zeros((n, 3)) if velocity is None else np.array(velocity, dtype=np.float64),
            angular_velocity=np.zeros((n, 3)),
            radius=radius,
            mass=mass,
            inertia=0.4 * mass * radius**2,
            force=np.zeros((n, 3)),
            torque=np.zeros((n, 3)),
            flags=np.full(n, 0 if rotation else NO_ROTATION, dtype=np.uint8),
            ids=np.arange(n, dtype=np.int64),
        )
        state.validate()
        return state

    def __len__(self) -> int:
        return self.radius.shape[0]

    def validate(self) -> None:
        """Check shapes, positivity, finiteness and unique ids; raise :class:`ParameterError`."""
        n = len(self)
        for name in ("position", "velocity", "angular_velocity", "force", "torque"):
            setattr(self, name, _vec(getattr(self, name), n, name))
        for name in ("mass", "inertia", "flags", "ids"):
            if np.shape(getattr(self, name)) != (n,):
                raise ParameterError(f"{name} must have shape ({n},), got {np.shape(getattr(self, name))}")
        if np.unique(self.ids).size != n:
            raise ParameterError("grain ids must be unique (they key the contact histories)")
        check_positive("radius", self.radius, "m")
        check_positive("mass", self.mass, "kg")
        check_positive("inertia", self.inertia, "kg m2")
        for name, unit in (("position", "m"), ("velocity", "m/s"), ("angular_velocity", "rad/s")):
            arr = getattr(self, name)
            if not np.isfinite(arr).all():
                row = int(np.flatnonzero(~np.isfinite(arr).all(axis=1))[0])
                raise ParameterError(f"{name} of grain {row} is not finite: {arr[row]} [{unit}]")
        self.flags = np.ascontiguousarray(self.flags, dtype=np.uint8)
        self.ids = np.ascontiguousarray(self.ids, dtype=np.int64)

    def permute(self, order: np.ndarray) -> None:
        """Re-order every row in place: new row k is old row ``order[k]``."""
        for f in fields(self):
            arr = getattr(self, f.name)
            # np.take: three times the speed of arr[order] on (n, 3) rows, the same rows
            arr[...] = np.take(arr, order, axis=0)

    @classmethod
    def joined(cls, *parts: "ParticleState") -> "ParticleState":
        """The grains of ``parts``, one after the other (ids as they are)."""
        return cls(**{f.name: np.concatenate([getattr(p, f.name) for p in parts])
                      for f in fields(cls)})

    def subset(self, rows) -> "ParticleState":
        """The grains of ``rows`` (an index or a boolean mask), copied."""
        return ParticleState(**{f.name: getattr(self, f.name)[rows] for f in fields(self)})

    def copy(self) -> "ParticleState":
        return ParticleState(**{f.name: getattr(self, f.name).copy() for f in fields(self)})

    def may_rotate(self) -> bool:
        """Whether any grain may rotate (lacks :data:`NO_ROTATION`)."""
        return bool(np.any((self.flags & NO_ROTATION) == 0))

    def view(self) -> "ParticleState":
        """Read-only views of every field (what recorders see)."""
        return ParticleState(**{f.name: read_only(getattr(self, f.name)) for f in fields(self)})


@dataclass
class BlockState:
    """The rigid block: a sphere of radius R and mass m with six degrees of freedom.

    Attributes
    ----------
    position, velocity : (3,) float arrays
        Centre of mass [m] and its velocity [m/s].
    angular_velocity : (3,) float array
        [rad/s].
    rotation : (3,) float array
        Accumulated rotation vector, the time integral of the angular velocity [rad].
    radius : float
        R [m].
    mass : float
        m [kg].
    inertia : float
        Moment of inertia of the sphere [kg m2] (2/5 m R^2 by default).
    force, torque : (3,) float arrays
        The grains' (and walls') action on the block in the last step [N], [N m]; gravity
        excluded, so ``force / mass`` is what an embedded accelerometer reads.
    """

    position: np.ndarray
    velocity: np.ndarray
    radius: float
    mass: float
    inertia: float = 0.0
    angular_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotation: np.ndarray = field(default_factory=lambda: np.zeros(3))
    force: np.ndarray = field(default_factory=lambda: np.zeros(3))
    torque: np.ndarray = field(default_factory=lambda: np.zeros(3))

    _VECTORS = ("position", "velocity", "angular_velocity", "rotation", "force", "torque")

    def __post_init__(self):
        check_positive("block radius", self.radius, "m")
        check_positive("block mass", self.mass, "kg")
        if self.inertia == 0.0:
            self.inertia = 0.4 * self.mass * self.radius**2
        check_positive("block inertia", self.inertia, "kg m2")
        for name in self._VECTORS:
            arr = np.array(getattr(self, name), dtype=np.float64).reshape(3)
            if not np.isfinite(arr).all():
                raise ParameterError(f"block {name} is not finite: {arr}")
            setattr(self, name, arr)

    def copy(self) -> "BlockState":
        """A copy of its vectors (not checked again: a snapshot takes one every step)."""
        out = copy.copy(self)
        for name in self._VECTORS:
            setattr(out, name, getattr(self, name).copy())
        return out


@dataclass
class FacetContacts:
    """Candidate grain-facet pairs of one facet wall, sorted by grain.

    Attributes
    ----------
    grain, facet : (L,) int64 arrays
    shear : (L, 3) float array
        Tangential spring displacement [m].
    """

    grain: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    facet: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    shear: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))


@dataclass
class ContactState:
    """Persistent contacts: the Verlet pair list and every history that rides on it.

    The half pair list is stored as CSR rows: the partners of grain i are
    ``partners[offsets[i]:offsets[i + 1]]`` (all > i). Histories are aligned with their
    lists and carried over, by grain ids, when the lists are rebuilt.

    Attributes
    ----------
    offsets : (n + 1,) int64 array
    partners : (M,) int64 array
    shear : (M, 3) float array
        Tangential spring displacement of each pair [m].
    pair_force : (M, 6) or (M, 3) float array
        Per-pair buffer: force on the row grain [N], torque on the partner [N m]; the
        force's 3 columns alone where no grain rotates (:meth:`pair_force_columns`: half
        the memory the gather reads).
    active : (M,) uint8 array
        1 where the pair is in contact (its ``pair_force`` is current), 2 where it is
        within half a step of touching and only a second-order dashpot acts
        (:mod:`rockimpact.dem.laws.slider`), 0 apart.
    t_offsets, t_pairs : int64 arrays
        Transposed index: the pairs whose partner is grain j are
        ``t_pairs[t_offsets[j]:t_offsets[j + 1]]`` (race-free gather).
    plane_shear : (n, n_planes, 3) float array
        Tangential history of each grain against each plane [m].
    plane_near : (n, n_planes) uint8 array
        1 where the grain was within its radius plus the skin of the plane at the last
        rebuild, or held a spring with it; the force kernels look at those (grain, plane)
        alone. A grain moves at most half the skin between rebuilds (and less than a skin in
        one step, as the pair list assumes), so one left out can neither touch its plane,
        nor come within a step's approach of it, nor hold a spring with it. Every grain is
        marked (:meth:`planes_near`) until a rebuild that knows the planes.
    block_grains : (K,) int64 array
        Candidate grains of the block contact list.
    block_shear : (K, 3) float array
        [m].
    facets : list of FacetContacts
        One candidate list per facet wall.
    reference_position : (n, 3) float array
        Grain positions at the last rebuild [m] (the skin criterion).
    skin_widening : (n,) float array or None
        How much wider than the common half-skin each grain's own is [m]
        (:mod:`rockimpact.dem.neighbours`, fast grains); None for one skin.
    skin_weight : (n,) float array or None
        (h / h_i)^2, the common half-skin over the grain's own [-]: the drift's weight of
        each squared displacement in the rebuild criterion (:meth:`drift_weight`).
    """

    offsets: np.ndarray = field(default_factory=lambda: np.zeros(1, dtype=np.int64))
    partners: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    shear: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    pair_force: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    active: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.uint8))
    t_offsets: np.ndarray = field(default_factory=lambda: np.zeros(1, dtype=np.int64))
    t_pairs: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    plane_shear: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 3)))
    plane_near: np.ndarray | None = None
    block_grains: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    block_shear: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    facets: list = field(default_factory=list)
    reference_position: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    skin_widening: np.ndarray | None = None
    skin_weight: np.ndarray | None = None

    @property
    def n_pairs(self) -> int:
        return int(self.partners.shape[0])

    def __setstate__(self, state: dict) -> None:
        """A state pickled before :attr:`plane_near` existed (a checkpoint of an older
        version) marks every grain; one pickled before the grains' own skins has one
        skin."""
        state.setdefault("plane_near", None)
        state.setdefault("skin_widening", None)
        state.setdefault("skin_weight", None)
        self.__dict__.update(state)

    def drift_weight(self, n: int) -> np.ndarray:
        """:attr:`skin_weight`, ones (one skin) where there is none or it does not fit the
        ``n`` grains."""
        if self.skin_weight is None or self.skin_weight.shape[0] != n:
            self.skin_weight = np.ones(n)
        return self.skin_weight

    def planes_near(self) -> np.ndarray:
        """:attr:`plane_near`, every grain marked where there is none (new planes, an old
        checkpoint) or it does not fit ``plane_shear`` (the grains changed since the last
        rebuild)."""
        if self.plane_near is None or self.plane_near.shape != self.plane_shear.shape[:2]:
            self.plane_near = np.ones(self.plane_shear.shape[:2], dtype=np.uint8)
        return self.plane_near

    @staticmethod
    def pair_force_columns(rotate: bool) -> int:
        """The columns of ``pair_force``: 6, or 3 where no grain may rotate (``rotate``
        False, :meth:`ParticleState.may_rotate`)."""
        return 6 if rotate else 3

    def fit_pair_force(self, rotate: bool) -> None:
        """Give ``pair_force`` the torque columns once a grain may rotate (``rotate``: an
        operation cleared NO_ROTATION since the last rebuild); the forces stay, the torques
        start at zero (the next step computes them)."""
        columns = self.pair_force_columns(rotate)
        if self.pair_force.shape[1] < columns:
            wide = np.zeros((self.pair_force.shape[0], columns))
            wide[:, :self.pair_force.shape[1]] = self.pair_force
            self.pair_force = wide

    def pair_rows(self) -> np.ndarray:
        """The row grain of every pair, (M,) int64."""
        return np.repeat(np.arange(self.offsets.shape[0] - 1), np.diff(self.offsets))

    def view(self) -> "ContactState":
        """Read-only views of every list and history (what recorders see)."""
        self.planes_near()
        out = {f.name: read_only(getattr(self, f.name)) for f in fields(self) if f.name != "facets"}
        facets = [FacetContacts(*(read_only(getattr(fc, f.name)) for f in fields(fc)))
                  for fc in self.facets]
        return ContactState(**out, facets=facets)


def read_only(arr: np.ndarray | None) -> np.ndarray | None:
    """A view of ``arr`` that cannot be written through (None stays None)."""
    if arr is None:
        return None
    view = arr.view()
    view.flags.writeable = False
    return view
