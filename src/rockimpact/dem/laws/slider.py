"""The part every spring-dashpot law shares: the normal dashpot, the tangential spring kept
in the tangent plane, the Coulomb slider and the energy they dissipate. A law supplies its
normal elastic force and its stiffnesses; :func:`spring_dashpot_slider` (Numba, inlined
into the law's force) and :func:`spring_dashpot_slider_reference` (its NumPy twin) do the
rest.

Notation (docs/notation.rst): n unit normal from the grain to its partner, v relative
velocity of the grain's contact point at the half step [m/s], v_n = v.n, t = v - v_n n,
s tangential spring displacement [m], u the approach speed predicted at the end of the
step [m/s] (below)::

    f_n = f_el + f_d(u)                                      (compression > 0)
    s  <- rotate s into the tangent plane, s += t dt
    F_t = -k_t s - c_t t   while |F_t| <= mu max(f_n, 0)      (sticking)
    F_t = -k_t s, |F_t| = mu max(f_n, 0)                     (sliding: the spring follows the cap)

A frictionless contact (mu = 0, k_t > 0) slides at a cap of zero: no tangential force and no
spring are left, and one that holds no spring dissipates nothing, so the Numba slider returns the
normal force at once there (a deposition at mu0 = 0, the impact's stage iii: about 40 % of
such a pair's work); a spring loaded at an earlier friction is released into the friction
ledger as the general path does.

**The normal dashpot is second order** (:func:`dashpot_force`). Velocity Verlet evaluates
the force at t + dt, where only the half-step velocity v(t + dt/2) is known; a dashpot
fed with it lags by half a step, first order in dt: at the default step the rebound of a
collision set to e = 0.2 was 2-8 % off, scattered with the phase of the approach
(docs/dem.rst, damped contacts). Two changes make it second order:

1. it is fed the end-of-step velocity predicted from the last forces,
   v(t + dt) ~ v(t + dt/2) + dt/2 F(t)/m for each body (the integrator's prediction;
   zero in a static bed, as it must be). The price is stability: for the linear law the
   step's amplification matrix reaches eigenvalue -1 at
   omega dt = 2 (sqrt(1 + 4 zeta^2) - 2 zeta) (0.88 for e = 0.2, 1.32 for e = 0.5, against
   2 undamped), so the laws' critical step carries that factor (docs/dem.rst);
2. its impulse over the step is that of c_n(delta) over the change of the overlap, the
   overlap clipped at zero: f_d dt = G(delta + u dt/2) - G(delta - u dt/2),
   G(x) = integral of c_n from 0 to max(x, 0). Inside a contact f_d = c_n u to second
   order; in the step a contact begins or ends only the part of the step it lasts counts,
   and contacts within half a step of touching (delta <= 0,
   :meth:`~rockimpact.roles.ContactLaw.damps_near_touch`) get that impulse alone (no
   spring, no friction). Without this, the contact's first and last steps alone gave a
   scatter of +-9 % in e = 0.2 with the phase of the approach.

With both, e(zeta) is within 0.5 % at the default step for e = 0.2-0.9, linear and Hertz
(tests/test_contact_laws.py). Where dashpots are only a device (a pluviation, a settling),
a law's ``dashpot="half-step"`` keeps the half-step dashpot: first order, but stable up to
Belytschko's omega dt = 2 (sqrt(1 + zeta^2) - zeta) (1.62 against 1.32 at e = 0.5) and
cheaper per step (no prediction, no contacts about to touch). The dashpot is not clipped:
it may pull briefly as a contact ends (as in LAMMPS gran/hooke), which is what the analytic
restitution e(zeta) assumes. The tangential dashpot keeps the half-step velocity (first
order; it damps sticking contacts only).

Friction dissipation of a slipping step is the work of the mean spring force on the
tangential displacement less the spring's energy gain,
k_t/2 (s_0 + s_1).t dt - k_t/2 (s_1.s_1 - s_0.s_0), zero for a sticking step: it is the
slider's share of the trapezoidal work of velocity Verlet, so the ledger closes. Damping
dissipation is f_d u dt for the normal dashpot (its work on the end-of-step velocity:
second order, 0.6 % of a collision's energy at e = 0.2) and c_t t.t dt for the tangential
one.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ...jit import DEM_OPTIONS


@numba.njit(inline="always", **DEM_OPTIONS)
def dashpot_force(u, delta, coef, q, dt, windowed):
    """The normal dashpot's force f_d [N] (compression > 0) for a dashpot
    c_n(delta) = ``coef`` delta^``q`` [N s/m] (module docstring)::

        f_d = (G(delta + u dt/2) - G(delta - u dt/2)) / dt,   G(x) = coef max(x, 0)^(1+q) / (1+q)

    from the approach speed ``u`` [m/s] (predicted at the end of the step) and the overlap
    ``delta`` [m]; c_n(delta) u when not ``windowed`` (the half-step dashpot) or when
    ``dt`` = 0 (forces only)."""
    if coef <= 0.0:
        return 0.0
    h = 0.5 * dt
    if dt == 0.0 or not windowed:
        if delta <= 0.0:
            return 0.0
        return (coef if q == 0.0 else coef * delta**q) * u
    ahead = max(delta + u * h, 0.0)
    behind = max(delta - u * h, 0.0)
    if q != 0.0:
        ahead = ahead ** (1.0 + q)
        behind = behind ** (1.0 + q)
    return coef * (ahead - behind) / ((1.0 + q) * dt)


@numba.njit(inline="always", **DEM_OPTIONS)
def spring_dashpot_slider(f_el, delta, u, kt, coef, q, ct, mu, nx, ny, nz, vx, vy, vz,
                          sx, sy, sz, dt, second_order):
    """One contact from its normal elastic force ``f_el`` [N], overlap ``delta`` [m],
    predicted end-of-step approach speed ``u`` [m/s], tangential stiffness ``kt`` [N/m],
    normal dashpot c_n = ``coef`` delta^``q`` [N s/m], tangential dashpot ``ct`` [N s/m]
    and friction ``mu`` [-]. A contact within half a step of touching (``delta`` <= 0,
    ``f_el`` = 0) gets the normal dashpot's impulse only. Not ``second_order``: the
    half-step dashpot, c_n v_n with v the half-step velocity (``u`` unread).

    Returns (fx, fy, fz, sx, sy, sz, e_friction, e_damping): the force on the grain [N],
    the new spring [m] and this step's dissipation [J].
    """
    vn = vx * nx + vy * ny + vz * nz
    if not second_order:
        u = vn
    f_d = dashpot_force(u, delta, coef, q, dt, second_order)
    fn = f_el + f_d
    e_damp = f_d * u * dt
    if delta <= 0.0 or (mu == 0.0 and kt > 0.0 and sx == 0.0 and sy == 0.0 and sz == 0.0):
        # apart, or frictionless without a spring to release (a deposition, stage iii):
        # the slider would slip at a cap of zero, leaving no force, spring or friction
        # work, at the cost of about 40 % of a frictionless pair's step (with k_t = 0 it
        # would stick instead, its spring growing without a force: left to the general path)
        return -fn * nx, -fn * ny, -fn * nz, 0.0, 0.0, 0.0, 0.0, e_damp
    tx = vx - vn * nx
    ty = vy - vn * ny
    tz = vz - vn * nz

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


def dashpot_force_reference(u, delta, coef, q, dt, windowed):
    """NumPy twin of :func:`dashpot_force`, over K contacts: f_d (K,) [N]."""
    coef = np.broadcast_to(coef, np.shape(delta))
    if dt == 0.0 or not windowed:  # forces only, or the half-step dashpot
        return np.where(delta > 0.0, coef * np.maximum(delta, 0.0) ** q * u, 0.0)
    g = [np.maximum(x, 0.0) ** (1.0 + q) for x in (delta + 0.5 * dt * u, delta - 0.5 * dt * u)]
    return np.where(coef > 0.0, coef * (g[0] - g[1]) / ((1.0 + q) * dt), 0.0)


def spring_dashpot_slider_reference(f_el, delta, u, kt, coef, q, ct, mu, n, v, s, dt,
                                    second_order):
    """NumPy twin of :func:`spring_dashpot_slider`, vectorised over K contacts: ``f_el``,
    ``delta``, ``u``, ``kt``, ``coef``, ``ct`` (K,), ``n``, ``v``, ``s`` (K, 3); ``q`` a
    float. Contacts with ``delta`` <= 0 get the normal dashpot only; not ``second_order``,
    the half-step dashpot.

    Returns the force on the grain (K, 3) [N], the new spring (K, 3) [m], and the friction
    and damping energy of the step summed over the contacts [J].
    """
    vn = _dot(v, n)
    u = u if second_order else vn
    f_d = dashpot_force_reference(u, delta, coef, q, dt, second_order)
    fn = f_el + f_d
    e_damp = np.sum(f_d * u * dt)
    apart = delta <= 0.0
    v = np.where(apart[:, None], vn[:, None] * n, v)  # no tangential motion, no spring
    s = np.where(apart[:, None], 0.0, s)
    t = v - vn[:, None] * n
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
