"""BIMPAM's constitutive update: the macroelement's springs, dashpots, capacity and the
implicit Perzyna return (spec docs/notes/bimpam.md §2-§4).

The functions here are compiled by Numba; :mod:`rockimpact.macro.reference.constitutive`
is their NumPy reference, written separately from the spec (the tests compare the two).
The vectors handed in: ``p`` parameters and options (``P_*``, built by :mod:`rockimpact.macro.parameters`)
and the constitutive state ``c`` (``C_*``): spring forces, total forces, hardening, plastic
displacements, and the soil's work ledger. The block's integration is in
:mod:`rockimpact.macro.kernels`.
"""

from __future__ import annotations

import math

import numpy as np

import numba

from ..jit import kernel as _digest_kernel

kernel = _digest_kernel(options={"cache": True})
parallel_kernel = _digest_kernel(parallel=True, options={"cache": True})
prange = numba.prange

# ---- parameter vector -----------------------------------------------------------------
(P_GAMMA, P_RHO, P_KE, P_NE, P_NU, P_ETA_N, P_ETA_T, P_ETA_R, P_BETA, P_MU, P_PSI,
 P_ALPHA_VT, P_ALPHA_VR, P_GAMMA_V, P_CV, P_D1, P_D2, P_NQ_SQ, P_NG_SG, P_DQ, P_PA, P_K0,
 P_BMIN, P_PMIN, P_G, P_RHOC_MIN, P_UNLOAD, P_TOL, P_DT_SAFETY, P_REST_SPEED, P_REST_TIME,
 P_NUCLEUS, P_LENGTH, P_CONFINE, P_HARDEN, P_POTENTIAL, P_SLIDING, P_DASHPOT, P_FOOTPRINT,
 P_LEVER, P_SLIDE_TEST, P_DIRECTION, P_TIP) = range(43)
N_P = 43

# status codes
OK, NEWTON_FAILED, NON_FINITE, HISTORY_FULL = 0, 1, 2, 3

F_BIG = 1.0e12     # overstress outside the cone sqrt(h^2 + m^2) = xi (F -> infinity there)
EXP_CAP = 200.0    # exp() argument guard of the exponential nucleus (spec §4)
V_M_FLOOR = 1e-12  # [N] bearing capacity floor: V_M -> 0 at first contact
MAX_NEWTON = 40
SUBSTEPS = (1, 4, 16, 64)

# constitutive state (array ``c``): spring forces, total forces, hardening, plastic
# displacements, and the work ledger of the soil; the last Newton solution's change of
# (V, H, M, F), the predictor of the next
(C_VS, C_HS, C_MS, C_V, C_H, C_M, C_LAM, C_SVP, C_TVP, C_WVP, C_WRAD, C_WSLIP,
 C_EEL, C_F, C_FROZEN, C_XI, C_HN, C_MN, C_SLIDING, C_SLIDES, C_PV, C_PH, C_PM,
 C_PF) = range(24)
N_C = 24


@kernel
def footprint(u_v, r_k, p):
    """Footprint radius a [m] for penetration u_v of a body with curvature radius r_k
    (spec §2.1): the cap of the original surface, a = sqrt(u (2 r_k - u)) up to r_k, or
    Hertz's a = sqrt(r_k u) (option ``footprint``)."""
    if u_v <= 0.0:
        return 0.0
    if p[P_FOOTPRINT] == 1.0:
        return math.sqrt(r_k * u_v)
    if u_v >= r_k:
        return r_k
    return math.sqrt(u_v * (2.0 * r_k - u_v))


@kernel
def stiffness(a, u_v, V, p):
    """Far-field springs (K_N, K_T, K_R) and dashpots (C_N, C_T, C_R) for footprint a [m]
    under normal force V [N] (spec §2.2-2.3): Janbu E = k_E p_a (p'/p_a)^n_E with p' the
    contact pressure V / (pi a^2) floored by the geostatic mean stress gamma (u_v + a)
    (1 + 2 K0) / 3; rigid circular punch K_N = 4 G a / (1 - nu), Hall's K_T, rocking K_R;
    Sieffert-Cevaer C = eta K a / V_s."""
    if a <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    nu = p[P_NU]
    pressure = max(p[P_GAMMA] * (u_v + a) * (1.0 + 2.0 * p[P_K0]) / 3.0, p[P_PMIN])
    if p[P_CONFINE] == 0.0:
        pressure = max(pressure, V / (math.pi * a * a))
    E = p[P_KE] * p[P_PA] * (pressure / p[P_PA]) ** p[P_NE]
    G = E / (2.0 * (1.0 + nu))
    vs = math.sqrt(G / p[P_RHO])
    kn = 4.0 * G * a / (1.0 - nu)
    kt = 32.0 * (1.0 - nu) * G * a / (7.0 - 8.0 * nu)
    kr = 8.0 * G * a * a * a / (3.0 * (1.0 - nu))
    return (kn, kt, kr, p[P_ETA_N] * kn * a / vs, p[P_ETA_T] * kt * a / vs,
            p[P_ETA_R] * kr * a / vs)


@kernel
def capacity(a, depth, p):
    """Static bearing capacity V_M [N] of a circular footing of width 2a [m] embedded at
    ``depth`` [m] (spec §2.5, Vesic factors; N_q s_q, N_gamma s_gamma and the d_q
    coefficient are precomputed from phi_M)."""
    width = max(2.0 * a, p[P_BMIN])
    dq = 1.0 + p[P_DQ] * min(depth / width, 1.0)
    vm = math.pi * a * a * p[P_GAMMA] * (depth * p[P_NQ_SQ] * dq + a * p[P_NG_SG])
    return max(vm, V_M_FLOOR)


@kernel
def overstress(V, H, M, vm, width, rho_c, sliding, p):
    """Overstress F = rho(Q)/rho_c - 1 of the Nova-Montrasio family
    f = h^2 + m^2 - xi^2 (1 - xi/rho)^(2 beta) and the unit flow direction (n_v, n_s, n_r)
    in (u_v, s, B theta) space (spec §2.6). While sliding, H is carried by the Mohr-Coulomb
    slider and M by the spring and the toppling cap, so only the penetration mechanism
    (h = m = 0, F = xi/rho_c - 1) flows (spec §2.9). Outside the cone sqrt(h^2 + m^2) >= xi,
    F = F_BIG."""
    xi = V / vm
    if xi <= 0.0:
        return F_BIG, 1.0, 0.0, 0.0
    if sliding:  # the penetration mechanism alone: the tip of the family
        return xi / rho_c - 1.0, 1.0, 0.0, 0.0
    # (the call is latency-bound: few divisions on the chain, one power)
    mu, psi, beta, tip = p[P_MU], p[P_PSI], p[P_BETA], p[P_TIP]
    h = H / (mu * vm)
    m = M / (psi * width * vm)
    r = math.sqrt(h * h + m * m) / xi
    if r == 0.0:
        return xi / rho_c - 1.0, 1.0, 0.0, 0.0
    # tip rounding r_e = sqrt(r^2 + r0^2) - r0 (option; r0 = 0 is the family itself),
    # written without the cancellation that makes it 0 for r below 1e-10 r0
    root = math.sqrt(r * r + tip * tip)
    r_e = r * r / (root + tip)
    if r_e <= 0.0:  # r^2 underflows: the axis
        return xi / rho_c - 1.0, 1.0, 0.0, 0.0
    w = 2.0 * r_e / root  # d(r_e^2)/d(r^2) times 2
    if r_e >= 1.0:
        F = F_BIG
        f_xi = -w * xi * r * r
    else:
        t = r_e ** (1.0 / beta)
        F = xi / ((1.0 - t) * rho_c) - 1.0  # rho = xi / (1 - t)
        # 2 beta xi^2 t^(2 beta - 1) / rho = 2 beta xi (1 - t) r_e^2 / t
        f_xi = -w * xi * r * r + 2.0 * beta * xi * (1.0 - t) * (r_e * r_e / t)
    if p[P_POTENTIAL] == 1.0 and f_xi < 0.0:  # no plastic heave
        f_xi = 0.0
    f_h = w * h / mu
    f_m = w * m / psi
    norm = math.sqrt(f_xi * f_xi + f_h * f_h + f_m * f_m)
    if norm == 0.0:
        return F, 1.0, 0.0, 0.0
    inv = 1.0 / norm
    return F, f_xi * inv, f_h * inv, f_m * inv


@kernel
def overstress_derivatives(nv, ns, nr, V, H, M, vm, width, rho_c, p):
    """The derivatives of the overstress F and of the direction ``n`` = (n_v, n_s, n_r) that
    :func:`overstress` (off the sliding branch) gives at Q = (V, H, M), with respect to Q:
    (dF/dQ (3), dn/dQ (9, row i = n_i), exact). With u = (xi, h, m) = (V/V_M, H/(mu V_M),
    M/(psi B V_M)), r = |(h, m)|/xi, the gradient f = (xi phi(r), w(r) h/mu, w(r) m/psi),
    w = 2 r_e/root, phi = 2 beta (1 - t) r_e^2/t - w r^2, t = r_e^(1/beta), and n = f/|f|,
    so dn = (I - n n^T) df/|f|. ``exact`` is False on the branches where F or n is a constant
    or a limit (xi <= 0, r = 0, outside the cone, |f| = 0): the caller differentiates there
    by finite differences. (Apart from :func:`overstress`, so that a Newton iterate pays for
    the derivatives only where it needs the next Jacobian.)"""
    z3 = (0.0, 0.0, 0.0)
    z9 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    mu, psi, beta, tip = p[P_MU], p[P_PSI], p[P_BETA], p[P_TIP]
    xi = V / vm
    h = H / (mu * vm)
    m = M / (psi * width * vm)
    rr = math.sqrt(h * h + m * m)
    if xi <= 0.0 or rr == 0.0:
        return z3, z9, False
    r = rr / xi
    root = math.sqrt(r * r + tip * tip)
    r_e = r * r / (root + tip)  # sqrt(r^2 + r0^2) - r0, as in overstress
    if r_e <= 0.0 or r_e >= 1.0:
        return z3, z9, False
    w = 2.0 * r_e / root
    dre = r / root                              # d r_e / d r
    dw = 2.0 * r * tip / (root * root * root)   # d w / d r
    t = r_e ** (1.0 / beta)
    dt = t / (beta * r_e) * dre
    q = r_e * r_e / t
    dq = 2.0 * r_e * dre / t - q * dt / t
    phi = -w * r * r + 2.0 * beta * (1.0 - t) * q
    dphi = -(dw * r * r + 2.0 * w * r) + 2.0 * beta * (-dt * q + (1.0 - t) * dq)
    r_u = (-r / xi, h / (rr * xi), m / (rr * xi))   # d r / d (xi, h, m)
    u_q = (1.0 / vm, 1.0 / (mu * vm), 1.0 / (psi * width * vm))  # d u_j / d Q_j
    f_xi = xi * phi
    heave = not (p[P_POTENTIAL] == 1.0 and f_xi < 0.0)
    if not heave:
        f_xi = 0.0
    f_h = w * h / mu
    f_m = w * m / psi
    norm = math.sqrt(f_xi * f_xi + f_h * f_h + f_m * f_m)
    if norm == 0.0:
        return z3, z9, False
    slope = xi / ((1.0 - t) * (1.0 - t) * rho_c) * dt  # dF/dr at fixed xi
    dF = ((1.0 / ((1.0 - t) * rho_c) + slope * r_u[0]) * u_q[0], slope * r_u[1] * u_q[1],
          slope * r_u[2] * u_q[2])
    # df_k / dQ_j, rows k = xi, h, m
    d_xi = (((phi + xi * dphi * r_u[0]) * u_q[0], xi * dphi * r_u[1] * u_q[1],
             xi * dphi * r_u[2] * u_q[2]) if heave else z3)
    d_h = (dw * r_u[0] * h / mu * u_q[0], (dw * r_u[1] * h + w) / mu * u_q[1],
           dw * r_u[2] * h / mu * u_q[2])
    d_m = (dw * r_u[0] * m / psi * u_q[0], dw * r_u[1] * m / psi * u_q[1],
           (dw * r_u[2] * m + w) / psi * u_q[2])
    # dn_i/dQ_j = (df_i/dQ_j - n_i (n . df/dQ_j)) / |f|
    nd = (nv * d_xi[0] + ns * d_h[0] + nr * d_m[0], nv * d_xi[1] + ns * d_h[1] + nr * d_m[1],
          nv * d_xi[2] + ns * d_h[2] + nr * d_m[2])
    inv = 1.0 / norm
    dn = ((d_xi[0] - nv * nd[0]) * inv, (d_xi[1] - nv * nd[1]) * inv,
          (d_xi[2] - nv * nd[2]) * inv,
          (d_h[0] - ns * nd[0]) * inv, (d_h[1] - ns * nd[1]) * inv, (d_h[2] - ns * nd[2]) * inv,
          (d_m[0] - nr * nd[0]) * inv, (d_m[1] - nr * nd[1]) * inv, (d_m[2] - nr * nd[2]) * inv)
    return dF, dn, True


@kernel
def overstress_slopes(V, H, M, vm, width, rho_c, p):
    """:func:`overstress` off the sliding branch with its derivatives with respect to
    Q = (V, H, M): (F, n_v, n_s, n_r, dF/dQ (3), dn/dQ (9, row i = n_i), exact), from
    :func:`overstress_derivatives`."""
    F, nv, ns, nr = overstress(V, H, M, vm, width, rho_c, False, p)
    dF, dn, exact = overstress_derivatives(nv, ns, nr, V, H, M, vm, width, rho_c, p)
    return F, nv, ns, nr, dF, dn, exact


@kernel
def plastic_speed_slope(F, width, radius, p):
    """d g / d F of :func:`plastic_speed` [m/s]; at F <= 0 the slope from the right (L c_v
    for the exponential nucleus, 0 for the power one), where Newton's clamped iterates sit."""
    length = radius if p[P_LENGTH] == 0.0 else width
    if F <= 0.0:
        return length * p[P_CV] if p[P_NUCLEUS] == 0.0 else 0.0
    if p[P_NUCLEUS] == 0.0:
        x = p[P_D1] * (F - p[P_D2])
        if x <= 0.0:
            return length * p[P_CV]
        if x >= EXP_CAP:
            return length * p[P_CV]
        return length * (p[P_CV] + p[P_GAMMA_V] * p[P_D1] * math.exp(x))
    if F >= F_BIG:
        return 0.0
    return length * p[P_GAMMA_V] * p[P_D2] * F ** (p[P_D2] - 1.0)


@kernel
def plastic_speed(F, width, radius, p):
    """Perzyna plastic rate magnitude L gamma_v Phi(F) [m/s] (spec §2.8). Nucleus G1:
    gamma_v Phi = c_v F + gamma_v (exp(Delta1 <F - Delta2>) - 1); G2: gamma_v F^Delta2.
    Length L = R or the footprint width B (option ``length``)."""
    if F <= 0.0:
        return 0.0
    length = radius if p[P_LENGTH] == 0.0 else width
    if p[P_NUCLEUS] == 0.0:
        x = min(p[P_D1] * max(F - p[P_D2], 0.0), EXP_CAP)
        return length * (p[P_CV] * F + p[P_GAMMA_V] * (math.exp(x) - 1.0))
    return length * p[P_GAMMA_V] * min(F, F_BIG) ** p[P_D2]


@kernel
def path_point(Fs, nv, ns, nr, Vtr, Htr, Mtr, k1, k2, k3, width, radius, sliding, p):
    """Q on the return path for overstress Fs and frozen flow direction n:
    Q = Q_tr - dt K_eff (g(Fs) n), with g the Perzyna rate (spec §4 step 4; k = dt K_eff).
    While sliding, H = sign(H_tr) mu V (Mohr-Coulomb, spec §2.9)."""
    g = plastic_speed(Fs, width, radius, p)
    V = Vtr - k1 * g * nv
    M = Mtr - k3 * g * nr / width
    if sliding:
        return V, math.copysign(p[P_MU] * V, Htr), M
    return V, Htr - k2 * g * ns, M


@kernel
def mismatch(Fs, nv, ns, nr, Vtr, Htr, Mtr, k1, k2, k3, vm, width, rho_c, radius, sliding,
             p):
    """F(Q(Fs)) - Fs: positive while the plastic increment is too small; -1 when it
    overshoots out of the admissible region (V <= 0 or outside the cone)."""
    V, H, M = path_point(Fs, nv, ns, nr, Vtr, Htr, Mtr, k1, k2, k3, width, radius, sliding, p)
    if V <= 0.0:
        return -1.0
    F = overstress(V, H, M, vm, width, rho_c, sliding, p)[0]
    if F >= F_BIG:
        return -1.0
    return F - Fs


@kernel
def solve_overstress(F0, F_tr, nv, ns, nr, Vtr, Htr, Mtr, k1, k2, k3, vm, width, rho_c,
                     radius, sliding, p):
    """The overstress Fs of the backward-Euler Perzyna update along a frozen direction:
    root of :func:`mismatch`, bracketed in [0, F_tr] (mismatch(0) = F_tr > 0) and found
    by the Illinois method from the guess F0. Returns (Fs, ok)."""
    a, fa = 0.0, F_tr
    b = min(F_tr, 1e6)
    fb = mismatch(b, nv, ns, nr, Vtr, Htr, Mtr, k1, k2, k3, vm, width, rho_c, radius,
                  sliding, p)
    while fb >= 0.0:
        if b >= F_BIG:
            return b, False
        a, fa = b, fb
        b = min(10.0 * b, F_BIG)
        fb = mismatch(b, nv, ns, nr, Vtr, Htr, Mtr, k1, k2, k3, vm, width, rho_c, radius,
                      sliding, p)
    tol = p[P_TOL]
    x = F0 if a < F0 < b else 0.5 * (a + min(b, 2.0 + a))
    side = 0
    for _ in range(200):
        fx = mismatch(x, nv, ns, nr, Vtr, Htr, Mtr, k1, k2, k3, vm, width, rho_c, radius,
                      sliding, p)
        if abs(fx) <= tol * (1.0 + x):
            return x, True
        if fx > 0.0:
            a, fa = x, fx
            if side == 1:
                fb *= 0.5
            side = 1
        else:
            b, fb = x, fx
            if side == -1:
                fa *= 0.5
            side = -1
        if b - a <= 1e-15 * (1.0 + b):
            return a, fa < 1e3 * tol * (1.0 + a)
        x = a + fa * (b - a) / (fa - fb)
        if not (a < x < b) or fa > 1e3 * (b - a + 1.0):
            x = 0.5 * (a + b) if b - a < 10.0 * (a + 1.0) else math.sqrt((a + 1.0) * (b + 1.0)) - 1.0
    return x, False


@kernel
def return_map(F_tr, nv, ns, nr, F0, Vtr, Htr, Mtr, k1, k2, k3, vm, width, rho_c, radius,
               sliding, p):
    """The overstress along a frozen flow direction (semi-implicit: implicit magnitude,
    explicit direction): exact for a vertical impact and while sliding, where the
    direction is fixed, and the starting point of :func:`newton4` otherwise.
    Returns (V, H, M, F, ok)."""
    Fs, ok = solve_overstress(F0, F_tr, nv, ns, nr, Vtr, Htr, Mtr, k1, k2, k3, vm, width,
                              rho_c, radius, sliding, p)
    V, H, M = path_point(Fs, nv, ns, nr, Vtr, Htr, Mtr, k1, k2, k3, width, radius, sliding, p)
    return V, H, M, Fs, ok


@kernel
def flow_residual(V, H, M, Fs, F, nv, ns, nr, g, Vtr, Htr, Mtr, k1, k2, k3, width, scale):
    """Backward-Euler Perzyna residual in (Q, F) (spec §4 step 4; k = dt K_eff), scaled:
    (Q - Q_tr + k g n) over the norm of Q_tr (M over B) and F(Q) - F, from the overstress
    F(Q) and direction n(Q) at Q and the rate g = g(F)."""
    return ((V - Vtr + k1 * g * nv) / scale, (H - Htr + k2 * g * ns) / scale,
            (M - Mtr + k3 * g * nr / width) / (scale * width), F - Fs)


@kernel
def solve4(J, x):
    """Solve J[:, :4] x = J[:, 4] (4x4, Gaussian elimination with partial pivoting, in
    place); False when singular."""
    for col in range(4):
        piv = col
        for r in range(col + 1, 4):
            if abs(J[r, col]) > abs(J[piv, col]):
                piv = r
        if J[piv, col] == 0.0 or not math.isfinite(J[piv, col]):
            return False
        if piv != col:
            for k in range(5):
                J[col, k], J[piv, k] = J[piv, k], J[col, k]
        for r in range(col + 1, 4):
            f = J[r, col] / J[col, col]
            for k in range(col, 5):
                J[r, k] -= f * J[col, k]
    for r in range(3, -1, -1):
        acc = J[r, 4]
        for k in range(r + 1, 4):
            acc -= J[r, k] * x[k]
        x[r] = acc / J[r, r]
    return True


@kernel
def fd_jacobian(V, H, M, Fs, F, nv, ns, nr, g, r, Vtr, Htr, Mtr, k1, k2, k3, vm, width, rho_c,
                radius, scale, J, p):
    """The finite-difference Jacobian of :func:`flow_residual` at (V, H, M, F), whose
    residual is ``r`` and flow state (F, n, g), into J[:, :4]: where the overstress has no
    slopes (:func:`overstress_slopes`). A step in Q leaves g(F) as it is and a step in F
    leaves F(Q) and n(Q), so each column evaluates only what moves."""
    steps = (1e-7 * scale, 1e-7 * scale, 1e-7 * scale * width, 1e-7 * (1.0 + Fs))
    for j in range(4):
        Vj = V + (steps[0] if j == 0 else 0.0)
        Hj = H + (steps[1] if j == 1 else 0.0)
        Mj = M + (steps[2] if j == 2 else 0.0)
        Fj = Fs + (steps[3] if j == 3 else 0.0)
        Fq, mv, ms, mr, gq = F, nv, ns, nr, g
        if j < 3:
            Fq, mv, ms, mr = overstress(Vj, Hj, Mj, vm, width, rho_c, False, p)
        else:
            gq = plastic_speed(max(Fj, 0.0), width, radius, p)
        q = flow_residual(Vj, Hj, Mj, Fj, Fq, mv, ms, mr, gq, Vtr, Htr, Mtr, k1, k2, k3, width,
                          scale)
        for i in range(4):
            J[i, j] = (q[i] - r[i]) / steps[j]


@kernel
def exact_jacobian(nv, ns, nr, dF, dn, g, dg, k1, k2, k3, width, scale, J):
    """The Jacobian of :func:`flow_residual` with respect to (V, H, M, F) into J[:, :4],
    from the slopes of the overstress and direction (dF, dn) and of the rate (dg)."""
    k = (k1, k2, k3)
    n = (nv, ns, nr)
    rows = (scale, scale, scale * width)
    per = (1.0, 1.0, 1.0 / width)  # the moment row carries k3 g n_r / B
    for i in range(3):
        for j in range(3):
            J[i, j] = ((1.0 if i == j else 0.0) + k[i] * g * dn[3 * i + j] * per[i]) / rows[i]
        J[i, 3] = k[i] * dg * n[i] * per[i] / rows[i]
    for j in range(3):
        J[3, j] = dF[j]
    J[3, 3] = -1.0


@kernel
def newton4(V, H, M, Fs, Vtr, Htr, Mtr, k1, k2, k3, vm, width, rho_c, radius, J, p):
    """Newton on the four unknowns (V, H, M, F) of the implicit update (spec §4 step 4):
    the exact Jacobian (:func:`exact_jacobian`; finite differences where the overstress
    has no slopes), backtracking line search. Returns (V, H, M, F, n_v, n_s, n_r, ok), n
    the flow direction at the returned Q."""
    scale = math.sqrt(Vtr * Vtr + Htr * Htr + (Mtr / width) ** 2)
    x = np.empty(4)
    F, nv, ns, nr = overstress(V, H, M, vm, width, rho_c, False, p)
    g = plastic_speed(max(Fs, 0.0), width, radius, p)
    r = flow_residual(V, H, M, Fs, F, nv, ns, nr, g, Vtr, Htr, Mtr, k1, k2, k3, width, scale)
    norm = math.sqrt(r[0] ** 2 + r[1] ** 2 + r[2] ** 2 + r[3] ** 2)
    for _ in range(MAX_NEWTON):
        if norm <= p[P_TOL]:
            return V, H, M, Fs, nv, ns, nr, True
        # the slopes at the iterate, only now that it needs a step (the converged one none)
        dF, dn, exact = overstress_derivatives(nv, ns, nr, V, H, M, vm, width, rho_c, p)
        if exact:
            exact_jacobian(nv, ns, nr, dF, dn, g, plastic_speed_slope(max(Fs, 0.0), width,
                                                                      radius, p),
                           k1, k2, k3, width, scale, J)
        else:
            fd_jacobian(V, H, M, Fs, F, nv, ns, nr, g, r, Vtr, Htr, Mtr, k1, k2, k3, vm, width,
                        rho_c, radius, scale, J, p)
        for i in range(4):
            J[i, 4] = -r[i]
        if not solve4(J, x):
            return V, H, M, Fs, nv, ns, nr, False
        step = 1.0
        ok = False
        for _ls in range(30):
            Vn, Hn, Mn = V + step * x[0], H + step * x[1], M + step * x[2]
            Fn = max(Fs + step * x[3], 0.0)
            Ft, mv, ms, mr = overstress(Vn, Hn, Mn, vm, width, rho_c, False, p)
            gt = plastic_speed(Fn, width, radius, p)
            q = flow_residual(Vn, Hn, Mn, Fn, Ft, mv, ms, mr, gt, Vtr, Htr, Mtr, k1, k2, k3,
                              width, scale)
            trial = math.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2)
            if math.isfinite(trial) and trial <= (1.0 - 1e-4 * step) * norm:
                ok = True
                break
            step *= 0.5
        if not ok:
            return V, H, M, Fs, nv, ns, nr, False
        V, H, M, Fs, r, norm = Vn, Hn, Mn, Fn, q, trial
        F, nv, ns, nr, g = Ft, mv, ms, mr, gt
    return V, H, M, Fs, nv, ns, nr, norm <= p[P_TOL]


@kernel
def plastic_return(trial, V0, H0, M0, Vtr, Htr, Mtr, k1, k2, k3, vm, width, rho_c, radius,
                   sliding, frozen, c, J, p):
    """The implicit viscoplastic update. Along the penetration axis (vertical impact) or
    while sliding the flow direction is fixed and a bracketed scalar solve is exact;
    otherwise Newton on (V, H, M, F), from the last state moved by the last solution's
    change while the soil flows (a linear predictor), else from the frozen-direction
    estimate. ``frozen`` accepts that estimate (last resort).
    ``trial`` is the overstress and direction at Q_tr (:func:`overstress`).
    Returns (V, H, M, F, n_v, n_s, n_r, ok), n the direction of the plastic increment;
    counts frozen updates in c."""
    F_tr, nv, ns, nr = trial
    fixed = sliding or (ns == 0.0 and nr == 0.0 and H0 == 0.0 and M0 == 0.0)
    flowing = V0 > 0.0 and c[C_F] > 0.0
    if flowing and not fixed and p[P_DIRECTION] == 1.0:  # explicit direction
        mv, ms, mr = overstress(V0, H0, M0, vm, width, rho_c, sliding, p)[1:]
        V, H, M, Fs, ok = return_map(F_tr, mv, ms, mr, c[C_F], Vtr, Htr, Mtr, k1, k2, k3, vm,
                                     width, rho_c, radius, sliding, p)
        if ok:
            return V, H, M, Fs, mv, ms, mr, ok
    if fixed or frozen or not flowing:
        V, H, M, Fs, ok = return_map(F_tr, nv, ns, nr, c[C_F], Vtr, Htr, Mtr, k1, k2, k3, vm,
                                     width, rho_c, radius, sliding, p)
        if fixed or (frozen and ok):
            if frozen and ok and not fixed:
                c[C_FROZEN] += 1.0
            return V, H, M, Fs, nv, ns, nr, ok
        if not ok:
            V, H, M, Fs = Vtr, Htr, Mtr, min(F_tr, 1.0)
    else:
        V, H, M, Fs, nv, ns, nr, ok = newton4(V0 + c[C_PV], H0 + c[C_PH], M0 + c[C_PM],
                                              max(c[C_F] + c[C_PF], 0.0), Vtr, Htr, Mtr, k1,
                                              k2, k3, vm, width, rho_c, radius, J, p)
        if ok:
            c[C_PV], c[C_PH], c[C_PM], c[C_PF] = V - V0, H - H0, M - M0, Fs - c[C_F]
            return V, H, M, Fs, nv, ns, nr, ok
        V, H, M, Fs = V0, H0, M0, c[C_F]  # the predictor led astray: from the last state
    V, H, M, Fs, nv, ns, nr, ok = newton4(V, H, M, Fs, Vtr, Htr, Mtr, k1, k2, k3, vm, width,
                                          rho_c, radius, J, p)
    if ok:
        c[C_PV], c[C_PH], c[C_PM], c[C_PF] = V - V0, H - H0, M - M0, Fs - c[C_F]
    else:
        c[C_PV] = c[C_PH] = c[C_PM] = c[C_PF] = 0.0
    return V, H, M, Fs, nv, ns, nr, ok


@kernel
def update_once(c, du, ds, dth, dt, kn, kt, kr, cn, ct, cr, r0, u_v, a, width, radius, frozen,
                may_slide, J, p):
    """One constitutive increment (spec §4 steps 3-6) of the state ``c`` for the increment
    (du, ds, dth) over dt. Returns (status, separated)."""
    parallel = p[P_DASHPOT] == 1.0
    # the force the slider carries: all of Q in series, the spring part in parallel
    e1 = kn + (0.0 if parallel else cn / dt)
    e2 = kt + (0.0 if parallel else ct / dt)
    e3 = kr + (0.0 if parallel else cr / dt)
    Vtr, Htr, Mtr = c[C_VS] + e1 * du, c[C_HS] + e2 * ds, c[C_MS] + e3 * dth
    if parallel:
        V0, H0, M0 = c[C_VS], c[C_HS], c[C_MS]
    else:
        V0, H0, M0 = c[C_V], c[C_H], c[C_M]
    if Vtr <= 0.0:  # unilateral contact (spec §2.12)
        separated = du < 0.0
        for k in (C_VS, C_HS, C_MS, C_V, C_H, C_M, C_XI, C_HN, C_MN, C_F, C_PV, C_PH, C_PM,
                  C_PF):
            c[k] = 0.0
        return OK, separated
    # hardening (spec §2.7): exponential rho_c or "ploughing" embedment
    if p[P_HARDEN] == 0.0:
        vm = capacity(a, u_v, p)
        rho_c = max(1.0 - math.exp(-r0 * c[C_LAM] / vm), p[P_RHOC_MIN])
    else:
        depth = u_v + p[P_ALPHA_VT] * abs(c[C_SVP]) + p[P_ALPHA_VR] * width * abs(c[C_TVP])
        vm = capacity(a, depth, p)
        rho_c = 1.0
    # sliding when the Nova-Montrasio return finds no admissible state inside the cone
    # |H| < mu V (spec §2.9), or (option "trial") as soon as the trial leaves the cone
    sliding = p[P_SLIDE_TEST] == 1.0 and abs(Htr) >= p[P_MU] * Vtr
    trial = overstress(Vtr, Htr, Mtr, vm, width, rho_c, sliding, p)
    V, H, M, Fs = Vtr, Htr, Mtr, 0.0
    nv, ns, nr = 1.0, 0.0, 0.0
    if trial[0] > 0.0 and not sliding:
        V, H, M, Fs, nv, ns, nr, ok = plastic_return(trial, V0, H0, M0, Vtr, Htr, Mtr, e1 * dt,
                                                     e2 * dt, e3 * dt, vm, width, rho_c, radius,
                                                     False, frozen, c, J, p)
        if not ok and not may_slide:
            return NEWTON_FAILED, False
        sliding = not ok  # no admissible state inside the cone: the block slides
        if sliding:
            c[C_SLIDES] += 1.0
    if sliding:
        trial = overstress(Vtr, Htr, Mtr, vm, width, rho_c, True, p)
        V, H, M, Fs = Vtr, math.copysign(p[P_MU] * Vtr, Htr), Mtr, 0.0
        if trial[0] > 0.0 and p[P_SLIDING] == 0.0:
            V, H, M, Fs, nv, ns, nr, ok = plastic_return(trial, V0, H0, M0, Vtr, Htr, Mtr,
                                                         e1 * dt, e2 * dt, e3 * dt, vm, width,
                                                         rho_c, radius, True, frozen, c, J, p)
            if not ok:
                return NEWTON_FAILED, False
    dvp1 = dvp2 = dvp3 = slip = 0.0
    if Fs > 0.0:
        g = plastic_speed(Fs, width, radius, p) * dt
        dvp1 = g * nv
        dvp3 = g * nr / width
        if not sliding:
            dvp2 = g * ns
    if sliding and e2 > 0.0:
        slip = (Htr - H) / e2
    # toppling cap |M| <= psi B V (spec §2.9)
    topple = 0.0
    m_cap = p[P_PSI] * width * V
    if abs(M) > m_cap and e3 > 0.0:
        topple = (M - math.copysign(m_cap, M)) / e3
    # elastic increments, springs and ledger (trapezoids over the step)
    de1, de2, de3 = du - dvp1, ds - dvp2 - slip, dth - dvp3 - topple
    V_old, H_old, M_old = c[C_V], c[C_H], c[C_M]
    Vs_old, Hs_old, Ms_old = c[C_VS], c[C_HS], c[C_MS]
    c[C_VS] += kn * de1
    c[C_HS] += kt * de2
    c[C_MS] += kr * de3
    # the dashpot sees the whole increment in parallel, the elastic one in series
    r1, r2, r3 = (du, ds, dth) if parallel else (de1, de2, de3)
    V = c[C_VS] + cn * r1 / dt
    H = c[C_HS] + ct * r2 / dt
    M = c[C_MS] + cr * r3 / dt
    c[C_WRAD] += 0.5 * ((V_old - Vs_old + V - c[C_VS]) * r1 + (H_old - Hs_old + H - c[C_HS]) * r2
                        + (M_old - Ms_old + M - c[C_MS]) * r3)
    c[C_EEL] += 0.5 * ((Vs_old + c[C_VS]) * de1 + (Hs_old + c[C_HS]) * de2
                       + (Ms_old + c[C_MS]) * de3)
    # the slider carries Q in series, the springs' Q_s in parallel
    if parallel:
        V_sl, H_sl, M_sl = Vs_old + c[C_VS], Hs_old + c[C_HS], Ms_old + c[C_MS]
    else:
        V_sl, H_sl, M_sl = V_old + V, H_old + H, M_old + M
    c[C_WVP] += 0.5 * (V_sl * dvp1 + H_sl * dvp2 + M_sl * dvp3)
    c[C_WSLIP] += 0.5 * (H_sl * slip + M_sl * topple)
    c[C_V], c[C_H], c[C_M] = V, H, M
    c[C_XI], c[C_HN], c[C_MN] = V / vm, H / (p[P_MU] * vm), M / (p[P_PSI] * width * vm)
    c[C_F] = Fs
    if Fs <= 0.0:  # no flow: the next flow starts without a predictor
        c[C_PV] = c[C_PH] = c[C_PM] = c[C_PF] = 0.0
    c[C_SLIDING] = 1.0 if sliding else 0.0
    c[C_LAM] += dvp1 + p[P_ALPHA_VT] * abs(dvp2) + p[P_ALPHA_VR] * width * abs(dvp3)
    if c[C_LAM] < 0.0:
        c[C_LAM] = 0.0
    c[C_SVP] += dvp2
    c[C_TVP] += dvp3
    if not (math.isfinite(V) and math.isfinite(H) and math.isfinite(M)):
        return NON_FINITE, False
    return OK, False


@kernel
def constitutive_update(c, backup, J, du, ds, dth, dt, u_v, u_v_new, r_k, radius, stiff, p):
    """The soil's answer Q to the increment (du, ds, dth) (spec §4 steps 3-6) with the
    stiffness ``stiff`` = (K_N, K_T, K_R, C_N, C_T, C_R) of the start of the step; on a
    Newton failure the increment is split into 4, 16 and 64 sub-increments.
    Returns (status, separated)."""
    kn, kt, kr, cn, ct, cr = stiff
    r0 = kn  # N-M's hardening slope R0 = K_N on loading (spec §2.7)
    if du < 0.0:  # unloading stiffness (option, spec §6 item 12)
        kn *= p[P_UNLOAD]
        cn *= p[P_UNLOAD]
    for k in range(N_C):
        backup[k] = c[k]
    status = OK
    separated = False
    # implicit Nova-Montrasio return on 1, 4, 16, 64 sub-increments; then frozen
    # directions; then Mohr-Coulomb sliding where no admissible state exists inside the cone
    for attempt in range(len(SUBSTEPS) + 2):
        n = SUBSTEPS[min(attempt, len(SUBSTEPS) - 1)]
        frozen = attempt >= len(SUBSTEPS)
        may_slide = attempt == len(SUBSTEPS) + 1
        for k in range(N_C):
            c[k] = backup[k]
        if n > 1:  # the predictor is a whole step's change: none for a sub-increment
            c[C_PV] = c[C_PH] = c[C_PM] = c[C_PF] = 0.0
        status = OK
        separated = False
        for i in range(n):
            u = u_v + (u_v_new - u_v) * (i + 1.0) / n
            a = footprint(u, r_k, p)
            width = max(2.0 * a, p[P_BMIN])
            status, separated = update_once(c, du / n, ds / n, dth / n, dt / n, kn, kt, kr, cn,
                                            ct, cr, r0, u, a, width, radius, frozen, may_slide, J,
                                            p)
            if status != OK or separated:
                break
        if status == OK:
            return OK, separated
    return status, False
