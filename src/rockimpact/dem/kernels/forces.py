"""The contact-force kernels, written once and compiled per contact law.

These are templates: each calls the law through the global names ``law_force`` and
``law_energy``, which :func:`rockimpact.dem.kernels.for_law` binds to one law class's
Numba functions (:class:`~rockimpact.roles.ContactLaw`) before compiling, so the law is
inlined into every kernel. Their NumPy twins are in :mod:`rockimpact.dem.reference.forces`.

Race-free by construction: parallel loops write only to the rows they own (pair forces per
pair, then a gather per grain through a transposed index). Notation: docs/notation.rst.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from ...flags import FIXED, NO_ROTATION
from .facets import _hand_over, facet_contacts

# bound per law class by for_law(): the law's pair force and elastic energy (Numba)
law_force = None
law_energy = None


def pair_forces(pos, vel, omega, radius, mass, offsets, partners, shear, pf, active, force,
                torque, P, dt, rotate, use_r, use_m, vel_p, predicted, near):
    """Forces of every listed pair at this step; updates ``shear``, ``pf`` and ``active``.

    For a pair in contact, ``active[p]`` = 1 and ``pf[p]`` = (force on the row grain [N],
    torque on the partner [N m]; ``pf`` has only the force's 3 columns where no grain
    rotates, ``rotate`` False); a pair apart has ``active[p]`` = 0, ``pf[p]`` = 0 and no
    spring (reset once, when it separates; so a pair that carries a spring must come in
    with ``active`` = 1, as :mod:`rockimpact.dem.neighbours` ensures at a rebuild). The
    dashpots read the approach speeds of the velocities ``vel_p`` predicted at the end of
    the step if ``predicted`` (else 0 is passed; :mod:`rockimpact.dem.laws.slider`). With
    ``near`` (the law's :meth:`~rockimpact.roles.ContactLaw.damps_near_touch`), a pair
    apart by less than ``|u_n| dt/2`` gets the dashpot's force, ``active[p]`` = 2 and no
    spring. The row grain's share is summed here into ``force``/``torque`` (overwritten);
    :func:`gather_kick` adds the partners' share. ``use_r`` and ``use_m`` say whether the
    law reads the effective radius and mass (otherwise 0 is passed: they cost a division).
    Returns (friction, damping) energy of the step [J].
    """
    n = pos.shape[0]
    h = 0.5 * dt
    e_fric = 0.0
    e_damp = 0.0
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
            touching = d2 < rs * rs
            if not (touching or near):
                if active[p]:
                    # only on separation: a pair that stays apart is not written
                    active[p] = 0
                    for k in range(pf.shape[1]):
                        pf[p, k] = 0.0
                    shear[p, 0] = 0.0
                    shear[p, 1] = 0.0
                    shear[p, 2] = 0.0
                continue
            d = math.sqrt(d2)
            inv_d = 1.0 / d
            nx, ny, nz = dx * inv_d, dy * inv_d, dz * inv_d
            delta = rs - d
            un = 0.0
            if predicted:
                un = ((vel_p[i, 0] - vel_p[j, 0]) * nx + (vel_p[i, 1] - vel_p[j, 1]) * ny
                      + (vel_p[i, 2] - vel_p[j, 2]) * nz)
            if not touching:
                if delta + abs(un) * h <= 0.0:
                    if active[p]:
                        active[p] = 0
                        for k in range(pf.shape[1]):
                            pf[p, k] = 0.0
                        shear[p, 0] = 0.0
                        shear[p, 1] = 0.0
                        shear[p, 2] = 0.0
                    continue
                # about to touch or just apart: the dashpot's impulse alone, no spring
                shear[p, 0] = 0.0
                shear[p, 1] = 0.0
                shear[p, 2] = 0.0
            active[p] = 1 if touching else 2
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
            fx, fy, fz, sx, sy, sz, ef, ed = law_force(
                delta, nx, ny, nz, vx, vy, vz, un, shear[p, 0], shear[p, 1], shear[p, 2],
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
            if rotate and touching:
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
            elif not touching:  # a dashpot along the normal: no torque
                for k in range(3, pf.shape[1]):
                    pf[p, k] = 0.0
            e_fric += ef
            e_damp += ed
        force[i, 0] = fix
        force[i, 1] = fiy
        force[i, 2] = fiz
        torque[i, 0] = tix
        torque[i, 1] = tiy
        torque[i, 2] = tiz
    return e_fric, e_damp


def gather_kick(vel, omega, pos, radius, mass, inv_mass, inv_inertia, flags, force, torque,
                t_offsets, t_pairs, pf, plane_point, plane_normal, plane_shear, plane_near,
                P_rigid, ext_force, ext_torque, has_ext, gravity, dt, rotate, vel_p, predicted,
                near):
    """Resultant on every grain, then the second half-kick v += dt/2 F/m.

    ``force``/``torque`` hold the row share of the pairs (:func:`pair_forces`); this adds the
    partners' share through the transposed index, the planes, the external loads
    (``ext_force``/``ext_torque``, consumed and zeroed) and gravity. A plane is looked at
    only for the grains that ``plane_near`` marks (:attr:`ContactState.plane_near
    <rockimpact.state.ContactState.plane_near>`): the others hold no spring with it and
    cannot reach it before the next rebuild.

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
            if not plane_near[i, w]:
                continue
            nwx, nwy, nwz = plane_normal[w, 0], plane_normal[w, 1], plane_normal[w, 2]
            dist = ((pos[i, 0] - plane_point[w, 0]) * nwx + (pos[i, 1] - plane_point[w, 1]) * nwy
                    + (pos[i, 2] - plane_point[w, 2]) * nwz)
            delta = ri - dist
            touching = delta > 0.0
            if not touching and not near:
                # apart, the usual case: the spring is reset without writing over a zero
                if (plane_shear[i, w, 0] != 0.0 or plane_shear[i, w, 1] != 0.0
                        or plane_shear[i, w, 2] != 0.0):
                    plane_shear[i, w, 0] = 0.0
                    plane_shear[i, w, 1] = 0.0
                    plane_shear[i, w, 2] = 0.0
                continue
            # normal from the grain to the wall
            nx, ny, nz = -nwx, -nwy, -nwz
            vx, vy, vz = vel[i, 0], vel[i, 1], vel[i, 2]
            un = 0.0
            if predicted:
                un = vel_p[i, 0] * nx + vel_p[i, 1] * ny + vel_p[i, 2] * nz
            if not touching:
                plane_shear[i, w, 0] = 0.0
                plane_shear[i, w, 1] = 0.0
                plane_shear[i, w, 2] = 0.0
                # unless about to touch or just apart: then the dashpot's impulse alone
                if not delta + abs(un) * h > 0.0:
                    continue
            a = ri - 0.5 * delta
            if rotate and touching:
                vx += a * (omega[i, 1] * nz - omega[i, 2] * ny)
                vy += a * (omega[i, 2] * nx - omega[i, 0] * nz)
                vz += a * (omega[i, 0] * ny - omega[i, 1] * nx)
            cfx, cfy, cfz, sx, sy, sz, ef, ed = law_force(
                delta, nx, ny, nz, vx, vy, vz, un, plane_shear[i, w, 0], plane_shear[i, w, 1],
                plane_shear[i, w, 2], ri, mass[i], P_rigid, dt)
            plane_shear[i, w, 0] = sx
            plane_shear[i, w, 1] = sy
            plane_shear[i, w, 2] = sz
            fx += cfx
            fy += cfy
            fz += cfz
            if rotate and touching:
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


def block_forces(pos, vel, omega, radius, mass, grains, shear, bpos, bvel, bomega, b_radius,
                 b_mass, P, dt, ext_force, ext_torque, rotate, out, vel_p, bvel_p, predicted,
                 near):
    """Contacts of the block (a sphere) with its candidate ``grains``.

    Adds each grain's force and torque to ``ext_force``/``ext_torque`` (a grain appears
    once, so the writes are race-free); writes the block's resultant force and torque into
    ``out[0:3]``, ``out[3:6]``. The dashpots read the grains' and the block's predicted
    velocities ``vel_p``, ``bvel_p`` if ``predicted``; with ``near``, a grain apart by less
    than ``|u_n| dt/2`` gets the dashpot's force (:func:`pair_forces`). Returns (friction,
    damping) energy of the step [J].
    """
    h = 0.5 * dt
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
            if not near:
                continue
        d = math.sqrt(d2)
        nx, ny, nz = dx / d, dy / d, dz / d
        delta = rs - d
        un = 0.0
        if predicted:
            un = ((vel_p[i, 0] - bvel_p[0]) * nx + (vel_p[i, 1] - bvel_p[1]) * ny
                  + (vel_p[i, 2] - bvel_p[2]) * nz)
        touching = delta > 0.0
        # apart: only if about to touch or just apart, for the dashpot's impulse alone
        if not touching and delta + abs(un) * h <= 0.0:
            continue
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
        fx, fy, fz, sx, sy, sz, ef, ed = law_force(
            delta, nx, ny, nz, vx, vy, vz, un, shear[c, 0], shear[c, 1], shear[c, 2],
            r_eff, m_eff, P, dt)
        shear[c, 0] = sx
        shear[c, 1] = sy
        shear[c, 2] = sz
        ext_force[i, 0] += fx
        ext_force[i, 1] += fy
        ext_force[i, 2] += fz
        fbx -= fx
        fby -= fy
        fbz -= fz
        if touching:  # (a dashpot alone acts along the normal: no torque)
            cx = ny * fz - nz * fy
            cy = nz * fx - nx * fz
            cz = nx * fy - ny * fx
            ext_torque[i, 0] += ai * cx
            ext_torque[i, 1] += ai * cy
            ext_torque[i, 2] += ai * cz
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


def facet_forces(pos, vel, omega, radius, mass, cand_grain, cand_facet, shear, vertices,
                 vertex_velocity, triangles, P, dt, ext_force, ext_torque, vertex_force,
                 rotate, vel_p, predicted):
    """Contacts of grains with triangle facets whose vertices move.

    A contact's wall velocity is the barycentric interpolation of the vertex velocities;
    its reaction goes to the vertices with the same weights (the transpose), so the power
    the grains receive equals the power the vertices deliver. A shared edge or vertex is
    one contact, and a grain sliding across an edge keeps its spring. The dashpot reads the
    grains' predicted velocities ``vel_p`` (if ``predicted``) against the wall's (it damps
    from the first overlap: no contacts about to touch here). The contacts' forces in
    parallel (each writes its own row), then summed onto grains and vertices in candidate
    order, serially (several contacts load one grain or vertex). Returns (friction,
    damping) energy of the step [J] and the wall's power on the grains [W].
    """
    n_c = cand_grain.shape[0]
    bary, q, touch = facet_contacts(pos, radius, cand_grain, cand_facet, vertices, triangles)
    _hand_over(cand_grain, cand_facet, triangles, touch, shear)
    # per contact: force (3), n x force (3), lever a, wall velocity (3), friction, damping
    # (the torque a (n x F) is multiplied in the sum, as the serial loop did, so that the
    # compiler fuses it alike)
    out = np.zeros((n_c, 12))
    for c in prange(n_c):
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
        un = 0.0
        if predicted:
            un = (vel_p[i, 0] - wvx) * nx + (vel_p[i, 1] - wvy) * ny + (vel_p[i, 2] - wvz) * nz
        ai = ri - 0.5 * delta
        if rotate:
            vx += ai * (omega[i, 1] * nz - omega[i, 2] * ny)
            vy += ai * (omega[i, 2] * nx - omega[i, 0] * nz)
            vz += ai * (omega[i, 0] * ny - omega[i, 1] * nx)
        fx, fy, fz, sx, sy, sz, ef, ed = law_force(
            delta, nx, ny, nz, vx, vy, vz, un, shear[c, 0], shear[c, 1], shear[c, 2],
            ri, mass[i], P, dt)
        shear[c, 0] = sx
        shear[c, 1] = sy
        shear[c, 2] = sz
        out[c, 0], out[c, 1], out[c, 2] = fx, fy, fz
        out[c, 3] = ny * fz - nz * fy
        out[c, 4] = nz * fx - nx * fz
        out[c, 5] = nx * fy - ny * fx
        out[c, 6] = ai
        out[c, 7], out[c, 8], out[c, 9] = wvx, wvy, wvz
        out[c, 10], out[c, 11] = ef, ed
    e_fric = 0.0
    e_damp = 0.0
    power = 0.0
    for c in range(n_c):
        if not touch[c]:
            continue
        i = cand_grain[c]
        t = cand_facet[c]
        a, b, cc = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        ai = out[c, 6]
        for k in range(3):
            fk = out[c, k]
            ext_force[i, k] += fk
            ext_torque[i, k] += ai * out[c, 3 + k]
            vertex_force[a, k] -= bary[c, 0] * fk
            vertex_force[b, k] -= bary[c, 1] * fk
            vertex_force[cc, k] -= bary[c, 2] * fk
        power += out[c, 0] * out[c, 7] + out[c, 1] * out[c, 8] + out[c, 2] * out[c, 9]
        e_fric += out[c, 10]
        e_damp += out[c, 11]
    return e_fric, e_damp, power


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
            total += law_energy(delta, shear[p, 0], shear[p, 1], shear[p, 2],
                                    radius[i] * radius[j] / rs, P)
    return total


def facet_elastic_energy(pos, radius, cand_grain, cand_facet, shear, vertices, triangles, P):
    """Elastic energy stored in the contacts of grains with one facet wall [J] (the contacts
    as :func:`facet_forces` finds them)."""
    _, q, touch = facet_contacts(pos, radius, cand_grain, cand_facet, vertices, triangles)
    total = 0.0
    for c in range(cand_grain.shape[0]):
        if touch[c]:
            i = cand_grain[c]
            dx, dy, dz = q[c, 0] - pos[i, 0], q[c, 1] - pos[i, 1], q[c, 2] - pos[i, 2]
            delta = radius[i] - math.sqrt(dx * dx + dy * dy + dz * dz)
            total += law_energy(delta, shear[c, 0], shear[c, 1], shear[c, 2], radius[i], P)
    return total
