"""Numba kernels of velocity Verlet's grain motion: the first half-kick and the drift, and
the power of grains of prescribed motion. (The second half-kick is fused with the force
gather, :func:`rockimpact.dem.kernels.forces.gather_kick`: one pass over the grains.)"""

from __future__ import annotations

from numba import prange

from ...flags import FIXED, NO_ROTATION
from ...jit import kernel


@kernel(parallel=True)  # the digest covers the flags read from flags.py
def drift(pos, vel, omega, force, torque, inv_mass, inv_inertia, flags, ref_pos, weight, dt):
    """First half of velocity Verlet: v += dt/2 F/m, w += dt/2 T/I, x += dt v.

    Returns (the largest weighted squared displacement, max over i of c_i d_i^2 [m2], d_i
    the grain's displacement since ``ref_pos``, and a checksum); ``weight`` (n,) [-] holds
    c_i = (h / h_i)^2, the common half-skin h over the grain's own
    (:mod:`rockimpact.dem.neighbours`; ones for one skin). The checksum is the sum of the
    unweighted squares and is not finite as soon as any grain is not.
    """
    n = pos.shape[0]
    h = 0.5 * dt
    dmax = 0.0
    total = 0.0
    for i in prange(n):
        f = flags[i]
        if (f & FIXED) == 0:
            for k in range(3):
                vel[i, k] += h * force[i, k] * inv_mass[i]
            if (f & NO_ROTATION) == 0:
                for k in range(3):
                    omega[i, k] += h * torque[i, k] * inv_inertia[i]
        d2 = 0.0
        for k in range(3):
            pos[i, k] += dt * vel[i, k]
            d = pos[i, k] - ref_pos[i, k]
            d2 += d * d
        dmax = max(dmax, d2 * weight[i])
        total += d2
    return dmax, total


@kernel(parallel=True)
def predict_velocity(vel, force, inv_mass, flags, dt, out):
    """The velocity at the end of the step predicted from the last forces, after the drift:
    ``out`` = v + dt/2 F/m for the free grains, v for those of prescribed motion [m/s]."""
    h = 0.5 * dt
    for i in prange(vel.shape[0]):
        if flags[i] & FIXED:
            for k in range(3):
                out[i, k] = vel[i, k]
        else:
            for k in range(3):
                out[i, k] = vel[i, k] + h * force[i, k] * inv_mass[i]


@kernel()
def fixed_power(fixed, force, torque, mass, vel, omega, gravity):
    """Power delivered to the free grains by grains of prescribed motion (indices ``fixed``),
    -sum_f [(F_f - m_f g) . v_f + T_f . w_f] [W]: their contact force, not their weight."""
    total = 0.0
    for k in range(fixed.size):
        i = fixed[k]
        for a in range(3):
            total -= (force[i, a] - mass[i] * gravity[a]) * vel[i, a] + torque[i, a] * omega[i, a]
    return total


@kernel()
def grain_energies(mass, inertia, vel, omega, pos, flags, gravity):
    """(kinetic, rotational, potential) energy of the free grains [J] (those of prescribed
    motion are drivers, booked as work): sums of m v.v / 2, I w.w / 2 and -m g.x, in row
    order."""
    kin = 0.0
    rot = 0.0
    pot = 0.0
    for i in range(mass.shape[0]):
        if flags[i] & FIXED:
            continue
        kin += 0.5 * mass[i] * (vel[i, 0] ** 2 + vel[i, 1] ** 2 + vel[i, 2] ** 2)
        rot += 0.5 * inertia[i] * (omega[i, 0] ** 2 + omega[i, 1] ** 2 + omega[i, 2] ** 2)
        pot -= mass[i] * (pos[i, 0] * gravity[0] + pos[i, 1] * gravity[1]
                          + pos[i, 2] * gravity[2])
    return kin, rot, pot
