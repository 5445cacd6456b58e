"""NumPy twin of :mod:`rockimpact.dem.kernels.motion`: velocity Verlet's first half-kick and
drift, and the power of grains of prescribed motion."""

from __future__ import annotations

import numpy as np

from ...flags import FIXED, NO_ROTATION


def drift(pos, vel, omega, force, torque, inv_mass, inv_inertia, flags, ref_pos, weight, dt):
    """v += dt/2 F/m and w += dt/2 T/I for the free grains (w only where rotation is allowed),
    then x += dt v; returns the largest squared displacement since ``ref_pos``, each times
    its grain's ``weight`` (h / h_i)^2 (the common half-skin over the grain's own), and the
    sum of the unweighted ones (a checksum)."""
    free = (flags & FIXED) == 0
    spin = free & ((flags & NO_ROTATION) == 0)
    vel[free] += 0.5 * dt * force[free] * inv_mass[free, None]
    omega[spin] += 0.5 * dt * torque[spin] * inv_inertia[spin, None]
    pos += dt * vel
    d2 = np.sum((pos - ref_pos) ** 2, axis=1)
    return (float((d2 * weight).max()) if d2.size else 0.0), float(d2.sum())


def predict_velocity(vel, force, inv_mass, flags, dt, out):
    """v + dt/2 F/m for the free grains, v for those of prescribed motion, into ``out``
    [m/s]: the velocity at the end of the step predicted from the last forces."""
    free = (flags & FIXED) == 0
    out[...] = vel
    out[free] += 0.5 * dt * force[free] * inv_mass[free, None]


def fixed_power(fixed, force, torque, mass, vel, omega, gravity):
    """Power delivered to the free grains by the grains of prescribed motion [W]."""
    contact = force[fixed] - mass[fixed, None] * gravity
    return -float(np.sum(contact * vel[fixed]) + np.sum(torque[fixed] * omega[fixed]))


def grain_energies(mass, inertia, vel, omega, pos, flags, gravity):
    """(kinetic, rotational, potential) energy of the grains not of prescribed motion [J]:
    sum m v.v / 2, sum I w.w / 2, -sum m g.x."""
    free = (flags & FIXED) == 0
    kin = 0.5 * float(np.sum(mass[free] * np.sum(vel[free] ** 2, axis=1)))
    rot = 0.5 * float(np.sum(inertia[free] * np.sum(omega[free] ** 2, axis=1)))
    pot = -float(np.sum(mass[free] * np.sum(pos[free] * gravity, axis=1)))
    return kin, rot, pot
