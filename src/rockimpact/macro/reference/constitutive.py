"""BIMPAM's soil, the reference: the constitutive law and its implicit update written from
docs/notes/bimpam.md §2-§4, one documented step per function.

Notation (spec §1). Generalized forces Q = (V, H, M) and displacements q = (u_v, s, theta).
Most of the algebra is done in the *length-scaled* pair

    Q^ = (V, H, M/B)        q^ = (u_v, s, B theta)        (Q^ . q^ = Q . q, the work)

in which the flow direction n is a unit vector (spec §2.6) and the three components are
alike. B = max(2a, B_min) is the footprint width.

What the reference shares with :mod:`rockimpact.macro.constitutive`: the layout of the
parameter vector (``P_*``), the status codes and the numerical limits (F_BIG, EXP_CAP,
V_M_FLOOR, MAX_NEWTON, SUBSTEPS). The algorithmic choices that decide the result are the
kernels' and are stated where they are made: the order of the fall-backs, the Newton
tolerance on the same scaled residual (``newton_tolerance``), its line search and its
starting points. Where the kernels stop an iteration at that tolerance, the reference
solves to rounding (``brentq`` to 1e-14, Newton polished), so the two differ by the
kernels' iteration error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import brentq

from ..constitutive import (  # the layout of the shared vectors and the numerical limits
    EXP_CAP, F_BIG, MAX_NEWTON, NEWTON_FAILED, NON_FINITE, OK, P_ALPHA_VR, P_ALPHA_VT,
    P_BETA, P_BMIN, P_CONFINE, P_CV, P_D1, P_D2, P_DASHPOT, P_DIRECTION, P_DQ, P_ETA_N,
    P_ETA_R, P_ETA_T, P_FOOTPRINT, P_GAMMA, P_GAMMA_V, P_HARDEN, P_K0, P_KE, P_LENGTH, P_MU,
    P_NE, P_NG_SG, P_NQ_SQ, P_NU, P_NUCLEUS, P_PA, P_PMIN, P_POTENTIAL, P_PSI, P_RHO,
    P_RHOC_MIN, P_SLIDE_TEST, P_SLIDING, P_TIP, P_TOL, P_UNLOAD, SUBSTEPS, V_M_FLOOR,
)

AXIS = np.array([1.0, 0.0, 0.0])  # the penetration direction in q^ space
#: Complex-step size relative to |Q^| (the slopes are exact to rounding for any tiny step).
COMPLEX_STEP = 1e-30
#: Forward-difference step relative to norm(Q^_tr) where the family has no slopes (the kernels').
DIFFERENCE_STEP = 1e-7


# ---- §2.1-2.3, 2.5: geometry, far field, capacity ---------------------------------------

def footprint(u_v, r_k, p):
    """Footprint radius a [m] at penetration u_v of a body of contact curvature radius r_k
    (spec §2.1): the circle cut from the body by the original surface,
    a = sqrt(u_v (2 r_k - u_v)), a = r_k beyond u_v = r_k; or Hertz's a = sqrt(r_k u_v)."""
    if u_v <= 0.0:
        return 0.0
    if p[P_FOOTPRINT] == 1.0:  # option footprint = "hertz"
        return math.sqrt(r_k * u_v)
    return r_k if u_v >= r_k else math.sqrt(u_v * (2.0 * r_k - u_v))


def confining_pressure(a, u_v, V, p):
    """p' of Janbu's law [Pa] (spec §2.2): the geostatic mean stress
    gamma (u_v + a) (1 + 2 K0)/3 at the footprint's depth, not below p_min, raised to the
    contact pressure V / (pi a^2) (option confinement = "contact", the default)."""
    geostatic = max(p[P_GAMMA] * (u_v + a) * (1.0 + 2.0 * p[P_K0]) / 3.0, p[P_PMIN])
    if p[P_CONFINE] == 0.0:
        return max(geostatic, V / (math.pi * a * a))
    return geostatic


def stiffness(a, u_v, V, p):
    """Springs and dashpots of the far field for footprint a under normal force V (spec
    §2.2-2.3), as ``(K_N, K_T, K_R, C_N, C_T, C_R)``:

        E = k_E p_a (p'/p_a)^n_E,  G = E / (2 (1 + nu)),  V_s = sqrt(G / rho)
        K_N = 4 G a / (1 - nu)   K_T = 32 (1 - nu) G a / (7 - 8 nu)   K_R = 8 G a^3 / (3 (1 - nu))
        C_i = eta_i K_i a / V_s                      (Sieffert & Cevaer)

    All zero without a footprint."""
    if a <= 0.0:
        return (0.0,) * 6
    nu = p[P_NU]
    E = p[P_KE] * p[P_PA] * (confining_pressure(a, u_v, V, p) / p[P_PA]) ** p[P_NE]
    G = E / (2.0 * (1.0 + nu))
    shear_wave_speed = math.sqrt(G / p[P_RHO])
    springs = (4.0 * G * a / (1.0 - nu),
               32.0 * (1.0 - nu) * G * a / (7.0 - 8.0 * nu),
               8.0 * G * a ** 3 / (3.0 * (1.0 - nu)))
    etas = (p[P_ETA_N], p[P_ETA_T], p[P_ETA_R])
    dashpots = tuple(eta * k * a / shear_wave_speed for eta, k in zip(etas, springs))
    return springs + dashpots


def capacity(a, depth, p):
    """Static bearing capacity V_M [N] (spec §2.5): Vesic's circular footing of width
    B = max(2a, B_min) at embedment D = ``depth``,

        V_M = pi a^2 gamma (D N_q s_q d_q + (B/2) N_gamma s_gamma),  d_q = 1 + c min(D/B, 1)

    with B/2 taken as a (the footprint's radius) and N_q s_q, N_gamma s_gamma, c from phi_M
    (``parameters.parameter_vector``); floored at V_M_FLOOR (V_M = 0 at first contact)."""
    width = max(2.0 * a, p[P_BMIN])
    depth_factor = 1.0 + p[P_DQ] * min(depth / width, 1.0)
    vm = math.pi * a * a * p[P_GAMMA] * (depth * p[P_NQ_SQ] * depth_factor + a * p[P_NG_SG])
    return max(vm, V_M_FLOOR)


# ---- §2.6: the Nova-Montrasio family, overstress and flow direction ----------------------

def _family(V, H, M, vm, width, rho_c, p):
    """The loading surface through Q and its outward gradient, for real or complex Q (the
    complex step of :func:`overstress_slopes`; branches are chosen on real parts).

    Normalised forces xi = V/V_M, h = H/(mu V_M), m = M/(psi B V_M) and the obliquity
    r = sqrt(h^2 + m^2)/xi. The family f = h^2 + m^2 - xi^2 (1 - xi/rho)^(2 beta) is, with
    the tip rounded (r_e = sqrt(r^2 + r0^2) - r0, r0 = ``tip_rounding``; r_e = r for r0 = 0),

        r_e = (1 - xi/rho)^beta   =>   rho(Q) = xi / (1 - t),  t = r_e^(1/beta),
        overstress F = rho(Q)/rho_c - 1   (F_BIG on and outside the cone r_e >= 1)

    and its gradient with respect to (xi, h, m) at fixed rho, f = xi^2 r_e^2 - xi^2 t^(2 beta):

        f_xi = xi (2 beta (1 - t) r_e^2 / t - w r^2),  f_h = w h,  f_m = w m,
        w = d(r_e^2)/d(r^2) 2 = 2 r_e / sqrt(r^2 + r0^2)

    (outside the cone t is taken as 1, the family's limit there). In q^ space the gradient
    is V_M (df/dV, df/dH, B df/dM) = (f_xi, f_h/mu, f_m/psi).

    Returns (F, gradient in q^ space, smooth); ``smooth`` is False where F or the direction
    is a constant or a limit: no load (xi <= 0), the axis (r = 0), the cone or beyond."""
    mu, psi, beta, r0 = p[P_MU], p[P_PSI], p[P_BETA], p[P_TIP]
    xi = V / vm
    if xi.real <= 0.0:
        return F_BIG, AXIS, False
    h = H / (mu * vm)
    m = M / (psi * width * vm)
    r2 = (h * h + m * m) / (xi * xi)
    root = (r2 + r0 * r0) ** 0.5
    r_e = r2 / (root + r0)  # sqrt(r^2 + r0^2) - r0 without cancellation
    if r2.real == 0.0 or r_e.real <= 0.0:  # on the axis, or r^2 underflows: the tip
        return xi / rho_c - 1.0, AXIS, False
    w = 2.0 * r_e / root
    inside = r_e.real < 1.0
    if inside:
        t = r_e ** (1.0 / beta)
        F = xi / (1.0 - t) / rho_c - 1.0
        f_xi = xi * (2.0 * beta * (1.0 - t) * r_e * r_e / t - w * r2)
    else:
        F = F_BIG
        f_xi = -xi * w * r2
    if p[P_POTENTIAL] == 1.0 and f_xi.real < 0.0:  # option potential = "no_dilatancy"
        f_xi = 0.0 * f_xi
    gradient = np.array([f_xi, w * h / mu, w * m / psi])
    if (gradient.real == 0.0).all():
        return F, AXIS, False
    return F, gradient, inside


def _unit(vector):
    """vector / norm(vector), norm(v) = sqrt(v . v) (analytic, for the complex step)."""
    return vector / np.sum(vector * vector) ** 0.5


def overstress(V, H, M, vm, width, rho_c, sliding, p):
    """Overstress F and unit flow direction n = (n_v, n_s, n_r) in q^ space at Q (spec
    §2.6, associated flow: n is the normal of the loading surface through Q). While
    sliding the Mohr-Coulomb slider carries H and only the penetration mechanism flows
    (spec §2.9): F = xi/rho_c - 1, n = (1, 0, 0). Without load (xi <= 0) F = F_BIG."""
    if sliding:
        xi = V / vm
        return (F_BIG if xi <= 0.0 else xi / rho_c - 1.0), 1.0, 0.0, 0.0
    F, gradient, _ = _family(V, H, M, vm, width, rho_c, p)
    n = _unit(gradient)
    return F, n[0], n[1], n[2]


def overstress_slopes(V, H, M, vm, width, rho_c, p):
    """:func:`overstress` (off the sliding branch) and its slopes with respect to
    Q = (V, H, M): ``(F, n_v, n_s, n_r, dF/dQ (3,), dn/dQ (3, 3) [i, j] = dn_i/dQ_j,
    exact)``, by complex-step differentiation (Squire & Trapp 1998):
    dF/dQ_j = Im F(Q + i eps e_j) / eps, exact to rounding where the family is smooth.
    ``exact`` is False (slopes zero) where it is not (see :func:`_family`)."""
    F, gradient, smooth = _family(V, H, M, vm, width, rho_c, p)
    n = _unit(gradient)
    dF, dn = np.zeros(3), np.zeros((3, 3))
    if not smooth:
        return F, n[0], n[1], n[2], dF, dn, False
    Q = np.array([V, H, M], dtype=complex)
    for j, eps in enumerate(COMPLEX_STEP * (abs(V) + abs(H) + abs(M) / width)
                            * np.array([1.0, 1.0, width])):
        Qj = Q.copy()
        Qj[j] += 1j * eps
        Fj, gradient_j, _ = _family(*Qj, vm, width, rho_c, p)
        dF[j] = Fj.imag / eps
        dn[:, j] = _unit(gradient_j).imag / eps
    return F, n[0], n[1], n[2], dF, dn, True


# ---- §2.8: the viscous nucleus ------------------------------------------------------------

def _perzyna_length(width, radius, p):
    """L of the Perzyna rate: the block radius R, or the footprint width B (option)."""
    return radius if p[P_LENGTH] == 0.0 else width


def plastic_speed(F, width, radius, p):
    """Magnitude of the plastic rate norm(q^_vp') = L gamma_v Phi(F) [m/s] (spec §2.8), zero for
    F <= 0. Nucleus G1: gamma_v Phi = c_v F + gamma_v (exp(Delta1 <F - Delta2>) - 1), the
    exponent capped at EXP_CAP (spec §4); G2: gamma_v Phi = gamma_v F^Delta2."""
    if F <= 0.0:
        return 0.0
    L = _perzyna_length(width, radius, p)
    if p[P_NUCLEUS] == 0.0:
        exponent = min(p[P_D1] * max(F - p[P_D2], 0.0), EXP_CAP)
        return L * (p[P_CV] * F + p[P_GAMMA_V] * math.expm1(exponent))
    return L * p[P_GAMMA_V] * min(F, F_BIG) ** p[P_D2]


def plastic_speed_slope(F, width, radius, p):
    """d norm(q^_vp')/dF [m/s] of :func:`plastic_speed`; at F <= 0 the slope from the right
    (L c_v for G1, 0 for G2), where Newton's clamped iterates sit, and the slope of the
    linear branch where the exponent is 0 or capped."""
    L = _perzyna_length(width, radius, p)
    if p[P_NUCLEUS] == 0.0:
        exponent = p[P_D1] * (F - p[P_D2])
        if F <= 0.0 or not 0.0 < exponent < EXP_CAP:
            return L * p[P_CV]
        return L * (p[P_CV] + p[P_GAMMA_V] * p[P_D1] * math.exp(exponent))
    if F <= 0.0 or F >= F_BIG:
        return 0.0
    return L * p[P_GAMMA_V] * p[P_D2] * F ** (p[P_D2] - 1.0)


# ---- §4 step 4: the backward-Euler Perzyna update ----------------------------------------

@dataclass
class Increment:
    """What one constitutive update works with: the trial force Q_tr = Q_s + K_eff dq, the
    start Q_0 (the last total force in series, the springs' in parallel), the relaxation
    k = dt K_eff in q^ space (dt K_eff over (1, 1, B^2)), and the step's V_M, B, rho_c, R."""

    trial: np.ndarray
    start: np.ndarray
    k: np.ndarray
    vm: float
    width: float
    rho_c: float
    radius: float
    p: np.ndarray

    def scaled(self, Q):
        """Q^ = (V, H, M/B)."""
        return np.array([Q[0], Q[1], Q[2] / self.width])

    def unscaled(self, Qh):
        """Q = (V, H, B M^)."""
        return np.array([Qh[0], Qh[1], Qh[2] * self.width])

    def speed(self, F):
        return plastic_speed(F, self.width, self.radius, self.p)


def along_direction(F, n, inc, sliding):
    """The force reached by an increment whose plastic part flows along the fixed direction
    n at overstress F: Q^ = Q^_tr - k g(F) n (g the Perzyna rate). While sliding
    H = sign(H_tr) mu V instead (the Mohr-Coulomb slider, spec §2.9)."""
    Qh = inc.scaled(inc.trial) - inc.k * inc.speed(F) * n
    if sliding:
        Qh[1] = math.copysign(inc.p[P_MU] * Qh[0], inc.trial[1])
    return inc.unscaled(Qh)


def first_sign_change(f, low, high, points=8, width=1e-4):
    """A sub-bracket [a, b] of [low, high] (f(low) >= 0 > f(high)) holding f's first sign
    change: the first negative of ``points`` equal divisions, repeatedly, until
    b - a <= ``width`` (1 + a). (A sign change narrower than that, the first of several,
    would be missed: none was found in the cases tested.)"""
    while high - low > width * (1.0 + low):
        grid = np.linspace(low, high, points + 1)
        for left, right in zip(grid[:-1], grid[1:]):
            if f(right) < 0.0:
                low, high = left, right
                break
    return low, high


def frozen_direction_return(n, F_trial, inc, sliding):
    """Backward Euler along a fixed flow direction (spec §4 step 4, the implicit magnitude
    with an explicit direction): the overstress F of the root of F(Q(F)) = F, with Q(F) from
    :func:`along_direction`. Exact where n does not change (the penetration axis, sliding).

    The path is a straight line from the trial (overstress F_trial > 0) inwards; where Q(F)
    leaves the admissible region (V <= 0 or outside the cone, which a line leaves only
    once) F(Q(F)) - F counts as negative. The answer is the *first* root along the path,
    where the retreating force first meets its loading surface: off the fixed directions
    the mismatch can cross zero again before the path nears the cone on its far side
    (F -> infinity there). The bracket [0, b] grows from b = min(F_trial, 1e6) tenfold
    until the sign changes (none below F_BIG: failure), :func:`first_sign_change` narrows
    it to its first sign change and ``brentq`` solves that to 1e-14. The update fails
    (``ok`` False) where that sign change is a jump, not a root: the path crosses the cone
    before the viscous rate can bring Q back on the loading surface (no admissible state
    along n). Returns (Q, F, ok)."""
    p = inc.p

    def mismatch(F):
        if F == 0.0:
            return F_trial
        Q = along_direction(F, n, inc, sliding)
        if Q[0] <= 0.0:
            return -1.0
        F_Q = overstress(*Q, inc.vm, inc.width, inc.rho_c, sliding, p)[0]
        return -1.0 if F_Q >= F_BIG else F_Q - F

    low, high = 0.0, min(F_trial, 1e6)
    while mismatch(high) >= 0.0:
        if high >= F_BIG:
            return inc.trial, high, False
        low, high = high, min(10.0 * high, F_BIG)
    low, high = first_sign_change(mismatch, low, high)
    try:
        F = brentq(mismatch, low, high, xtol=1e-14, rtol=4 * np.finfo(float).eps, maxiter=500)
    except RuntimeError:
        return inc.trial, low, False
    ok = abs(mismatch(F)) <= 1e3 * p[P_TOL] * (1.0 + F)
    return along_direction(F, n, inc, sliding), F, ok


def newton_residual(z, inc, scale):
    """The backward-Euler Perzyna residual in z = (Q^, F) (spec §4 step 4), with the
    overstress F(Q) and direction n(Q) of the loading surface through Q:

        R = ( (Q^ - Q^_tr + k g(F) n(Q)) / norm(Q^_tr) ,  F(Q) - F )

    Returns (R, n(Q), (F(Q), dF/dQ, dn/dQ, exact) for the Jacobian)."""
    Q = inc.unscaled(z[:3])
    F_Q, nv, ns, nr, dF, dn, exact = overstress_slopes(*Q, inc.vm, inc.width, inc.rho_c,
                                                        inc.p)
    n = np.array([nv, ns, nr])
    F = z[3]
    force = (z[:3] - inc.scaled(inc.trial) + inc.k * inc.speed(F) * n) / scale
    return np.append(force, F_Q - F), n, (dF, dn, exact)


def newton_jacobian(z, R, n, slopes, inc, scale):
    """dR/dz. Where the family is smooth, from the slopes of F(Q) and n(Q) (in q^ space
    dn/dQ^ = dn/dQ diag(1, 1, B)) and of the rate g:

        dR_Q/dQ^ = (I + k g dn/dQ^) / norm(Q^_tr),  dR_Q/dF = k g'(F) n / norm(Q^_tr),
        dR_F/dQ^ = dF/dQ^,                      dR_F/dF = -1;

    elsewhere by forward differences of step 1e-7 norm(Q^_tr) in Q^ and 1e-7 (1 + F) in F (the
    kernels' steps: they decide Newton's path from a trial outside the cone)."""
    dF, dn, exact = slopes
    F = z[3]
    J = np.empty((4, 4))
    if exact:
        to_scaled = np.array([1.0, 1.0, inc.width])
        g = inc.speed(F)
        J[:3, :3] = (np.eye(3) + (inc.k * g)[:, None] * dn * to_scaled) / scale
        J[:3, 3] = inc.k * plastic_speed_slope(F, inc.width, inc.radius, inc.p) * n / scale
        J[3, :3] = dF * to_scaled
        J[3, 3] = -1.0
        return J
    steps = DIFFERENCE_STEP * np.array([scale, scale, scale, 1.0 + F])
    for j in range(4):
        zj = z.copy()
        zj[j] += steps[j]
        if j == 3:  # a step in F moves the rate only
            Rj = R.copy()
            Rj[:3] += inc.k * (inc.speed(max(zj[3], 0.0)) - inc.speed(F)) * n / scale
            Rj[3] -= steps[3]
        else:
            Rj = newton_residual(zj, inc, scale)[0]
        J[:, j] = (Rj - R) / steps[j]
    return J


def newton_return(Q, F, inc):
    """Backward Euler with an implicit direction (spec §4 step 4): Newton on z = (Q^, F)
    from (Q, F), with the kernels' stopping and safeguards, which decide when an increment
    is split: norm(R) <= ``newton_tolerance`` within MAX_NEWTON iterations, each step
    halved (at most 30 times) until norm(R) falls by at least 1e-4 of the step's fraction,
    F >= 0. Once converged, polished: further steps while they reduce norm(R) (to rounding).
    Returns (Q, F, n(Q), ok)."""
    tol = inc.p[P_TOL]
    scale = np.linalg.norm(inc.scaled(inc.trial))
    z = np.append(inc.scaled(Q), max(F, 0.0))
    R, n, slopes = newton_residual(z, inc, scale)
    norm = np.linalg.norm(R)
    converged = False
    for _ in range(MAX_NEWTON + 1):
        if norm <= tol:
            converged = True
            break
        if _ == MAX_NEWTON:
            break
        try:
            dz = np.linalg.solve(newton_jacobian(z, R, n, slopes, inc, scale), -R)
        except np.linalg.LinAlgError:
            break
        step = 1.0
        for _halving in range(30):
            zt = z + step * dz
            zt[3] = max(zt[3], 0.0)
            Rt, nt, slopes_t = newton_residual(zt, inc, scale)
            trial_norm = np.linalg.norm(Rt)
            if math.isfinite(trial_norm) and trial_norm <= (1.0 - 1e-4 * step) * norm:
                break
            step *= 0.5
        else:
            break
        z, R, n, slopes, norm = zt, Rt, nt, slopes_t, trial_norm
    if not converged:
        return inc.unscaled(z[:3]), z[3], n, False
    for _polish in range(4):
        if norm == 0.0:
            break
        try:
            dz = np.linalg.solve(newton_jacobian(z, R, n, slopes, inc, scale), -R)
        except np.linalg.LinAlgError:
            break
        zt = z + dz
        zt[3] = max(zt[3], 0.0)
        Rt, nt, slopes_t = newton_residual(zt, inc, scale)
        trial_norm = np.linalg.norm(Rt)
        if not trial_norm < 0.5 * norm:
            break
        z, R, n, slopes, norm = zt, Rt, nt, slopes_t, trial_norm
    return inc.unscaled(z[:3]), z[3], n, True


def perzyna_return(trial, inc, state, sliding, frozen):
    """The implicit viscoplastic update of one increment (spec §4 step 4), in the kernels'
    order of attempts:

    1. the direction is fixed (sliding, or a load on the penetration axis from a load on
       it): the frozen-direction return along the trial's direction is exact;
    2. option direction = "explicit", while the soil flows: the frozen-direction return
       along the direction of the last state. Along such a direction the scalar equation
       often has several roots within 1 % of F; the reference takes the first, the
       kernels the one their iteration reaches from the last F, so the backends differ
       under this option;
    3. while the soil flows (V_0 > 0 and F_0 > 0): Newton from the last state moved by the
       last Newton solution's change (a linear predictor), then from the last state;
    4. otherwise: Newton from the frozen-direction estimate along the trial's direction,
       or, where that has none, from the trial with F = min(F_tr, 1);
    5. ``frozen`` (a late fall-back of :func:`constitutive_update`): the frozen-direction
       estimate is accepted as it is, and counted.

    ``trial`` = (F_tr, n_tr) at Q_tr. Returns (Q, F, n, ok); sets the state's predictor."""
    F_trial, n_trial = trial
    p = inc.p
    V0, H0, M0 = inc.start
    fixed = sliding or (n_trial[1] == 0.0 and n_trial[2] == 0.0 and H0 == 0.0 and M0 == 0.0)
    flowing = V0 > 0.0 and state.overstress > 0.0

    if flowing and not fixed and p[P_DIRECTION] == 1.0:
        n_last = np.array(overstress(V0, H0, M0, inc.vm, inc.width, inc.rho_c, sliding, p)[1:])
        Q, F, ok = frozen_direction_return(n_last, F_trial, inc, sliding)
        if ok:
            return Q, F, n_last, True

    if fixed or frozen or not flowing:
        Q, F, ok = frozen_direction_return(n_trial, F_trial, inc, sliding)
        if fixed:
            return Q, F, n_trial, ok
        if frozen and ok:
            state.frozen_updates += 1
            return Q, F, n_trial, True
        if not ok:
            Q, F = inc.trial, min(F_trial, 1.0)
    else:
        Q, F, n, ok = newton_return(inc.start + state.predictor[:3],
                                    max(state.overstress + state.predictor[3], 0.0), inc)
        if ok:
            state.predictor = np.append(Q - inc.start, F - state.overstress)
            return Q, F, n, True
        Q, F = inc.start, state.overstress  # the predictor led astray
    Q, F, n, ok = newton_return(Q, F, inc)
    state.predictor = (np.append(Q - inc.start, F - state.overstress) if ok else np.zeros(4))
    return Q, F, n, ok


# ---- §4 steps 3-6: one increment, and the fall-backs --------------------------------------

@dataclass
class SoilState:
    """The macroelement's state between increments.

    spring_force Q_s and force Q = (V, H, M) [N, N, N m]; hardening lambda [m]; the
    plastic slip s^vp [m] and rotation theta^vp [rad] (ploughing hardening); overstress F
    and normalised forces (xi, h, m) of the last update; whether it slid; the work ledger
    [J] (viscoplastic, radiation, Mohr-Coulomb/toppling slip, net elastic); the counts of
    frozen-direction and sliding updates; the last Newton solution's change of (V, H, M, F)
    (the predictor of the next)."""

    spring_force: np.ndarray = field(default_factory=lambda: np.zeros(3))
    force: np.ndarray = field(default_factory=lambda: np.zeros(3))
    hardening: float = 0.0
    plastic_slip: float = 0.0
    plastic_rotation: float = 0.0
    overstress: float = 0.0
    normalised: np.ndarray = field(default_factory=lambda: np.zeros(3))
    sliding: bool = False
    work_viscoplastic: float = 0.0
    work_radiation: float = 0.0
    work_slip: float = 0.0
    elastic_energy: float = 0.0
    frozen_updates: int = 0
    sliding_updates: int = 0
    predictor: np.ndarray = field(default_factory=lambda: np.zeros(4))

    def copy(self) -> "SoilState":
        return replace(self, **{k: getattr(self, k).copy() for k in
                                ("spring_force", "force", "normalised", "predictor")})


def hardened_capacity(state, a, u_v, width, r0, p):
    """(V_M, rho_c) of the increment (spec §2.7). Exponential: rho_c = 1 - exp(-R0 lambda /
    V_M), not below rho_c_min, with R0 = K_N of loading, V_M at D = u_v. Ploughing:
    rho_c = 1 and V_M at D = u_v + alpha_vt abs(s^vp) + alpha_vr B abs(theta^vp)."""
    if p[P_HARDEN] == 0.0:
        vm = capacity(a, u_v, p)
        return vm, max(-math.expm1(-r0 * state.hardening / vm), p[P_RHOC_MIN])
    depth = (u_v + p[P_ALPHA_VT] * abs(state.plastic_slip)
             + p[P_ALPHA_VR] * width * abs(state.plastic_rotation))
    return capacity(a, depth, p), 1.0


def update_once(state, dq, dt, springs, dashpots, r0, u_v, a, width, radius, frozen,
                may_slide, p):
    """One constitutive increment dq = (du_v, ds, dtheta) over dt (spec §4 steps 3-6),
    in place. Returns (status, separated).

    3. Trial Q_tr = Q_s + K_eff dq, K_eff = K + C/dt (dashpot in series; K in parallel).
       V_tr <= 0: the block leaves the soil (spec §2.12), the forces vanish, and it has
       separated if it was rising (du_v < 0).
    4. Plastic update (:func:`perzyna_return`) if the trial overstresses the soil. The
       block slides (spec §2.9) when the option slide_test = "trial" finds abs(H_tr) >= mu V_tr,
       or, as a last resort (``may_slide``), when no admissible state is found: then
       H = sign(H_tr) mu V_tr, the penetration mechanism alone flows (option sliding =
       "tangential"; none for "strict") and H's excess goes into Mohr-Coulomb slip.
    5. Plastic increment dq^_vp = g(F) dt n, then the toppling cap abs(M) <= psi B V (the
       excess rotation into slip), elastic increment dq_e = dq - dq_vp - dq_s.
    6. Springs Q_s += K dq_e, force Q = Q_s + C r/dt (r = dq_e in series, dq in parallel),
       the ledger by trapezoids, and the hardening lambda += du_vp + alpha_vt abs(ds_vp)
       + alpha_vr B abs(dtheta_vp) (not below 0)."""
    dq = np.asarray(dq, float)
    K, C = np.asarray(springs), np.asarray(dashpots)
    parallel = p[P_DASHPOT] == 1.0
    K_eff = K if parallel else K + C / dt
    trial_force = state.spring_force + K_eff * dq
    V_tr, H_tr, M_tr = trial_force
    if V_tr <= 0.0:
        state.spring_force[:] = state.force[:] = state.normalised[:] = 0.0
        state.overstress = 0.0
        state.predictor[:] = 0.0
        return OK, dq[0] < 0.0
    vm, rho_c = hardened_capacity(state, a, u_v, width, r0, p)
    inc = Increment(trial_force, state.spring_force.copy() if parallel else state.force.copy(),
                    dt * K_eff / np.array([1.0, 1.0, width * width]), vm, width, rho_c, radius,
                    p)

    sliding = p[P_SLIDE_TEST] == 1.0 and abs(H_tr) >= p[P_MU] * V_tr
    F_tr, *n_tr = overstress(*trial_force, vm, width, rho_c, sliding, p)
    Q, F, n = trial_force, 0.0, AXIS
    if F_tr > 0.0 and not sliding:
        Q, F, n, ok = perzyna_return((F_tr, np.array(n_tr)), inc, state, False, frozen)
        if not ok:
            if not may_slide:
                return NEWTON_FAILED, False
            sliding = True
            state.sliding_updates += 1
    if sliding:
        F_tr, *n_tr = overstress(*trial_force, vm, width, rho_c, True, p)
        Q = np.array([V_tr, math.copysign(p[P_MU] * V_tr, H_tr), M_tr])
        F, n = 0.0, AXIS
        if F_tr > 0.0 and p[P_SLIDING] == 0.0:
            Q, F, n, ok = perzyna_return((F_tr, np.array(n_tr)), inc, state, True, frozen)
            if not ok:
                return NEWTON_FAILED, False

    # 5. plastic, slip and elastic increments
    dq_vp = np.zeros(3)
    if F > 0.0:
        dq_vp = plastic_speed(F, width, radius, p) * dt * np.asarray(n) / np.array([1.0, 1.0,
                                                                                     width])
        if sliding:
            dq_vp[1] = 0.0
    dq_slip = np.zeros(3)
    if sliding and K_eff[1] > 0.0:
        dq_slip[1] = (H_tr - Q[1]) / K_eff[1]
    topple_cap = p[P_PSI] * width * Q[0]
    if abs(Q[2]) > topple_cap and K_eff[2] > 0.0:
        dq_slip[2] = (Q[2] - math.copysign(topple_cap, Q[2])) / K_eff[2]
    dq_e = dq - dq_vp - dq_slip

    # 6. springs, dashpots, ledger, hardening
    spring_old, force_old = state.spring_force.copy(), state.force.copy()
    state.spring_force = spring_old + K * dq_e
    dashpot_stroke = dq if parallel else dq_e
    state.force = state.spring_force + C * dashpot_stroke / dt
    state.work_radiation += 0.5 * np.dot((force_old - spring_old)
                                         + (state.force - state.spring_force), dashpot_stroke)
    state.elastic_energy += 0.5 * np.dot(spring_old + state.spring_force, dq_e)
    slider_force = 0.5 * ((spring_old + state.spring_force) if parallel
                          else (force_old + state.force))
    state.work_viscoplastic += np.dot(slider_force, dq_vp)
    state.work_slip += np.dot(slider_force, dq_slip)
    V, H, M = state.force
    state.normalised = np.array([V / vm, H / (p[P_MU] * vm), M / (p[P_PSI] * width * vm)])
    state.overstress = F
    if F <= 0.0:
        state.predictor[:] = 0.0
    state.sliding = sliding
    state.hardening = max(state.hardening + dq_vp[0] + p[P_ALPHA_VT] * abs(dq_vp[1])
                          + p[P_ALPHA_VR] * width * abs(dq_vp[2]), 0.0)
    state.plastic_slip += dq_vp[1]
    state.plastic_rotation += dq_vp[2]
    if not np.isfinite(state.force).all():
        return NON_FINITE, False
    return OK, False


def constitutive_update(state, dq, dt, u_v, u_v_new, r_k, radius, stiff, p):
    """The soil's answer to the step's increment dq = (du_v, ds, dtheta) (spec §4 steps 3-6)
    with the stiffness ``stiff`` = (K_N, K_T, K_R, C_N, C_T, C_R) of the start of the step
    (K_N and C_N times ``unloading_stiffness`` while du_v < 0; the hardening slope R0 is
    the loading K_N). Fall-backs, each from the state of the start of the step: the
    increment whole, then in 4, 16 and 64 equal sub-increments (the footprint at each one's
    end; no predictor), then 64 with frozen directions, then 64 where sliding is the last
    resort. Returns (status, separated, new state)."""
    springs, dashpots = np.array(stiff[:3]), np.array(stiff[3:])
    r0 = springs[0]
    if dq[0] < 0.0:
        springs[0] *= p[P_UNLOAD]
        dashpots[0] *= p[P_UNLOAD]
    dq = np.asarray(dq, float)
    attempts = [(n, False, False) for n in SUBSTEPS] + [(SUBSTEPS[-1], True, False),
                                                       (SUBSTEPS[-1], True, True)]
    status = OK
    for n, frozen, may_slide in attempts:
        trying = state.copy()
        if n > 1:
            trying.predictor[:] = 0.0
        separated = False
        for i in range(1, n + 1):
            u = u_v + (u_v_new - u_v) * i / n
            a = footprint(u, r_k, p)
            status, separated = update_once(trying, dq / n, dt / n, springs, dashpots, r0, u,
                                            a, max(2.0 * a, p[P_BMIN]), radius, frozen,
                                            may_slide, p)
            if status != OK or separated:
                break
        if status == OK:
            return OK, separated, trying
    return status, False, trying
