"""Velocity Verlet for the grains, the block and the facet walls, synchronised at the end of
every step::

    first half:   v += dt/2 F/m,  w += dt/2 T/I,  x += dt v      (grains, block; walls move)
    (contact forces at the new positions)
    second half:  v += dt/2 F/m,  w += dt/2 T/I                   (grains, block)

Where the contact law has dashpots, every body's velocity at the end of the step is
predicted after the drift (and after a neighbour rebuild, which re-sorts the grains),
v(t + dt/2) + dt/2 F(t)/m (:meth:`VelocityVerlet.predict`); the dashpots read it, so that
they are second order (:mod:`rockimpact.dem.laws.slider`).

The tangential spring of a contact grows by v_t(t + dt/2) dt, which is exactly the relative
displacement of the drift, so the spring and the motion stay synchronised at every size
ratio (Vyas et al. 2025, Comput. Phys. Commun. 310, 109524). The grains' second half-kick
is fused with the gather of their forces (:meth:`ContactForces.gather_kick`).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import NonFiniteError
from ..flags import FIXED
from .interactions import BACKENDS
from .ledger import GrainLedger


class VelocityVerlet:
    """The integrator. It keeps the grains' inverse masses and inertias and the rows of the
    grains of prescribed motion, re-read by :meth:`refresh` when the grains change.

    Parameters
    ----------
    gravity : (3,) float array
        [m/s2].
    backend : {"numba", "numpy"}
    """

    def __init__(self, gravity: np.ndarray, backend: str):
        self.gravity = gravity
        self.kernels = BACKENDS[backend]
        #: Whether the step predicts the end-of-step velocities (the law has dashpots)
        self.predict_velocities = False

    def refresh(self, particles) -> None:
        p = particles
        self.inv_mass = 1.0 / p.mass
        self.inv_inertia = 1.0 / p.inertia
        self.fixed = np.flatnonzero(p.flags & FIXED)
        if getattr(self, "_predicted", np.zeros(0)).shape != p.velocity.shape:
            self._predicted = np.zeros_like(p.velocity)
        self._block_predicted = np.zeros(3)

    def predict(self, dt: float, particles, block) -> None:
        """Predict the grains' and the block's velocities at the end of the step from the
        last forces, v + dt/2 F/m, after the drift (:meth:`predicted` returns them)."""
        p = particles
        self.kernels.predict_velocity(p.velocity, p.force, self.inv_mass, p.flags, dt,
                                      self._predicted)
        if block is not None:
            b = block
            self._block_predicted[...] = b.velocity + 0.5 * dt * (b.force / b.mass
                                                                  + self.gravity)

    def predicted(self, particles, block, dt: float) -> tuple[np.ndarray, np.ndarray | None]:
        """The grains' (n, 3) and the block's (3,) velocities predicted at the end of this
        step [m/s] (:meth:`predict`); their velocities themselves where nothing is
        predicted or for forces without a step (``dt`` = 0)."""
        if not self.predict_velocities or dt == 0.0:
            return particles.velocity, None if block is None else block.velocity
        return self._predicted, None if block is None else self._block_predicted

    def first_half(self, dt: float, particles, contacts, block, walls, step: int) -> float:
        """Half-kick and drift of grains and block, move the walls; returns the largest
        displacement of a grain or a wall since the last neighbour rebuild [m], a grain's
        scaled to the common half-skin by its own
        (:attr:`~rockimpact.state.ContactState.skin_weight`)."""
        p = particles
        dmax2, check = self.kernels.drift(p.position, p.velocity, p.angular_velocity, p.force,
                                          p.torque, self.inv_mass, self.inv_inertia, p.flags,
                                          contacts.reference_position,
                                          contacts.drift_weight(len(p)), dt)
        if not math.isfinite(check):
            raise_non_finite(p, step)
        wall_disp = max([wall.advance(dt) for wall in walls], default=0.0)
        if block is not None:
            b = block
            b.velocity += 0.5 * dt * (b.force / b.mass + self.gravity)
            b.angular_velocity += 0.5 * dt * b.torque / b.inertia
            b.position += dt * b.velocity
            b.rotation += dt * b.angular_velocity
        return max(math.sqrt(dmax2), wall_disp)

    def second_half(self, dt: float, particles, contacts, block, forces,
                    ledger: GrainLedger, step: int) -> None:
        """The grains' resultants and half-kick, the block's; books the planes' dissipation
        and the power of grains of prescribed motion."""
        p = particles
        ef, ed, check = forces.gather_kick(dt, p, contacts, self.inv_mass, self.inv_inertia,
                                           self.gravity, self.predicted(p, None, dt)[0])
        if not math.isfinite(check):
            raise_non_finite(p, step)
        ledger.book(friction=ef, damping=ed)
        if self.fixed.size:
            ledger.book_fixed_power(self.kernels.fixed_power(
                self.fixed, p.force, p.torque, p.mass, p.velocity, p.angular_velocity,
                self.gravity), dt)
        if block is not None:
            b = block
            b.force[...] = forces.block_load[0:3]
            b.torque[...] = forces.block_load[3:6]
            b.velocity += 0.5 * dt * (b.force / b.mass + self.gravity)
            b.angular_velocity += 0.5 * dt * b.torque / b.inertia
            if not (np.isfinite(b.velocity).all() and np.isfinite(b.position).all()):
                raise NonFiniteError(f"step {step}: block velocity {b.velocity} m/s or "
                                     f"position {b.position} m is not finite")


def raise_non_finite(particles, step: int) -> None:
    """Raise :class:`NonFiniteError` naming the first grain and quantity that is not finite."""
    p = particles
    for name, arr, unit in (("force", p.force, "N"), ("torque", p.torque, "N m"),
                            ("velocity", p.velocity, "m/s"), ("position", p.position, "m"),
                            ("angular_velocity", p.angular_velocity, "rad/s")):
        bad = ~np.isfinite(arr).all(axis=1)
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            raise NonFiniteError(
                f"step {step}: {name} of grain {p.ids[row]} (row {row}) is not "
                f"finite: {arr[row]} [{unit}]; the run is stopped")
    raise NonFiniteError(f"step {step}: a non-finite value appeared")
