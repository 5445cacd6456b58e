"""Numba kernels of the DEM step. Pure functions of arrays and floats.

Each function here has a NumPy twin of the same name and signature in
:mod:`rockimpact.dem.reference`, which is its readable specification; the tests run the
same bodies on both. Race-free by construction: parallel loops write only to the rows
they own (pair forces per pair, then a gather per grain through a transposed index).

One module on purpose: Numba's cache does not see changes in functions inlined from
another file, so the contact law lives here with the kernels that inline it.

The contact law
---------------
A law object reaches the kernels as an (8,) float
vector ``P`` laid out as below (built by :meth:`rockimpact.dem.contact.LinearCoulomb.kernel_parameters`).

Notation (docs/notation.rst): delta overlap [m], n unit normal from the grain to its
partner, v relative velocity of the grain's contact point [m/s], s tangential spring
displacement [m], R* effective radius [m], m* effective mass [kg].

Linear (Cundall & Strack 1979)::

    k_n = P_KN                      (constant)   or   4 kappa R*   (kappa = P_KAPPA = Kn/D50)
    k_t = P_KT_RATIO k_n
    c_n = 2 zeta sqrt(k_n m*),  c_t = 2 zeta sqrt(k_t m*)
    f_n = k_n delta + c_n v_n                              (compression > 0)
    s  <- rotate s into the tangent plane, s += v_t dt
    F_t = -k_t s - c_t v_t  while |F_t| <= mu max(f_n, 0)   (sticking)
    F_t = -k_t s, |F_t| = mu max(f_n, 0)               (sliding: the spring follows the cap)

Hertz-Mindlin (Mindlin 1949; Tsuji et al. 1992 damping; EDEM form)::

    S_n = 2 E* sqrt(R* delta),  S_t = 8 G* sqrt(R* delta)
    f_n = 4/3 E* sqrt(R*) delta^1.5 + c_n v_n,  c_n = 2 sqrt(5/6) beta sqrt(S_n m*)
    F_t = -S_t s - c_t v_t,  c_t = 2 sqrt(5/6) beta sqrt(S_t m*),  |F_t| <= mu max(f_n, 0)

The dashpot is not clipped: it may pull briefly as a contact ends (as in LAMMPS
gran/hooke), which is what the analytic restitution e(zeta) assumes.

The force returned acts on the grain (the partner receives its opposite). Friction
dissipation of a slipping step is the work of the mean spring force on the tangential
displacement less the spring's energy gain, k_t/2 (s_0 + s_1).v_t dt - k_t/2 (s_1.s_1 -
s_0.s_0), which is zero for a sticking step: it is the slider's share of the trapezoidal
work of velocity Verlet, so the ledger closes. Damping dissipation is c v^2 dt per dashpot.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import prange

_opts = dict(cache=True, error_model="numpy", fastmath={"contract", "arcp"})


P_MODEL = 0  #: 0 linear, 1 Hertz-Mindlin
P_KN = 1  #: constant normal stiffness [N/m] (linear)
P_KAPPA = 2  #: Kn/D stiffness scale [Pa] (linear); > 0 selects k_n = 4 kappa R*
P_KT_RATIO = 3  #: k_t / k_n [-] (linear)
P_MU = 4  #: Coulomb friction coefficient [-]
P_DAMP = 5  #: damping ratio zeta [-] (linear) or beta = -ln e / sqrt(pi^2 + ln^2 e) (Hertz)
P_ESTAR = 6  #: effective Young's modulus E* [Pa] (Hertz)
P_GSTAR = 7  #: effective shear modulus G* [Pa] (Hertz)
N_PARAMS = 8

MODEL_LINEAR = 0.0
MODEL_HERTZ = 1.0

HERTZ_DAMP = 2.0 * math.sqrt(5.0 / 6.0)  #: Tsuji damping factor 2 sqrt(5/6)


@numba.njit(inline="always", **_opts)
def contact(delta, nx, ny, nz, vx, vy, vz, sx, sy, sz, r_eff, m_eff, P, dt):
    """One contact: returns (fx, fy, fz, sx, sy, sz, e_friction, e_damping).

    ``delta`` > 0 is assumed (the caller tests it). Energies are this step's [J].
    ``r_eff`` is read only by the scaled and Hertz stiffness (:func:`needs_radius`),
    ``m_eff`` only by the dashpots (:func:`needs_mass`): callers may pass 0 otherwise.
    """
    vn = vx * nx + vy * ny + vz * nz
    tx = vx - vn * nx
    ty = vy - vn * ny
    tz = vz - vn * nz
    damp = P[P_DAMP]
    if P[P_MODEL] == MODEL_LINEAR:
        if P[P_KAPPA] > 0.0:
            kn = 4.0 * P[P_KAPPA] * r_eff
        else:
            kn = P[P_KN]
        kt = P[P_KT_RATIO] * kn
        f_el = kn * delta
        if damp > 0.0:
            cn = 2.0 * damp * math.sqrt(kn * m_eff)
            ct = 2.0 * damp * math.sqrt(kt * m_eff)
        else:
            cn = 0.0
            ct = 0.0
    else:
        a = math.sqrt(r_eff * delta)
        kn = 2.0 * P[P_ESTAR] * a
        kt = 8.0 * P[P_GSTAR] * a
        f_el = (4.0 / 3.0) * P[P_ESTAR] * a * delta
        if damp > 0.0:
            cn = HERTZ_DAMP * damp * math.sqrt(kn * m_eff)
            ct = HERTZ_DAMP * damp * math.sqrt(kt * m_eff)
        else:
            cn = 0.0
            ct = 0.0
    # the dashpot may pull briefly as a contact ends (LAMMPS gran/hooke does the same):
    # that is what the analytic e(zeta) assumes; friction sees only compression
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
    cap = P[P_MU] * fn if fn > 0.0 else 0.0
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
        # work of the mean spring force on the step's displacement, less the spring's gain:
        # the slider's share of the velocity-Verlet (trapezoidal) work, zero when sticking
        e_fric = 0.5 * kt * ((s0x + nsx) * tx + (s0y + nsy) * ty + (s0z + nsz) * tz) * dt \
            - 0.5 * kt * (nsx * nsx + nsy * nsy + nsz * nsz - s0x * s0x - s0y * s0y - s0z * s0z)
        sx = nsx
        sy = nsy
        sz = nsz
    else:
        e_damp += ct * (tx * tx + ty * ty + tz * tz) * dt
    return (-fn * nx + ftx, -fn * ny + fty, -fn * nz + ftz, sx, sy, sz, e_fric, e_damp)


@numba.njit(inline="always", **_opts)
def needs_radius(P):
    """Whether the law reads the effective radius (scaled or Hertz stiffness)."""
    return P[P_MODEL] != MODEL_LINEAR or P[P_KAPPA] > 0.0


@numba.njit(inline="always", **_opts)
def needs_mass(P):
    """Whether the law reads the effective mass (dashpots on)."""
    return P[P_DAMP] > 0.0


@numba.njit(inline="always", **_opts)
def elastic_energy(delta, sx, sy, sz, r_eff, P):
    """Elastic energy stored in one contact [J]: normal plus tangential spring."""
    if delta <= 0.0:
        return 0.0
    s2 = sx * sx + sy * sy + sz * sz
    if P[P_MODEL] == MODEL_LINEAR:
        kn = 4.0 * P[P_KAPPA] * r_eff if P[P_KAPPA] > 0.0 else P[P_KN]
        return 0.5 * kn * delta * delta + 0.5 * P[P_KT_RATIO] * kn * s2
    a = math.sqrt(r_eff * delta)
    return (8.0 / 15.0) * P[P_ESTAR] * a * delta * delta + 4.0 * P[P_GSTAR] * a * s2


FIXED = 1  #: grain flag: prescribed motion (it keeps its velocity; its power is booked)
NO_ROTATION = 2  #: grain flag: rotation inhibited (the source paper's choice)



@numba.njit(parallel=True, **_opts)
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


@numba.njit(**_opts)
def cell_sort(pos, lo, inv_cell, dims):
    """Counting sort of grains by cell (z-major, then y, then x; stable).

    Returns ``order`` (new row k is old row order[k]) and ``cell_start`` (ncell + 1,) for
    the sorted rows.
    """
    n = pos.shape[0]
    nx, ny, nz = dims[0], dims[1], dims[2]
    cell = np.empty(n, dtype=np.int64)
    counts = np.zeros(nx * ny * nz + 1, dtype=np.int64)
    for i in range(n):
        ix = min(max(int((pos[i, 0] - lo[0]) * inv_cell), 0), nx - 1)
        iy = min(max(int((pos[i, 1] - lo[1]) * inv_cell), 0), ny - 1)
        iz = min(max(int((pos[i, 2] - lo[2]) * inv_cell), 0), nz - 1)
        c = (iz * ny + iy) * nx + ix
        cell[i] = c
        counts[c + 1] += 1
    for c in range(nx * ny * nz):
        counts[c + 1] += counts[c]
    cell_start = counts.copy()
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        c = cell[i]
        order[counts[c]] = i
        counts[c] += 1
    return order, cell_start


@numba.njit(inline="always", **_opts)
def _cell_coords(x, lo, inv_cell, n):
    return min(max(int((x - lo) * inv_cell), 0), n - 1)


@numba.njit(parallel=True, **_opts)
def _pair_pass(pos, radius, cell_start, lo, inv_cell, dims, skin, offsets, partners, fill):
    n = pos.shape[0]
    nx, ny, nz = dims[0], dims[1], dims[2]
    for i in prange(n):
        ix = _cell_coords(pos[i, 0], lo[0], inv_cell, nx)
        iy = _cell_coords(pos[i, 1], lo[1], inv_cell, ny)
        iz = _cell_coords(pos[i, 2], lo[2], inv_cell, nz)
        count = 0
        slot = offsets[i] if fill else 0
        for cz in range(max(iz - 1, 0), min(iz + 2, nz)):
            for cy in range(max(iy - 1, 0), min(iy + 2, ny)):
                for cx in range(max(ix - 1, 0), min(ix + 2, nx)):
                    c = (cz * ny + cy) * nx + cx
                    for j in range(max(cell_start[c], i + 1), cell_start[c + 1]):
                        cut = radius[i] + radius[j] + skin
                        dx = pos[j, 0] - pos[i, 0]
                        dy = pos[j, 1] - pos[i, 1]
                        dz = pos[j, 2] - pos[i, 2]
                        if dx * dx + dy * dy + dz * dz < cut * cut:
                            if fill:
                                partners[slot] = j
                                slot += 1
                            count += 1
        if not fill:
            offsets[i + 1] = count


@numba.njit(**_opts)
def _sort_rows(offsets, partners):
    for i in range(offsets.shape[0] - 1):
        partners[offsets[i]:offsets[i + 1]].sort()


def build_pairs(pos, radius, cell_start, lo, inv_cell, dims, skin):
    """Half Verlet list of the cell-sorted grains: pairs (i, j > i) closer than
    r_i + r_j + skin. Returns CSR ``offsets`` (n + 1,) and ``partners`` (M,), each row sorted."""
    n = pos.shape[0]
    offsets = np.zeros(n + 1, dtype=np.int64)
    dummy = np.empty(0, dtype=np.int64)
    _pair_pass(pos, radius, cell_start, lo, inv_cell, dims, skin, offsets, dummy, False)
    np.cumsum(offsets, out=offsets)
    partners = np.empty(offsets[-1], dtype=np.int64)
    _pair_pass(pos, radius, cell_start, lo, inv_cell, dims, skin, offsets, partners, True)
    _sort_rows(offsets, partners)
    return offsets, partners


@numba.njit(**_opts)
def group_by_key(keys, n_keys):
    """Counting sort of positions by key: the positions q with keys[q] == k are
    ``order[offsets[k]:offsets[k + 1]]``, ascending (CSR of a transposed index)."""
    offsets = np.zeros(n_keys + 1, dtype=np.int64)
    for q in range(keys.shape[0]):
        offsets[keys[q] + 1] += 1
    for k in range(n_keys):
        offsets[k + 1] += offsets[k]
    fill = offsets[:-1].copy()
    order = np.empty(keys.shape[0], dtype=np.int64)
    for q in range(keys.shape[0]):
        k = keys[q]
        order[fill[k]] = q
        fill[k] += 1
    return offsets, order


def transpose_pairs(offsets, partners):
    """Transposed index: for each grain j, the pairs p whose partner is j, ascending."""
    return group_by_key(partners, offsets.shape[0] - 1)


@numba.njit(parallel=True, **_opts)
def pair_forces(pos, vel, omega, radius, mass, offsets, partners, shear, pf, active, force,
                torque, P, dt, rotate):
    """Forces of every listed pair at this step; updates ``shear``, ``pf`` and ``active``.

    For a pair in contact, ``active[p]`` = 1 and ``pf[p]`` = (force on the row grain [N],
    torque on the partner [N m]); a pair apart has ``active[p]`` = 0, ``pf[p]`` = 0 and no
    spring (reset once, when it separates; so a pair that carries a spring must come in
    with ``active`` = 1, as :mod:`rockimpact.dem.neighbours` ensures at a rebuild). The
    row grain's share is summed here into ``force``/``torque`` (overwritten);
    :func:`gather_kick` adds the partners' share.
    Returns (friction, damping) energy of the step [J].
    """
    n = pos.shape[0]
    e_fric = 0.0
    e_damp = 0.0
    use_r = needs_radius(P)
    use_m = needs_mass(P)
    for i in prange(n):
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        ri = radius[i]
        fix = 0.0
        fiy = 0.0
        fiz = 0.0
        tix = 0.0
        tiy = 0.0
        tiz = 0.0
        for p in range(offsets[i], offsets[i + 1]):
            j = partners[p]
            dx = pos[j, 0] - xi
            dy = pos[j, 1] - yi
            dz = pos[j, 2] - zi
            rs = ri + radius[j]
            d2 = dx * dx + dy * dy + dz * dz
            if d2 >= rs * rs:
                if active[p]:
                    # only on separation: a pair that stays apart is not written
                    active[p] = 0
                    for k in range(6):
                        pf[p, k] = 0.0
                    shear[p, 0] = 0.0
                    shear[p, 1] = 0.0
                    shear[p, 2] = 0.0
                continue
            active[p] = 1
            d = math.sqrt(d2)
            inv_d = 1.0 / d
            nx, ny, nz = dx * inv_d, dy * inv_d, dz * inv_d
            delta = rs - d
            vx = vel[i, 0] - vel[j, 0]
            vy = vel[i, 1] - vel[j, 1]
            vz = vel[i, 2] - vel[j, 2]
            ai = ri - 0.5 * delta
            aj = radius[j] - 0.5 * delta
            if rotate:
                wx = ai * omega[i, 0] + aj * omega[j, 0]
                wy = ai * omega[i, 1] + aj * omega[j, 1]
                wz = ai * omega[i, 2] + aj * omega[j, 2]
                vx += wy * nz - wz * ny
                vy += wz * nx - wx * nz
                vz += wx * ny - wy * nx
            r_eff = ri * radius[j] / rs if use_r else 0.0
            m_eff = mass[i] * mass[j] / (mass[i] + mass[j]) if use_m else 0.0
            fx, fy, fz, sx, sy, sz, ef, ed = contact(
                delta, nx, ny, nz, vx, vy, vz, shear[p, 0], shear[p, 1], shear[p, 2],
                r_eff, m_eff, P, dt)
            shear[p, 0] = sx
            shear[p, 1] = sy
            shear[p, 2] = sz
            pf[p, 0] = fx
            pf[p, 1] = fy
            pf[p, 2] = fz
            fix += fx
            fiy += fy
            fiz += fz
            if rotate:
                # both grains turn the same way: T_i = a_i n x F, T_j = a_j n x F
                cx = ny * fz - nz * fy
                cy = nz * fx - nx * fz
                cz = nx * fy - ny * fx
                pf[p, 3] = aj * cx
                pf[p, 4] = aj * cy
                pf[p, 5] = aj * cz
                tix += ai * cx
                tiy += ai * cy
                tiz += ai * cz
            e_fric += ef
            e_damp += ed
        force[i, 0] = fix
        force[i, 1] = fiy
        force[i, 2] = fiz
        torque[i, 0] = tix
        torque[i, 1] = tiy
        torque[i, 2] = tiz
    return e_fric, e_damp


@numba.njit(parallel=True, **_opts)
def gather_kick(vel, omega, pos, radius, mass, inv_mass, inv_inertia, flags, force, torque,
                t_offsets, t_pairs, pf, plane_point, plane_normal, plane_shear,
                P_rigid, ext_force, ext_torque, has_ext, gravity, dt, rotate):
    """Resultant on every grain, then the second half-kick v += dt/2 F/m.

    ``force``/``torque`` hold the row share of the pairs (:func:`pair_forces`); this adds the
    partners' share through the transposed index, the planes, the external loads
    (``ext_force``/``ext_torque``, consumed and zeroed) and gravity.

    Returns (friction, damping) energy of the plane contacts of this step [J] and a
    checksum (sum of v.v and w.w after the kick), not finite as soon as any grain is not.
    """
    n = pos.shape[0]
    n_planes = plane_point.shape[0]
    h = 0.5 * dt
    e_fric = 0.0
    e_damp = 0.0
    check = 0.0
    for i in prange(n):
        ri = radius[i]
        fx = force[i, 0] + mass[i] * gravity[0]
        fy = force[i, 1] + mass[i] * gravity[1]
        fz = force[i, 2] + mass[i] * gravity[2]
        tx = torque[i, 0]
        ty = torque[i, 1]
        tz = torque[i, 2]
        for q in range(t_offsets[i], t_offsets[i + 1]):
            p = t_pairs[q]
            fx -= pf[p, 0]
            fy -= pf[p, 1]
            fz -= pf[p, 2]
            if rotate:
                tx += pf[p, 3]
                ty += pf[p, 4]
                tz += pf[p, 5]
        for w in range(n_planes):
            nwx, nwy, nwz = plane_normal[w, 0], plane_normal[w, 1], plane_normal[w, 2]
            dist = ((pos[i, 0] - plane_point[w, 0]) * nwx + (pos[i, 1] - plane_point[w, 1]) * nwy
                    + (pos[i, 2] - plane_point[w, 2]) * nwz)
            delta = ri - dist
            if delta <= 0.0:
                plane_shear[i, w, 0] = 0.0
                plane_shear[i, w, 1] = 0.0
                plane_shear[i, w, 2] = 0.0
                continue
            # normal from the grain to the wall
            nx, ny, nz = -nwx, -nwy, -nwz
            vx, vy, vz = vel[i, 0], vel[i, 1], vel[i, 2]
            a = ri - 0.5 * delta
            if rotate:
                vx += a * (omega[i, 1] * nz - omega[i, 2] * ny)
                vy += a * (omega[i, 2] * nx - omega[i, 0] * nz)
                vz += a * (omega[i, 0] * ny - omega[i, 1] * nx)
            cfx, cfy, cfz, sx, sy, sz, ef, ed = contact(
                delta, nx, ny, nz, vx, vy, vz, plane_shear[i, w, 0], plane_shear[i, w, 1],
                plane_shear[i, w, 2], ri, mass[i], P_rigid, dt)
            plane_shear[i, w, 0] = sx
            plane_shear[i, w, 1] = sy
            plane_shear[i, w, 2] = sz
            fx += cfx
            fy += cfy
            fz += cfz
            if rotate:
                tx += a * (ny * cfz - nz * cfy)
                ty += a * (nz * cfx - nx * cfz)
                tz += a * (nx * cfy - ny * cfx)
            e_fric += ef
            e_damp += ed
        if has_ext:
            fx += ext_force[i, 0]
            fy += ext_force[i, 1]
            fz += ext_force[i, 2]
            tx += ext_torque[i, 0]
            ty += ext_torque[i, 1]
            tz += ext_torque[i, 2]
            for k in range(3):
                ext_force[i, k] = 0.0
                ext_torque[i, k] = 0.0
        force[i, 0] = fx
        force[i, 1] = fy
        force[i, 2] = fz
        torque[i, 0] = tx
        torque[i, 1] = ty
        torque[i, 2] = tz
        f = flags[i]
        if (f & FIXED) == 0:
            vel[i, 0] += h * fx * inv_mass[i]
            vel[i, 1] += h * fy * inv_mass[i]
            vel[i, 2] += h * fz * inv_mass[i]
            if (f & NO_ROTATION) == 0:
                omega[i, 0] += h * tx * inv_inertia[i]
                omega[i, 1] += h * ty * inv_inertia[i]
                omega[i, 2] += h * tz * inv_inertia[i]
        check += (vel[i, 0] * vel[i, 0] + vel[i, 1] * vel[i, 1] + vel[i, 2] * vel[i, 2]
                  + omega[i, 0] * omega[i, 0] + omega[i, 1] * omega[i, 1] + omega[i, 2] * omega[i, 2])
    return e_fric, e_damp, check


@numba.njit(**_opts)
def fixed_power(fixed, force, torque, mass, vel, omega, gravity):
    """Power delivered to the free grains by grains of prescribed motion (indices ``fixed``),
    -sum_f [(F_f - m_f g) . v_f + T_f . w_f] [W]: their contact force, not their weight."""
    total = 0.0
    for k in range(fixed.size):
        i = fixed[k]
        for a in range(3):
            total -= (force[i, a] - mass[i] * gravity[a]) * vel[i, a] + torque[i, a] * omega[i, a]
    return total


@numba.njit(parallel=True, **_opts)
def block_forces(pos, vel, omega, radius, mass, grains, shear, bpos, bvel, bomega, b_radius,
                 b_mass, P, dt, ext_force, ext_torque, rotate, out):
    """Contacts of the block (a sphere) with its candidate ``grains``.

    Adds each grain's force and torque to ``ext_force``/``ext_torque`` (a grain appears
    once, so the writes are race-free); writes the block's resultant force and torque into
    ``out[0:3]``, ``out[3:6]``. Returns (friction, damping) energy of the step [J].
    """
    fbx = 0.0
    fby = 0.0
    fbz = 0.0
    tbx = 0.0
    tby = 0.0
    tbz = 0.0
    e_fric = 0.0
    e_damp = 0.0
    for c in prange(grains.shape[0]):
        i = grains[c]
        dx = bpos[0] - pos[i, 0]
        dy = bpos[1] - pos[i, 1]
        dz = bpos[2] - pos[i, 2]
        rs = radius[i] + b_radius
        d2 = dx * dx + dy * dy + dz * dz
        if d2 >= rs * rs:
            shear[c, 0] = 0.0
            shear[c, 1] = 0.0
            shear[c, 2] = 0.0
            continue
        d = math.sqrt(d2)
        nx, ny, nz = dx / d, dy / d, dz / d
        delta = rs - d
        ai = radius[i] - 0.5 * delta
        ab = b_radius - 0.5 * delta
        wx = ab * bomega[0]
        wy = ab * bomega[1]
        wz = ab * bomega[2]
        if rotate:
            wx += ai * omega[i, 0]
            wy += ai * omega[i, 1]
            wz += ai * omega[i, 2]
        vx = vel[i, 0] - bvel[0] + wy * nz - wz * ny
        vy = vel[i, 1] - bvel[1] + wz * nx - wx * nz
        vz = vel[i, 2] - bvel[2] + wx * ny - wy * nx
        r_eff = radius[i] * b_radius / rs
        m_eff = mass[i] * b_mass / (mass[i] + b_mass)
        fx, fy, fz, sx, sy, sz, ef, ed = contact(
            delta, nx, ny, nz, vx, vy, vz, shear[c, 0], shear[c, 1], shear[c, 2],
            r_eff, m_eff, P, dt)
        shear[c, 0] = sx
        shear[c, 1] = sy
        shear[c, 2] = sz
        cx = ny * fz - nz * fy
        cy = nz * fx - nx * fz
        cz = nx * fy - ny * fx
        ext_force[i, 0] += fx
        ext_force[i, 1] += fy
        ext_force[i, 2] += fz
        ext_torque[i, 0] += ai * cx
        ext_torque[i, 1] += ai * cy
        ext_torque[i, 2] += ai * cz
        fbx -= fx
        fby -= fy
        fbz -= fz
        tbx += ab * cx
        tby += ab * cy
        tbz += ab * cz
        e_fric += ef
        e_damp += ed
    out[0] = fbx
    out[1] = fby
    out[2] = fbz
    out[3] = tbx
    out[4] = tby
    out[5] = tbz
    return e_fric, e_damp


# facets whose unit normals are within 20 degrees are one surface for a grain: a wall that
# follows a far field bends by far less, the corners of a box are 90 degrees
COPLANAR = math.cos(math.radians(20.0))


@numba.njit(inline="always", **_opts)
def closest_on_triangle(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """Closest point of triangle abc to p (Ericson 2005, Real-Time Collision Detection,
    5.1.5). Returns the barycentric weights (u, v, w) of a, b, c."""
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        return 1.0, 0.0, 0.0
    bpx, bpy, bpz = px - bx, py - by, pz - bz
    d3 = abx * bpx + aby * bpy + abz * bpz
    d4 = acx * bpx + acy * bpy + acz * bpz
    if d3 >= 0.0 and d4 <= d3:
        return 0.0, 1.0, 0.0
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        t = d1 / (d1 - d3)
        return 1.0 - t, t, 0.0
    cpx, cpy, cpz = px - cx, py - cy, pz - cz
    d5 = abx * cpx + aby * cpy + abz * cpz
    d6 = acx * cpx + acy * cpy + acz * cpz
    if d6 >= 0.0 and d5 <= d6:
        return 0.0, 0.0, 1.0
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        t = d2 / (d2 - d6)
        return 1.0 - t, 0.0, t
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        t = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return 0.0, 1.0 - t, t
    denom = 1.0 / (va + vb + vc)
    v = vb * denom
    w = vc * denom
    return 1.0 - v - w, v, w


@numba.njit(**_opts)
def _facet_geometry(pos, radius, cand_grain, cand_facet, vertices, triangles, bary, q, touch):
    """Closest points of the candidates and which of them are contacts.

    A closest point on a facet's edge or vertex is a contact only if no other facet of the
    grain is closer (else it is the edge of a coplanar neighbour whose face carries the
    contact), and equal closest points count once: a grain on a shared edge or vertex of a
    flat triangulated wall feels one contact, as on a plane. Face contacts on facets
    whose normals are within 20 degrees (``COPLANAR``) are one contact too, the deepest:
    over a shallow concave crease (a wall following a deforming far field) several feet
    fall inside their faces, and counting each would multiply the force there and drop
    it, discontinuously, where a foot leaves its face.
    """
    n_c = cand_grain.shape[0]
    dist = np.empty(n_c)
    for c in range(n_c):
        i = cand_grain[c]
        t = cand_facet[c]
        a, b, cc = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        u, v, w = closest_on_triangle(
            pos[i, 0], pos[i, 1], pos[i, 2], vertices[a, 0], vertices[a, 1], vertices[a, 2],
            vertices[b, 0], vertices[b, 1], vertices[b, 2], vertices[cc, 0], vertices[cc, 1],
            vertices[cc, 2])
        bary[c, 0], bary[c, 1], bary[c, 2] = u, v, w
        d2 = 0.0
        for k in range(3):
            q[c, k] = u * vertices[a, k] + v * vertices[b, k] + w * vertices[cc, k]
            d2 += (q[c, k] - pos[i, k]) ** 2
        dist[c] = math.sqrt(d2)
        touch[c] = 0.0 < dist[c] < radius[i]
    for c in range(n_c):
        if not touch[c] or min(bary[c, 0], bary[c, 1], bary[c, 2]) > 0.0:
            continue
        i = cand_grain[c]
        tol = 1e-9 * radius[i]
        o = _first_of_grain(cand_grain, c)
        while o < n_c and cand_grain[o] == i:
            if o != c and 0.0 < dist[o] < radius[i]:
                # a tie goes to a face contact, then to the first edge contact
                tie = dist[o] <= dist[c] + tol and (
                    min(bary[o, 0], bary[o, 1], bary[o, 2]) > 0.0 or (o < c and touch[o]))
                if dist[o] < dist[c] - tol or tie:
                    touch[c] = False
                    break
            o += 1
    face = np.empty(n_c, dtype=np.bool_)
    for c in range(n_c):
        face[c] = touch[c] and min(bary[c, 0], bary[c, 1], bary[c, 2]) > 0.0
    for c in range(n_c):
        if not face[c]:
            continue
        i = cand_grain[c]
        tol = 1e-9 * radius[i]
        o = _first_of_grain(cand_grain, c)
        while o < n_c and cand_grain[o] == i:
            if (o != c and face[o]
                    and _normals_dot(vertices, triangles, cand_facet[c], cand_facet[o]) > COPLANAR
                    and (dist[o] < dist[c] - tol or (dist[o] <= dist[c] + tol and o < c))):
                touch[c] = False
                break
            o += 1


@numba.njit(inline="always", **_opts)
def _first_of_grain(cand_grain, c):
    """Index of the first candidate of grain ``cand_grain[c]`` (candidates are grouped by
    grain)."""
    o = c
    while o > 0 and cand_grain[o - 1] == cand_grain[c]:
        o -= 1
    return o


@numba.njit(inline="always", **_opts)
def _normal(vertices, triangles, t):
    """Unnormalised normal (b - a) x (c - a) of triangle t."""
    a, b, c = triangles[t, 0], triangles[t, 1], triangles[t, 2]
    ux, uy, uz = (vertices[b, 0] - vertices[a, 0], vertices[b, 1] - vertices[a, 1],
                  vertices[b, 2] - vertices[a, 2])
    vx, vy, vz = (vertices[c, 0] - vertices[a, 0], vertices[c, 1] - vertices[a, 1],
                  vertices[c, 2] - vertices[a, 2])
    return uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx


@numba.njit(inline="always", **_opts)
def _normals_dot(vertices, triangles, t, u):
    """|n_t . n_u| of the unit normals of triangles t and u."""
    ax, ay, az = _normal(vertices, triangles, t)
    bx, by, bz = _normal(vertices, triangles, u)
    return abs(ax * bx + ay * by + az * bz) / math.sqrt(
        (ax * ax + ay * ay + az * az) * (bx * bx + by * by + bz * bz))


@numba.njit(inline="always", **_opts)
def _share_vertex(triangles, t, u):
    for a in range(3):
        for b in range(3):
            if triangles[t, a] == triangles[u, b]:
                return True
    return False


@numba.njit(**_opts)
def _hand_over(cand_grain, cand_facet, triangles, touch, shear):
    """A grain that slides from one facet onto the next keeps its spring: a new contact
    takes the history of a contact of the same grain, on a facet sharing a vertex, that
    has just ended."""
    n_c = cand_grain.shape[0]
    for c in range(n_c):
        if not touch[c] or shear[c, 0] != 0.0 or shear[c, 1] != 0.0 or shear[c, 2] != 0.0:
            continue
        o = _first_of_grain(cand_grain, c)
        while o < n_c and cand_grain[o] == cand_grain[c]:
            if (not touch[o] and (shear[o, 0] != 0.0 or shear[o, 1] != 0.0 or shear[o, 2] != 0.0)
                    and _share_vertex(triangles, cand_facet[c], cand_facet[o])):
                for k in range(3):
                    shear[c, k] = shear[o, k]
                    shear[o, k] = 0.0
                break
            o += 1
    for c in range(n_c):
        if not touch[c]:
            shear[c, 0] = 0.0
            shear[c, 1] = 0.0
            shear[c, 2] = 0.0


@numba.njit(**_opts)
def facet_forces(pos, vel, omega, radius, mass, cand_grain, cand_facet, shear, vertices,
                 vertex_velocity, triangles, P, dt, ext_force, ext_torque, vertex_force,
                 rotate):
    """Contacts of grains with triangle facets whose vertices move.

    A contact's wall velocity is the barycentric interpolation of the vertex velocities;
    its reaction goes to the vertices with the same weights (the transpose), so the power
    the grains receive equals the power the vertices deliver. A shared edge or vertex is
    one contact, and a grain sliding across an edge keeps its spring. Serial: several
    grains load one vertex. Returns (friction, damping) energy of the step [J] and the
    wall's power on the grains [W].
    """
    n_c = cand_grain.shape[0]
    bary = np.empty((n_c, 3))
    q = np.empty((n_c, 3))
    touch = np.zeros(n_c, dtype=np.bool_)
    _facet_geometry(pos, radius, cand_grain, cand_facet, vertices, triangles, bary, q, touch)
    _hand_over(cand_grain, cand_facet, triangles, touch, shear)
    e_fric = 0.0
    e_damp = 0.0
    power = 0.0
    for c in range(n_c):
        if not touch[c]:
            continue
        i = cand_grain[c]
        t = cand_facet[c]
        a, b, cc = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        u, v, w = bary[c, 0], bary[c, 1], bary[c, 2]
        dx, dy, dz = q[c, 0] - pos[i, 0], q[c, 1] - pos[i, 1], q[c, 2] - pos[i, 2]
        d = math.sqrt(dx * dx + dy * dy + dz * dz)
        nx, ny, nz = dx / d, dy / d, dz / d
        ri = radius[i]
        delta = ri - d
        wvx = u * vertex_velocity[a, 0] + v * vertex_velocity[b, 0] + w * vertex_velocity[cc, 0]
        wvy = u * vertex_velocity[a, 1] + v * vertex_velocity[b, 1] + w * vertex_velocity[cc, 1]
        wvz = u * vertex_velocity[a, 2] + v * vertex_velocity[b, 2] + w * vertex_velocity[cc, 2]
        vx, vy, vz = vel[i, 0] - wvx, vel[i, 1] - wvy, vel[i, 2] - wvz
        ai = ri - 0.5 * delta
        if rotate:
            vx += ai * (omega[i, 1] * nz - omega[i, 2] * ny)
            vy += ai * (omega[i, 2] * nx - omega[i, 0] * nz)
            vz += ai * (omega[i, 0] * ny - omega[i, 1] * nx)
        fx, fy, fz, sx, sy, sz, ef, ed = contact(
            delta, nx, ny, nz, vx, vy, vz, shear[c, 0], shear[c, 1], shear[c, 2],
            ri, mass[i], P, dt)
        shear[c, 0] = sx
        shear[c, 1] = sy
        shear[c, 2] = sz
        ext_force[i, 0] += fx
        ext_force[i, 1] += fy
        ext_force[i, 2] += fz
        ext_torque[i, 0] += ai * (ny * fz - nz * fy)
        ext_torque[i, 1] += ai * (nz * fx - nx * fz)
        ext_torque[i, 2] += ai * (nx * fy - ny * fx)
        for k in range(3):
            fk = fx if k == 0 else (fy if k == 1 else fz)
            vertex_force[a, k] -= u * fk
            vertex_force[b, k] -= v * fk
            vertex_force[cc, k] -= w * fk
        power += fx * wvx + fy * wvy + fz * wvz
        e_fric += ef
        e_damp += ed
    return e_fric, e_damp, power


@numba.njit(parallel=True, **_opts)
def pair_elastic_energy(pos, radius, offsets, partners, shear, P):
    """Elastic energy stored in all grain-grain contacts [J]."""
    n = pos.shape[0]
    total = 0.0
    for i in prange(n):
        for p in range(offsets[i], offsets[i + 1]):
            j = partners[p]
            dx = pos[j, 0] - pos[i, 0]
            dy = pos[j, 1] - pos[i, 1]
            dz = pos[j, 2] - pos[i, 2]
            rs = radius[i] + radius[j]
            delta = rs - math.sqrt(dx * dx + dy * dy + dz * dz)
            total += elastic_energy(delta, shear[p, 0], shear[p, 1], shear[p, 2],
                                    radius[i] * radius[j] / rs, P)
    return total


@numba.njit(**_opts)
def _facet_pass(pos, radius, cell_start, lo, inv_cell, dims, vertices, triangles, skin,
                r_max, out_grain, out_facet, fill):
    nx, ny = dims[0], dims[1]
    count = 0
    for t in range(triangles.shape[0]):
        a, b, c = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        reach = r_max + skin
        lo_c = np.empty(3, dtype=np.int64)
        hi_c = np.empty(3, dtype=np.int64)
        for k in range(3):
            vmin = min(vertices[a, k], vertices[b, k], vertices[c, k]) - reach
            vmax = max(vertices[a, k], vertices[b, k], vertices[c, k]) + reach
            lo_c[k] = _cell_coords(vmin, lo[k], inv_cell, dims[k])
            hi_c[k] = _cell_coords(vmax, lo[k], inv_cell, dims[k])
        for cz in range(lo_c[2], hi_c[2] + 1):
            for cy in range(lo_c[1], hi_c[1] + 1):
                for cx in range(lo_c[0], hi_c[0] + 1):
                    cell = (cz * ny + cy) * nx + cx
                    for i in range(cell_start[cell], cell_start[cell + 1]):
                        u, v, w = closest_on_triangle(
                            pos[i, 0], pos[i, 1], pos[i, 2], vertices[a, 0], vertices[a, 1],
                            vertices[a, 2], vertices[b, 0], vertices[b, 1], vertices[b, 2],
                            vertices[c, 0], vertices[c, 1], vertices[c, 2])
                        d2 = 0.0
                        for k in range(3):
                            q = u * vertices[a, k] + v * vertices[b, k] + w * vertices[c, k]
                            d2 += (q - pos[i, k]) ** 2
                        cut = radius[i] + skin
                        if d2 < cut * cut:
                            if fill:
                                out_grain[count] = i
                                out_facet[count] = t
                            count += 1
    return count


def facet_candidates(pos, radius, cell_start, lo, inv_cell, dims, vertices, triangles, skin):
    """Grain-facet pairs closer than r + skin, sorted by grain then facet."""
    r_max = float(radius.max()) if radius.size else 0.0
    empty = np.empty(0, dtype=np.int64)
    count = _facet_pass(pos, radius, cell_start, lo, inv_cell, dims, vertices, triangles,
                        skin, r_max, empty, empty, False)
    grain = np.empty(count, dtype=np.int64)
    facet = np.empty(count, dtype=np.int64)
    _facet_pass(pos, radius, cell_start, lo, inv_cell, dims, vertices, triangles, skin, r_max,
                grain, facet, True)
    order = np.lexsort((facet, grain))
    return grain[order], facet[order]
