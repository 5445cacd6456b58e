"""Numba kernels of velocity Verlet's grain motion: the first half-kick and the drift, and
the power of grains of prescribed motion. (The second half-kick is fused with the force
gather, :func:`rockimpact.dem.kernels.forces.gather_kick`: one pass over the grains.)"""

from __future__ import annotations

from numba import prange

from ...flags import FIXED, NO_ROTATION
from ...jit import kernel


@kernel(parallel=True)  # the digest covers the flags read from flags.py
def drift(pos, vel, omega, force, torque, inv_mass, inv_inertia, flags, ref_pos, dt):
    """First half of velocity Verlet: v += dt/2 F/m, w += dt/2 T/I, x += dt v.

    Returns (largest squared displacement since ``ref_pos`` [m2], checksum); the checksum
    is the sum of those squares and is not finite as soon as any grain is not.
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
        dmax = max(dmax, d2)
        total += d2
    return dmax, total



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

