"""The part every spring-dashpot law shares: the normal dashpot, the tangential spring kept
in the tangent plane, the Coulomb slider and the energy they dissipate. A law supplies its
normal elastic force and its stiffnesses; :func:`spring_dashpot_slider` (Numba, inlined
into the law's force) and :func:`spring_dashpot_slider_reference` (its NumPy twin) do the
rest.

Notation (docs/notation.rst): n unit normal from the grain to its partner, v relative
velocity of the grain's contact point [m/s], v_n = v.n, t = v - v_n n, s tangential spring
displacement [m]::

    f_n = f_el + c_n v_n                                     (compression > 0)
    s  <- rotate s into the tangent plane, s += t dt
    F_t = -k_t s - c_t t   while |F_t| <= mu max(f_n, 0)      (sticking)
    F_t = -k_t s, |F_t| = mu max(f_n, 0)                     (sliding: the spring follows the cap)

The dashpot is not clipped: it may pull briefly as a contact ends (as in LAMMPS
gran/hooke), which is what the analytic restitution e(zeta) assumes. Friction dissipation of
a slipping step is the work of the mean spring force on the tangential displacement less
the spring's energy gain, k_t/2 (s_0 + s_1).t dt - k_t/2 (s_1.s_1 - s_0.s_0), zero for a
sticking step: it is the slider's share of the trapezoidal work of velocity Verlet, so the
ledger closes. Damping dissipation is c v^2 dt per dashpot.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ...jit import DEM_OPTIONS


@numba.njit(inline="always", **DEM_OPTIONS)
def spring_dashpot_slider(f_el, kt, cn, ct, mu, nx, ny, nz, vx, vy, vz, sx, sy, sz, dt):
    """One contact from its normal elastic force ``f_el`` [N], tangential stiffness ``kt``
    [N/m], dashpots ``cn``, ``ct`` [N s/m] and friction ``mu`` [-].

    Returns (fx, fy, fz, sx, sy, sz, e_friction, e_damping): the force on the grain [N],
    the new spring [m] and this step's dissipation [J].
    """
    vn = vx * nx + vy * ny + vz * nz
    tx = vx - vn * nx
    ty = vy - vn * ny
    tz = vz - vn * nz
    fn = f_el + cn * vn
    e_damp = cn * vn * vn * dt

    # keep the spring in the tangent plane, at its old length
    s2 = sx * sx + sy * sy + sz * sz
    if s2 > 0.0:
        sdn = sx * nx + sy * ny + sz * nz
        sx -= sdn * nx
        sy -= sdn * ny
        sz -= sdn * nz
        s2n = sx * sx + sy * sy + sz * sz
        if s2n > 0.0:
            scale = math.sqrt(s2 / s2n)
            sx *= scale
            sy *= scale
            sz *= scale
    s0x, s0y, s0z = sx, sy, sz
    sx += tx * dt
    sy += ty * dt
    sz += tz * dt
    ftx = -kt * sx - ct * tx
    fty = -kt * sy - ct * ty
    ftz = -kt * sz - ct * tz
    ft2 = ftx * ftx + fty * fty + ftz * ftz
    cap = mu * fn if fn > 0.0 else 0.0
    e_fric = 0.0
    if ft2 > cap * cap:
        # slip: the spring alone carries the Coulomb force (the tangential dashpot is idle
        # while sliding), so no fictitious spring is left behind
        scale = cap / math.sqrt(ft2)
        ftx *= scale
        fty *= scale
        ftz *= scale
        if kt > 0.0:
            nsx = -ftx / kt
            nsy = -fty / kt
            nsz = -ftz / kt
        else:
            nsx = 0.0
            nsy = 0.0
            nsz = 0.0
        e_fric = 0.5 * kt * ((s0x + nsx) * tx + (s0y + nsy) * ty + (s0z + nsz) * tz) * dt \
            - 0.5 * kt * (nsx * nsx + nsy * nsy + nsz * nsz - s0x * s0x - s0y * s0y - s0z * s0z)
        sx = nsx
        sy = nsy
        sz = nsz
    else:
        e_damp += ct * (tx * tx + ty * ty + tz * tz) * dt
    return (-fn * nx + ftx, -fn * ny + fty, -fn * nz + ftz, sx, sy, sz, e_fric, e_damp)


def _dot(a, b):
    return np.einsum("ij,ij->i", a, b)


def spring_dashpot_slider_reference(f_el, kt, cn, ct, mu, n, v, s, dt):
    """NumPy twin of :func:`spring_dashpot_slider`, vectorised over K contacts: ``f_el``,
    ``kt``, ``cn``, ``ct`` (K,), ``n``, ``v``, ``s`` (K, 3).

    Returns the force on the grain (K, 3) [N], the new spring (K, 3) [m], and the friction
    and damping energy of the step summed over the contacts [J].
    """
    vn = _dot(v, n)
    t = v - vn[:, None] * n
    fn = f_el + cn * vn
    e_damp = np.sum(cn * vn * vn * dt)
    # the spring turned into the tangent plane at its old length, then stretched by t dt
    s_old = np.linalg.norm(s, axis=1)
    s = s - _dot(s, n)[:, None] * n
    s_new = np.linalg.norm(s, axis=1)
    s0 = s * np.where(s_new > 0, s_old / np.where(s_new > 0, s_new, 1.0), 1.0)[:, None]
    s = s0 + t * dt
    ft = -kt[:, None] * s - ct[:, None] * t
    ft_mag = np.linalg.norm(ft, axis=1)
    cap = mu * np.maximum(fn, 0.0)
    slip = ft_mag > cap
    e_damp += np.sum(np.where(slip, 0.0, ct * _dot(t, t) * dt))
    e_fric = 0.0
    if slip.any():
        ft[slip] *= (cap[slip] / ft_mag[slip])[:, None]
        k = kt[slip]
        s1 = np.where(k[:, None] > 0, -ft[slip] / np.where(k > 0, k, 1.0)[:, None], 0.0)
        s0s = s0[slip]
        e_fric = np.sum(0.5 * k * _dot(s0s + s1, t[slip]) * dt
                        - 0.5 * k * (_dot(s1, s1) - _dot(s0s, s0s)))
        s[slip] = s1
    return -fn[:, None] * n + ft, s, float(e_fric), float(e_damp)
