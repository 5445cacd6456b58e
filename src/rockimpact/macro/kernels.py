"""BIMPAM's time integration: velocity Verlet for the block, with the implicit constitutive
update of :mod:`rockimpact.macro.constitutive` for the soil (spec docs/notes/bimpam.md §4).

The functions here are compiled by Numba. :mod:`rockimpact.macro.reference` is their NumPy
reference, written separately from the spec, with the same signatures and vector layouts
(tests compare the two).

Frames (spec §1, §2.11): the stratum's outward normal **n** = (sin a, cos a) and down-slope
tangent **t** = (cos a, -sin a) in the global x-z plane. The block state is the height z_n of
its centre G above the original surface (along **n**), its tangential coordinate x_t, its
rotation theta about +y (forward rolling positive) and their rates. Generalized displacements
of the macroelement: u_v = h_n(phi) - z_n (penetration, h_n the support distance of the block),
s = x_t - d theta (footprint slip) and theta; the work-conjugate forces Q = (V, H, M).

Vectors handed in:

* ``p``  parameters and options, indices ``P_*`` (built by :mod:`rockimpact.macro.parameters`);
* ``blk`` block: mass [kg], inertia [kg m2], semi-axes A >= C [m], orientation phi_b0 [rad];
* ``lau`` launch: V0 [m/s], theta0 [rad] from the normal, spin omega0 [rad/s], slope [rad];
* ``ctl`` control: time step [s], time limit [s].

Outputs: a history (one row per step, columns ``H_*``) and a summary vector (``S_*``).
"""


from __future__ import annotations

import math

import numpy as np

import numba

from . import constitutive as _constitutive
from ..jit import kernel as _digest_kernel

kernel = _digest_kernel(options={"cache": True})
parallel_kernel = _digest_kernel(parallel=True, options={"cache": True})
prange = numba.prange

from .constitutive import (  # noqa: E402 (the layout of the vectors: plain integers)
    C_EEL, C_F, C_FROZEN, C_H, C_HN, C_LAM, C_M, C_MN, C_SLIDES, C_SLIDING, C_V, C_VS,
    C_WRAD, C_WSLIP, C_WVP, C_XI, HISTORY_FULL, N_C, NEWTON_FAILED, NON_FINITE, OK,
    P_DT_SAFETY, P_G, P_LEVER, P_REST_SPEED, P_REST_TIME, P_UNLOAD,
)

constitutive_update = _constitutive.constitutive_update
footprint = _constitutive.footprint
stiffness = _constitutive.stiffness

# end codes: how the impact ended
END_SEPARATION, END_REST, END_TIME_LIMIT = 1, 2, 3

# ---- history columns ------------------------------------------------------------------
(H_T, H_X, H_Z, H_VX, H_VZ, H_AX, H_AZ, H_ROT, H_SPIN, H_FZ, H_FX, H_TY, H_XI, H_HN, H_MN,
 H_F, H_V, H_H, H_M, H_UV, H_S, H_LAM, H_A, H_SL) = range(24)
N_H = 24

# ---- summary entries ------------------------------------------------------------------
(S_STATUS, S_END, S_STEPS, S_T_END, S_AZ_PEAK, S_T_AZ, S_AX_PEAK, S_T_AX, S_UZ_MAX, S_UX_END,
 S_VX_END, S_VZ_END, S_VN_END, S_VT_END, S_SPIN_END, S_EROT_MAX, S_E_IN, S_E_KIN, S_E_ROT,
 S_W_GRAV, S_W_VP, S_W_RAD, S_W_SLIP, S_E_EL, S_ERR_MAX, S_V_PEAK, S_T_VPEAK, S_UV_MAX,
 S_FAIL_STEP, S_FAIL_T, S_FAIL_UV, S_FAIL_V, S_FAIL_DT, S_ROWS, S_FROZEN, S_SLIDES) = range(36)
N_S = 36

@kernel
def support(A, C, phi):
    """Support distance h_n, contact offset e and contact radius of curvature of an ellipse
    with semi-axes A, C turned by phi (spec §2.10): h_n = sqrt(A^2 sin^2 + C^2 cos^2),
    e = dh_n/dphi, kappa^-1 = A^2 C^2 / h_n^3. A sphere (A = C) gives (R, 0, R)."""
    if A == C:
        return A, 0.0, A
    s = math.sin(phi)
    c = math.cos(phi)
    hn = math.sqrt(A * A * s * s + C * C * c * c)
    return hn, (A * A - C * C) * s * c / hn, A * A * C * C / (hn * hn * hn)


@kernel
def lever_arm(z_n, u_v, p):
    """Lever arm d [m] from G to the footprint plane (spec §2.10, §6 item 11): the height
    z_n of G over the original surface (R - u_v for a sphere) or R - u_v/2."""
    return z_n if p[P_LEVER] == 0.0 else z_n + 0.5 * u_v


@kernel
def soil_accelerations(c, mass, inertia, d, e, g, ca, sa):
    """Accelerations of the block in the slope frame under gravity and Q (spec §2.11):
    m z_n'' = V - m g cos a, m x_t'' = m g sin a - H, J theta'' = H d - M - V e."""
    V, H, M = c[C_V], c[C_H], c[C_M]
    return V / mass - g * ca, g * sa - H / mass, (H * d - M - V * e) / inertia


@kernel
def time_step(dt_max, stiff, mass, inertia, d, p):
    """dt = min(dt_max, 0.05 2 pi / omega_max), omega_max^2 = max(K_N/m, K_T (1/m + d^2/J),
    K_R/J) (spec §4)."""
    kn, kt, kr = stiff[0], stiff[1], stiff[2]
    w2 = max(kn * max(p[P_UNLOAD], 1.0) / mass, kt * (1.0 / mass + d * d / inertia),
             kr / inertia)
    if w2 <= 0.0:
        return dt_max
    return min(dt_max, p[P_DT_SAFETY] * 2.0 * math.pi / math.sqrt(w2))


@kernel
def record(hist, row, t, c, dz_n, x_t, th, w_n, w_t, om, u_v, slip, torque, mass, ca, sa, r_k,
           p):
    """Write one history row (``H_*``): global kinematics, the soil's action in the
    global frame and the macroelement's own variables."""
    V, H, M = c[C_V], c[C_H], c[C_M]
    hist[row, H_T] = t
    hist[row, H_X] = x_t * ca + dz_n * sa
    hist[row, H_Z] = -x_t * sa + dz_n * ca
    hist[row, H_VX] = w_t * ca + w_n * sa
    hist[row, H_VZ] = -w_t * sa + w_n * ca
    hist[row, H_AX] = (-H * ca + V * sa) / mass
    hist[row, H_AZ] = (H * sa + V * ca) / mass
    hist[row, H_ROT] = th
    hist[row, H_SPIN] = om
    hist[row, H_FZ] = H * sa + V * ca
    hist[row, H_FX] = -H * ca + V * sa
    hist[row, H_TY] = torque
    hist[row, H_XI] = c[C_XI]
    hist[row, H_HN] = c[C_HN]
    hist[row, H_MN] = c[C_MN]
    hist[row, H_F] = c[C_F]
    hist[row, H_V] = V
    hist[row, H_H] = H
    hist[row, H_M] = M
    hist[row, H_UV] = u_v
    hist[row, H_S] = slip
    hist[row, H_LAM] = c[C_LAM]
    hist[row, H_A] = footprint(u_v, r_k, p)
    hist[row, H_SL] = c[C_SLIDING]


@kernel
def integrate(p, blk, lau, ctl, hist, summ):
    """One impact from first contact to separation, rest or the time limit (spec §4):
    velocity Verlet for the block, the implicit constitutive update for the soil. Fills
    ``summ`` (``S_*``) and, when it has rows, ``hist`` (``H_*``, one row per step)."""
    mass, inertia, A, C, phi_b0 = blk[0], blk[1], blk[2], blk[3], blk[4]
    V0, theta0, omega0, slope = lau[0], lau[1], lau[2], lau[3]
    dt_max, t_max = ctl[0], ctl[1]
    g = p[P_G]
    ca, sa = math.cos(slope), math.sin(slope)
    radius = A
    c = np.zeros(N_C)
    backup = np.zeros(N_C)
    J = np.zeros((4, 5))
    for k in range(N_S):
        summ[k] = 0.0
    hn, e, r_k = support(A, C, phi_b0)
    z_n0 = hn
    z_n, x_t, th = hn, 0.0, 0.0
    w_n, w_t, om = -V0 * math.cos(theta0), V0 * math.sin(theta0), omega0
    e_in = 0.5 * mass * V0 * V0 + 0.5 * inertia * omega0 * omega0
    e_scale = e_in if e_in > 0.0 else mass * g * radius
    u_v = 0.0
    d = lever_arm(z_n, u_v, p)
    an, at, al = soil_accelerations(c, mass, inertia, d, e, g, ca, sa)
    t = 0.0
    step = 0
    rows = hist.shape[0]
    slip = 0.0
    if rows > 0:
        record(hist, 0, t, c, z_n - z_n0, x_t, th, w_n, w_t, om, u_v, slip, 0.0, mass, ca, sa,
               r_k, p)
    row = 1
    end = END_TIME_LIMIT
    status = OK
    resting = 0.0
    while t < t_max:
        # p' from the springs' V_s (spec §4 step 2): the total V lags through the dashpot
        # and made the last steps before separation unstable
        stiff = stiffness(footprint(u_v, r_k, p), u_v, c[C_VS], p)
        dt = time_step(dt_max, stiff, mass, inertia, d, p)
        w_n += 0.5 * dt * an
        w_t += 0.5 * dt * at
        om += 0.5 * dt * al
        z_n += dt * w_n
        x_t += dt * w_t
        th += dt * om
        hn, e, r_k = support(A, C, phi_b0 + th)
        u_new = hn - z_n
        dth = dt * om
        ds = dt * w_t - d * dth
        slip += ds
        status, separated = constitutive_update(c, backup, J, u_new - u_v, ds, dth, dt, u_v,
                                                u_new, r_k, radius, stiff, p)
        t += dt
        step += 1
        if status != OK:
            summ[S_FAIL_STEP] = step
            summ[S_FAIL_T] = t
            summ[S_FAIL_UV] = u_new
            summ[S_FAIL_V] = c[C_V]
            summ[S_FAIL_DT] = dt
            break
        u_v = u_new
        d = lever_arm(z_n, u_v, p)
        an, at, al = soil_accelerations(c, mass, inertia, d, e, g, ca, sa)
        w_n += 0.5 * dt * an
        w_t += 0.5 * dt * at
        om += 0.5 * dt * al
        # peaks and ledger
        V, H = c[C_V], c[C_H]
        az = (H * sa + V * ca) / mass
        ax = (-H * ca + V * sa) / mass
        uz = -((z_n - z_n0) * ca - x_t * sa)
        if az > summ[S_AZ_PEAK]:
            summ[S_AZ_PEAK], summ[S_T_AZ] = az, t
        if abs(ax) > summ[S_AX_PEAK]:
            summ[S_AX_PEAK], summ[S_T_AX] = abs(ax), t
        if V > summ[S_V_PEAK]:
            summ[S_V_PEAK], summ[S_T_VPEAK] = V, t
        summ[S_UZ_MAX] = max(summ[S_UZ_MAX], uz)
        summ[S_UV_MAX] = max(summ[S_UV_MAX], u_v)
        e_rot = 0.5 * inertia * om * om
        summ[S_EROT_MAX] = max(summ[S_EROT_MAX], e_rot)
        e_kin = 0.5 * mass * (w_n * w_n + w_t * w_t)
        w_grav = mass * g * ((z_n0 - z_n) * ca + x_t * sa)
        err = (e_in + w_grav - e_kin - e_rot - c[C_WVP] - c[C_WRAD] - c[C_WSLIP]
               - c[C_EEL]) / e_scale
        if not math.isfinite(err):
            status = NON_FINITE
            summ[S_FAIL_STEP] = step
            summ[S_FAIL_T] = t
            break
        summ[S_ERR_MAX] = max(summ[S_ERR_MAX], abs(err))
        if rows > 0:
            if row >= rows:
                status = HISTORY_FULL
                break
            record(hist, row, t, c, z_n - z_n0, x_t, th, w_n, w_t, om, u_v, slip, al * inertia,
                   mass, ca, sa, r_k, p)
            row += 1
        if separated:
            end = END_SEPARATION
            break
        speed = math.sqrt(w_n * w_n + w_t * w_t)
        resting = resting + dt if (speed < p[P_REST_SPEED] and V > 0.0) else 0.0
        if resting >= p[P_REST_TIME]:
            end = END_REST
            break
    summ[S_STATUS] = status
    summ[S_END] = end
    summ[S_STEPS] = step
    summ[S_T_END] = t
    summ[S_ROWS] = row
    summ[S_UX_END] = x_t * ca + (z_n - z_n0) * sa
    summ[S_VX_END] = w_t * ca + w_n * sa
    summ[S_VZ_END] = -w_t * sa + w_n * ca
    summ[S_VN_END] = w_n
    summ[S_VT_END] = w_t
    summ[S_SPIN_END] = om
    summ[S_E_IN] = e_in
    summ[S_E_KIN] = 0.5 * mass * (w_n * w_n + w_t * w_t)
    summ[S_E_ROT] = 0.5 * inertia * om * om
    summ[S_W_GRAV] = mass * g * ((z_n0 - z_n) * ca + x_t * sa)
    summ[S_W_VP] = c[C_WVP]
    summ[S_W_RAD] = c[C_WRAD]
    summ[S_W_SLIP] = c[C_WSLIP]
    summ[S_E_EL] = c[C_EEL]
    summ[S_FROZEN] = c[C_FROZEN]
    summ[S_SLIDES] = c[C_SLIDES]
    if end == END_REST:
        summ[S_VX_END] = summ[S_VZ_END] = summ[S_VN_END] = summ[S_VT_END] = 0.0


@parallel_kernel
def integrate_many(P, BLK, LAU, ctl, summ):
    """Many impacts at once (rows of P, BLK, LAU; one summary row each), in parallel."""
    hist = np.zeros((0, N_H))
    for i in prange(P.shape[0]):
        integrate(P[i], BLK[i], LAU[i], ctl, hist, summ[i])
