"""The contact phase of a step: every contact's force under one law, and their gather.

:class:`ContactForces` owns the contact law and the kernels compiled for it, the planes'
arrays and the buffers that carry the block's and the facets' loads on the grains to the
gather. Replacing the law (``forces.law = ...``) recompiles nothing it already has and
re-reads its parameters.
"""

from __future__ import annotations

import numpy as np

from ..roles import ContactLaw
from . import kernels as numba_kernels
from . import reference as numpy_kernels
from .walls import FacetWall, Plane

BACKENDS = {"numba": numba_kernels, "numpy": numpy_kernels}


class ContactForces:
    """Contacts of the grains with each other, the planes, the block and the facet walls.

    Parameters
    ----------
    law : ContactLaw
        The law of every contact.
    planes : list of Plane
    n_grains : int
    external : bool
        Whether a block or facet walls load the grains (sizes the buffers).
    backend : {"numba", "numpy"}
    """

    def __init__(self, law: ContactLaw, planes: list[Plane], n_grains: int, external: bool,
                 backend: str):
        self.backend = backend
        self._kernel_backend = BACKENDS[backend]
        self.planes = planes
        self.external = external
        rows = n_grains if external else 1
        self.ext_force, self.ext_torque = np.zeros((rows, 3)), np.zeros((rows, 3))
        self.block_load = np.zeros(6)  # the grains' force and torque on the block
        self.rotate = True
        self.law = law

    # ------------------------------------------------------------------ components
    @property
    def law(self) -> ContactLaw:
        return self._law

    @law.setter
    def law(self, law: ContactLaw) -> None:
        if not isinstance(law, ContactLaw):
            raise TypeError(f"a contact law must derive from rockimpact.roles.ContactLaw, "
                            f"got {type(law).__name__}")
        self._law = law
        self.kernels = self._kernel_backend.for_law(law)
        self.refresh(self.rotate)

    def refresh(self, rotate: bool) -> None:
        """Re-read the law's parameters and the planes; ``rotate``: whether any grain may
        rotate (the kernels skip the torques otherwise)."""
        law = self._law
        self.rotate = bool(rotate)
        self._P_grain = law.kernel_parameters("grain")
        self._P_rigid = law.kernel_parameters("rigid")
        self._use_r = bool(law.needs_effective_radius())
        self._use_m = bool(law.needs_effective_mass())
        self._near = bool(law.damps_near_touch())
        #: Whether the law has dashpots, which read the velocities predicted at the end of
        #: the step (:class:`~rockimpact.dem.integrator.VelocityVerlet`)
        self.dashpots = bool(law.has_dashpots())
        self._plane_point, self._plane_normal = self.plane_geometry()

    def plane_geometry(self) -> tuple[np.ndarray, np.ndarray]:
        """The planes' points [m] and unit normals, (n_planes, 3) each."""
        return (np.array([q.point for q in self.planes]).reshape(-1, 3),
                np.array([q.normal for q in self.planes]).reshape(-1, 3))

    def add_external(self, n_grains: int) -> None:
        """Size the external-load buffers for a block or walls added to a running scene."""
        if not self.external:
            self.external = True
            self.ext_force, self.ext_torque = np.zeros((n_grains, 3)), np.zeros((n_grains, 3))

    # ------------------------------------------------------------------ the phase
    def compute(self, dt: float, particles, contacts, block, walls: list[FacetWall],
                predicted: tuple):
        """Grain-grain, block and facet contacts at the drifted positions (``dt`` = 0: forces
        only, histories kept); ``predicted`` = (grains', block's) end-of-step velocities
        [m/s] for the dashpots. Returns the step's friction and damping [J] and the work of
        each facet wall on the grains [J]."""
        k, p, c = self.kernels, particles, contacts
        vel_p, bvel_p = predicted
        ef, ed = k.pair_forces(p.position, p.velocity, p.angular_velocity, p.radius, p.mass,
                               c.offsets, c.partners, c.shear, c.pair_force, c.active,
                               p.force, p.torque, self._P_grain, dt, self.rotate, self._use_r,
                               self._use_m, vel_p, self.dashpots, self._near)
        if block is not None:
            b = block
            bf, bd = k.block_forces(p.position, p.velocity, p.angular_velocity, p.radius, p.mass,
                                    c.block_grains, c.block_shear, b.position, b.velocity,
                                    b.angular_velocity, b.radius, b.mass, self._P_rigid, dt,
                                    self.ext_force, self.ext_torque, self.rotate,
                                    self.block_load, vel_p, bvel_p, self.dashpots,
                                    self._near)
            ef += bf
            ed += bd
        works = []
        for wall, fc in zip(walls, c.facets):
            wall.vertex_force[...] = 0.0
            wf, wd, power = k.facet_forces(p.position, p.velocity, p.angular_velocity, p.radius,
                                           p.mass, fc.grain, fc.facet, fc.shear, wall.vertices,
                                           wall.vertex_velocity, wall.triangles, self._P_rigid,
                                           dt, self.ext_force, self.ext_torque,
                                           wall.vertex_force, self.rotate, vel_p,
                                           self.dashpots)
            ef += wf
            ed += wd
            works.append(wall.book_work(power, dt))
        return ef, ed, works

    def gather_kick(self, dt: float, particles, contacts, inv_mass, inv_inertia,
                    gravity, vel_p) -> tuple[float, float, float]:
        """Resultants on the grains (pairs' partner share, planes, the block's and facets'
        loads, gravity) and the second half-kick, fused in one pass over the grains
        (``vel_p``: the end-of-step velocities the planes' dashpots read [m/s]).
        Returns (friction, damping) of the plane contacts [J] and a checksum that is not
        finite as soon as a grain is not."""
        p, c = particles, contacts
        return self.kernels.gather_kick(
            p.velocity, p.angular_velocity, p.position, p.radius, p.mass, inv_mass,
            inv_inertia, p.flags, p.force, p.torque, c.t_offsets, c.t_pairs, c.pair_force,
            self._plane_point, self._plane_normal, c.plane_shear, c.planes_near(),
            self._P_rigid,
            self.ext_force, self.ext_torque, self.external, gravity, dt, self.rotate,
            vel_p, self.dashpots, self._near)

    # ------------------------------------------------------------------ measures
    def elastic_energy(self, particles, contacts, block, walls: list[FacetWall]) -> float:
        """Elastic energy stored in every contact now [J]."""
        p, c, energy = particles, contacts, self.kernels.energy
        e = self.kernels.pair_elastic_energy(p.position, p.radius, c.offsets, c.partners,
                                             c.shear, self._P_grain)
        for w in range(len(self.planes)):
            dist = (p.position - self._plane_point[w]) @ self._plane_normal[w]
            e += energy(p.radius - dist, c.plane_shear[:, w], p.radius, self._P_rigid)
        if block is not None and c.block_grains.size:
            g, b = c.block_grains, block
            delta = p.radius[g] + b.radius - np.linalg.norm(p.position[g] - b.position, axis=1)
            e += energy(delta, c.block_shear, p.radius[g] * b.radius / (p.radius[g] + b.radius),
                        self._P_rigid)
        for wall, fc in zip(walls, c.facets):
            if fc.grain.size:
                e += self.kernels.facet_elastic_energy(p.position, p.radius, fc.grain, fc.facet,
                                                       fc.shear, wall.vertices, wall.triangles,
                                                       self._P_rigid)
        return float(e)
