"""BIMPAM's block, the reference: one impact from first contact to its end (spec
docs/notes/bimpam.md §2.10-2.12, §4, §5), with the signatures of
:mod:`rockimpact.macro.kernels` (``integrate``, ``integrate_many``) and the same history
(``H_*``) and summary (``S_*``) layouts, whose indices are imported from there.

The block's state in the stratum's frame (normal **n** = (sin a, cos a), down-slope tangent
**t** = (cos a, -sin a)): position x = (z_n, x_t, theta), the height of its centre G above
the original surface, its tangential coordinate and its rotation (forward rolling
positive), and velocity w = x'. Its equations of motion (spec §2.11):

    m z_n'' = V - m g cos a,   m x_t'' = m g sin a - H,   J theta'' = H d - M - V e

with d the lever arm of H about G and e the offset of the contact point (spec §2.10).
"""

from __future__ import annotations

import math

import numpy as np

from ..constitutive import HISTORY_FULL, NON_FINITE, OK, P_DT_SAFETY, P_G, P_LEVER, P_REST_SPEED
from ..constitutive import P_REST_TIME, P_UNLOAD
from ..kernels import (  # the layout of the history and summary, and the end codes
    END_REST, END_SEPARATION, END_TIME_LIMIT, H_A, H_AX, H_AZ, H_F, H_FX, H_FZ, H_H, H_HN,
    H_LAM, H_M, H_MN, H_ROT, H_S, H_SL, H_SPIN, H_T, H_TY, H_UV, H_V, H_VX, H_VZ, H_X, H_XI,
    H_Z, N_H, N_S, S_AX_PEAK, S_AZ_PEAK, S_E_EL, S_E_IN, S_E_KIN, S_E_ROT, S_END, S_ERR_MAX,
    S_EROT_MAX, S_FAIL_DT, S_FAIL_STEP, S_FAIL_T, S_FAIL_UV, S_FAIL_V, S_FROZEN, S_ROWS,
    S_SLIDES, S_SPIN_END, S_STATUS, S_STEPS, S_T_AX, S_T_AZ, S_T_END, S_T_VPEAK, S_UV_MAX,
    S_UX_END, S_UZ_MAX, S_V_PEAK, S_VN_END, S_VT_END, S_VX_END, S_VZ_END, S_W_GRAV, S_W_RAD,
    S_W_SLIP, S_W_VP,
)
from .constitutive import SoilState, constitutive_update, footprint, stiffness

__all__ = ["integrate", "integrate_many", "support", "lever_arm", "time_step"]


def support(A, C, phi):
    """Contact geometry of an ellipse with semi-axes A >= C turned by phi (spec §2.10):
    (h_n, e, kappa^-1), the support distance h_n = sqrt(A^2 sin^2 phi + C^2 cos^2 phi) from G
    to the tangent plane parallel to the surface, the tangential offset of the contact
    point e = dh_n/dphi and the radius of curvature there A^2 C^2 / h_n^3. A sphere:
    (R, 0, R)."""
    if A == C:
        return A, 0.0, A
    h_n = math.hypot(A * math.sin(phi), C * math.cos(phi))
    return h_n, (A * A - C * C) * math.sin(phi) * math.cos(phi) / h_n, (A * C) ** 2 / h_n ** 3


def lever_arm(z_n, u_v, p):
    """Lever arm d of H about G [m] (spec §2.10, §6 item 11): the height z_n of G over the
    original surface (R - u_v for a sphere), or over the cap's centroid, z_n + u_v/2."""
    return z_n if p[P_LEVER] == 0.0 else z_n + 0.5 * u_v


def accelerations(force, mass, inertia, d, e, g, slope):
    """(z_n'', x_t'', theta'') under gravity and the soil's Q = (V, H, M) (spec §2.11)."""
    V, H, M = force
    return np.array([V / mass - g * math.cos(slope), g * math.sin(slope) - H / mass,
                     (H * d - M - V * e) / inertia])


def time_step(dt_max, stiff, mass, inertia, d, p):
    """dt = min(dt_max, dt_safety 2 pi / omega_max) (spec §4), with the fastest of the
    three modes omega_max^2 = max(K_N/m, K_T (1/m + d^2/J), K_R/J), K_N the stiffer of
    loading and unloading."""
    K_N, K_T, K_R = stiff[:3]
    omega2 = max(K_N * max(p[P_UNLOAD], 1.0) / mass, K_T * (1.0 / mass + d * d / inertia),
                 K_R / inertia)
    return dt_max if omega2 <= 0.0 else min(dt_max, p[P_DT_SAFETY] * 2.0 * math.pi
                                            / math.sqrt(omega2))


def to_global(tangential, normal, slope):
    """(x, z) of a vector given by its tangential and normal components."""
    c, s = math.cos(slope), math.sin(slope)
    return tangential * c + normal * s, -tangential * s + normal * c


def soil_action(force, slope):
    """(F_x, F_z): the soil's force on the block in the global frame (H opposes +t)."""
    V, H, _ = force
    return to_global(-H, V, slope)


def record(row, t, x, x0, w, soil, u_v, slip, torque, mass, slope, r_k, p):
    """One history row (``H_*``)."""
    out = np.zeros(N_H)
    F_x, F_z = soil_action(soil.force, slope)
    out[H_T] = t
    out[H_X], out[H_Z] = to_global(x[1], x[0] - x0[0], slope)
    out[H_VX], out[H_VZ] = to_global(w[1], w[0], slope)
    out[H_AX], out[H_AZ] = F_x / mass, F_z / mass
    out[H_ROT], out[H_SPIN] = x[2], w[2]
    out[H_FX], out[H_FZ], out[H_TY] = F_x, F_z, torque
    out[H_XI], out[H_HN], out[H_MN] = soil.normalised
    out[H_F] = soil.overstress
    out[H_V], out[H_H], out[H_M] = soil.force
    out[H_UV], out[H_S] = u_v, slip
    out[H_LAM] = soil.hardening
    out[H_A] = footprint(u_v, r_k, p)
    out[H_SL] = 1.0 if soil.sliding else 0.0
    return out


def integrate(p, blk, lau, ctl, hist, summ):
    """One impact (spec §4): from first contact, where the block arrives at V0 at theta0
    from the normal with spin omega0 (spec §2.11), to separation (spec §2.12: the trial
    V <= 0 while rising), rest (slower than rest_speed with V > 0 for rest_time; its final
    velocities reported as 0) or the time limit. Each step:

    1. the stiffness and dashpots at the footprint and the springs' force V_s of the
       step's start (spec §4 step 2), and the time step from them. (The total force V,
       dashpot included, lags near separation, where the dashpot's share of V is large:
       taken from it, the last steps grew perturbations 3-5 times a step, alternating in
       sign.);
    2. velocity Verlet: half a kick, the drift, the soil's update for the increment
       (du_v, ds, dtheta) = (h_n(phi_b0 + theta) - z_n - u_v, dt w_t - d dtheta, dt omega),
       half a kick with the new Q;
    3. peaks, the energy ledger's residual over the energy at launch, the history row.

    Fills ``summ`` (``S_*``) and, when it has rows, ``hist`` (``H_*``); the status
    HISTORY_FULL asks for more rows."""
    mass, inertia, A, C, phi_b0 = blk
    V0, theta0, omega0, slope = lau
    dt_max, t_max = ctl
    g = p[P_G]
    radius = A
    summ[:] = 0.0
    h_n, e, r_k = support(A, C, phi_b0)
    x = np.array([h_n, 0.0, 0.0])
    x0 = x.copy()
    w = np.array([-V0 * math.cos(theta0), V0 * math.sin(theta0), omega0])
    e_in = 0.5 * mass * V0 * V0 + 0.5 * inertia * omega0 * omega0
    e_scale = e_in if e_in > 0.0 else mass * g * radius
    soil = SoilState()
    u_v, slip, t, step = 0.0, 0.0, 0.0, 0
    d = lever_arm(x[0], u_v, p)
    acc = accelerations(soil.force, mass, inertia, d, e, g, slope)
    rows = hist.shape[0]
    if rows:
        hist[0] = record(0, t, x, x0, w, soil, u_v, slip, 0.0, mass, slope, r_k, p)
    row, end, status, resting = 1, END_TIME_LIMIT, OK, 0.0
    mgc, mgs = mass * g * math.cos(slope), mass * g * math.sin(slope)

    while t < t_max:
        stiff = stiffness(footprint(u_v, r_k, p), u_v, soil.spring_force[0], p)
        dt = time_step(dt_max, stiff, mass, inertia, d, p)
        w = w + 0.5 * dt * acc
        x = x + dt * w
        h_n, e, r_k = support(A, C, phi_b0 + x[2])
        u_new = h_n - x[0]
        dtheta = dt * w[2]
        ds = dt * w[1] - d * dtheta
        slip += ds
        status, separated, next_soil = constitutive_update(soil, (u_new - u_v, ds, dtheta), dt,
                                                           u_v, u_new, r_k, radius, stiff, p)
        t += dt
        step += 1
        if status != OK:
            summ[S_FAIL_STEP], summ[S_FAIL_T], summ[S_FAIL_UV] = step, t, u_new
            summ[S_FAIL_V], summ[S_FAIL_DT] = next_soil.force[0], dt
            break
        soil, u_v = next_soil, u_new
        d = lever_arm(x[0], u_v, p)
        acc = accelerations(soil.force, mass, inertia, d, e, g, slope)
        w = w + 0.5 * dt * acc

        # peaks (spec §5)
        F_x, F_z = soil_action(soil.force, slope)
        if F_z / mass > summ[S_AZ_PEAK]:
            summ[S_AZ_PEAK], summ[S_T_AZ] = F_z / mass, t
        if abs(F_x) / mass > summ[S_AX_PEAK]:
            summ[S_AX_PEAK], summ[S_T_AX] = abs(F_x) / mass, t
        if soil.force[0] > summ[S_V_PEAK]:
            summ[S_V_PEAK], summ[S_T_VPEAK] = soil.force[0], t
        summ[S_UZ_MAX] = max(summ[S_UZ_MAX], -to_global(x[1], x[0] - x0[0], slope)[1])
        summ[S_UV_MAX] = max(summ[S_UV_MAX], u_v)
        e_rot = 0.5 * inertia * w[2] ** 2
        summ[S_EROT_MAX] = max(summ[S_EROT_MAX], e_rot)

        # energy ledger (spec §4): launch + gravity's work = kinetic + rotational + the soil's
        e_kin = 0.5 * mass * (w[0] ** 2 + w[1] ** 2)
        w_grav = mgc * (x0[0] - x[0]) + mgs * x[1]
        residual = (e_in + w_grav - e_kin - e_rot - soil.work_viscoplastic
                    - soil.work_radiation - soil.work_slip - soil.elastic_energy) / e_scale
        if not math.isfinite(residual):
            status = NON_FINITE
            summ[S_FAIL_STEP], summ[S_FAIL_T] = step, t
            break
        summ[S_ERR_MAX] = max(summ[S_ERR_MAX], abs(residual))
        if rows:
            if row >= rows:
                status = HISTORY_FULL
                break
            hist[row] = record(row, t, x, x0, w, soil, u_v, slip, acc[2] * inertia, mass,
                               slope, r_k, p)
            row += 1

        # end of the impact (spec §2.12)
        if separated:
            end = END_SEPARATION
            break
        slow = math.hypot(w[0], w[1]) < p[P_REST_SPEED] and soil.force[0] > 0.0
        resting = resting + dt if slow else 0.0
        if resting >= p[P_REST_TIME]:
            end = END_REST
            break

    summ[S_STATUS], summ[S_END], summ[S_STEPS], summ[S_T_END], summ[S_ROWS] = (
        status, end, step, t, row)
    summ[S_UX_END] = to_global(x[1], x[0] - x0[0], slope)[0]
    summ[S_VX_END], summ[S_VZ_END] = to_global(w[1], w[0], slope)
    summ[S_VN_END], summ[S_VT_END], summ[S_SPIN_END] = w
    summ[S_E_IN] = e_in
    summ[S_E_KIN] = 0.5 * mass * (w[0] ** 2 + w[1] ** 2)
    summ[S_E_ROT] = 0.5 * inertia * w[2] ** 2
    summ[S_W_GRAV] = mgc * (x0[0] - x[0]) + mgs * x[1]
    summ[S_W_VP], summ[S_W_RAD] = soil.work_viscoplastic, soil.work_radiation
    summ[S_W_SLIP], summ[S_E_EL] = soil.work_slip, soil.elastic_energy
    summ[S_FROZEN], summ[S_SLIDES] = soil.frozen_updates, soil.sliding_updates
    if end == END_REST:
        summ[S_VX_END] = summ[S_VZ_END] = summ[S_VN_END] = summ[S_VT_END] = 0.0


def integrate_many(P, BLK, LAU, ctl, summ):
    """Many impacts, one after the other (rows of P, BLK, LAU; one summary row each)."""
    no_history = np.zeros((0, N_H))
    for i in range(P.shape[0]):
        integrate(P[i], BLK[i], LAU[i], ctl, no_history, summ[i])
