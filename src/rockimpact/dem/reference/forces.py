"""NumPy twin of :mod:`rockimpact.dem.kernels.forces`: the contact forces, vectorised over
contacts. Each function takes the law's NumPy twins as the keyword arguments ``law_force``
and ``law_energy`` (:func:`rockimpact.dem.reference.for_law` binds them), so that with them
bound it has the signature of its Numba twin.
"""

from __future__ import annotations

import numpy as np

from ...flags import FIXED, NO_ROTATION
from .facets import facet_geometry, hand_over


def _rows(offsets):
    return np.repeat(np.arange(offsets.shape[0] - 1), np.diff(offsets))


def _approach_speed(v, n):
    """v.n per contact [m/s]."""
    return np.einsum("ij,ij->i", v, n)


def pair_forces(pos, vel, omega, radius, mass, offsets, partners, shear, pf, active, force,
                torque, P, dt, rotate, use_r, use_m, vel_p, predicted, near, *, law_force):
    """Forces of every listed pair (see the Numba twin); ``use_r``/``use_m`` change nothing
    here (the effective radius and mass are always computed)."""
    n = pos.shape[0]
    rows, j = _rows(offsets), partners
    dx = pos[j] - pos[rows]
    d = np.linalg.norm(dx, axis=1)
    rs = radius[rows] + radius[j]
    touching = d < rs
    active[...] = touching
    shear[~touching] = 0.0
    pf[~touching] = 0.0
    force[...] = 0.0
    torque[...] = 0.0
    e_damp_near = 0.0
    if near:
        # apart by less than |v_n| dt/2: the dashpot's impulse alone (no spring, no torque)
        n_all = dx / d[:, None]
        un = _approach_speed(vel_p[rows] - vel_p[j], n_all)
        close = ~touching & (rs - d + np.abs(un) * 0.5 * dt > 0)
        if close.any():
            a, b = rows[close], j[close]
            f, _, _, e_damp_near = law_force(rs[close] - d[close], n_all[close],
                                             np.zeros((a.size, 3)), un[close],
                                             np.zeros((a.size, 3)),
                                             radius[a] * radius[b] / rs[close],
                                             mass[a] * mass[b] / (mass[a] + mass[b]), P, dt)
            active[close] = 2
            pf[close, 0:3] = f
            for k in range(3):
                force[:, k] = np.bincount(a, f[:, k], minlength=n)
    i, j, dx, d, rs = rows[touching], j[touching], dx[touching], d[touching], rs[touching]
    if i.size == 0:
        return 0.0, e_damp_near
    n_hat = dx / d[:, None]
    delta = rs - d
    ai, aj = radius[i] - 0.5 * delta, radius[j] - 0.5 * delta
    v = vel[i] - vel[j]
    if rotate:
        v = v + np.cross(ai[:, None] * omega[i] + aj[:, None] * omega[j], n_hat)
    un = _approach_speed(vel_p[i] - vel_p[j], n_hat) if predicted else np.zeros(i.size)
    f, s, ef, ed = law_force(delta, n_hat, v, un, shear[touching], radius[i] * radius[j] / rs,
                             mass[i] * mass[j] / (mass[i] + mass[j]), P, dt)
    shear[touching] = s
    pf[touching, 0:3] = f
    for k in range(3):
        force[:, k] += np.bincount(i, f[:, k], minlength=n)
    if rotate:
        c = np.cross(n_hat, f)
        pf[touching, 3:6] = aj[:, None] * c
        for k in range(3):
            torque[:, k] = np.bincount(i, ai * c[:, k], minlength=n)
    return ef, ed + e_damp_near


def _plane_contacts(vel, omega, pos, radius, mass, plane_point, plane_normal, plane_shear,
                    P_rigid, dt, rotate, vel_p, predicted, near, law_force):
    force = np.zeros_like(pos)
    torque = np.zeros_like(pos)
    e_fric = e_damp = 0.0
    for w in range(plane_point.shape[0]):
        dist = (pos - plane_point[w]) @ plane_normal[w]
        delta = radius - dist
        touching = delta > 0
        plane_shear[~touching, w] = 0.0
        if near:
            # about to touch or just apart: the dashpot's impulse only
            un = -(vel_p @ plane_normal[w])
            close = ~touching & (delta + np.abs(un) * 0.5 * dt > 0)
            if close.any():
                n = np.broadcast_to(-plane_normal[w], (int(close.sum()), 3))
                zero = np.zeros((n.shape[0], 3))
                f, _, _, ed = law_force(delta[close], n, zero, un[close], zero, radius[close],
                                        mass[close], P_rigid, dt)
                force[close] += f
                e_damp += ed
        if not touching.any():
            continue
        n = np.broadcast_to(-plane_normal[w], (int(touching.sum()), 3))
        a = radius[touching] - 0.5 * delta[touching]
        v = vel[touching].copy()
        if rotate:
            v += a[:, None] * np.cross(omega[touching], n)
        un = -(vel_p[touching] @ plane_normal[w]) if predicted else np.zeros(a.size)
        f, s, ef, ed = law_force(delta[touching], n, v, un, plane_shear[touching, w],
                                 radius[touching], mass[touching], P_rigid, dt)
        plane_shear[touching, w] = s
        force[touching] += f
        if rotate:
            torque[touching] += a[:, None] * np.cross(n, f)
        e_fric += ef
        e_damp += ed
    return force, torque, e_fric, e_damp


def gather_kick(vel, omega, pos, radius, mass, inv_mass, inv_inertia, flags, force, torque,
                t_offsets, t_pairs, pf, plane_point, plane_normal, plane_shear, plane_near,
                P_rigid, ext_force, ext_torque, has_ext, gravity, dt, rotate, vel_p, predicted,
                near, *, law_force):
    """Resultants (pairs' partner share, planes, external loads, gravity) and the second
    half-kick (see the Numba twin). Every grain meets every plane here: ``plane_near``,
    which lets the Numba twin skip the grains far from a plane, is not read, so that the
    two agree only where it marks every grain that may touch a plane or holds a spring."""
    n = pos.shape[0]
    f = force + mass[:, None] * gravity[None, :]
    t = torque.copy()
    j = np.empty(pf.shape[0], dtype=np.int64)  # the partner of every pair
    j[t_pairs] = np.repeat(np.arange(n), np.diff(t_offsets))
    for k in range(3):
        f[:, k] -= np.bincount(j, pf[:, k], minlength=n)
        if rotate:
            t[:, k] += np.bincount(j, pf[:, 3 + k], minlength=n)
    fw, tw, e_fric, e_damp = _plane_contacts(vel, omega, pos, radius, mass, plane_point,
                                             plane_normal, plane_shear, P_rigid, dt, rotate,
                                             vel_p, predicted, near, law_force)
    f += fw
    t += tw
    if has_ext:
        f += ext_force
        t += ext_torque
        ext_force[...] = 0.0
        ext_torque[...] = 0.0
    force[...] = f
    torque[...] = t
    free = (flags & FIXED) == 0
    spin = free & ((flags & NO_ROTATION) == 0)
    vel[free] += 0.5 * dt * f[free] * inv_mass[free, None]
    omega[spin] += 0.5 * dt * t[spin] * inv_inertia[spin, None]
    return e_fric, e_damp, float(np.sum(vel**2) + np.sum(omega**2))


def block_forces(pos, vel, omega, radius, mass, grains, shear, bpos, bvel, bomega, b_radius,
                 b_mass, P, dt, ext_force, ext_torque, rotate, out, vel_p, bvel_p, predicted,
                 near, *, law_force):
    """Contacts of the spherical block with its candidate grains (see the Numba twin)."""
    out[:] = 0.0
    dx = bpos[None, :] - pos[grains]
    d = np.linalg.norm(dx, axis=1)
    rs = radius[grains] + b_radius
    touching = d < rs
    shear[~touching] = 0.0
    e_damp_near = 0.0
    if near:
        # apart by less than |v_n| dt/2: the dashpot's impulse alone (no torque)
        n_all = dx / d[:, None]
        un = _approach_speed(vel_p[grains] - bvel_p[None, :], n_all)
        close = ~touching & (rs - d + np.abs(un) * 0.5 * dt > 0)
        if close.any():
            g = grains[close]
            f, _, _, e_damp_near = law_force(rs[close] - d[close], n_all[close],
                                             np.zeros((g.size, 3)), un[close],
                                             np.zeros((g.size, 3)),
                                             radius[g] * b_radius / rs[close],
                                             mass[g] * b_mass / (mass[g] + b_mass), P, dt)
            ext_force[g] += f
            out[0:3] -= f.sum(axis=0)
    if not touching.any():
        return 0.0, e_damp_near
    g = grains[touching]
    n = dx[touching] / d[touching, None]
    delta = rs[touching] - d[touching]
    ai = radius[g] - 0.5 * delta
    ab = b_radius - 0.5 * delta
    w = ab[:, None] * bomega[None, :]
    if rotate:
        w = w + ai[:, None] * omega[g]
    v = vel[g] - bvel[None, :] + np.cross(w, n)
    un = (_approach_speed(vel_p[g] - bvel_p[None, :], n) if predicted
          else np.zeros(g.size))
    f, s, ef, ed = law_force(delta, n, v, un, shear[touching],
                             radius[g] * b_radius / rs[touching],
                             mass[g] * b_mass / (mass[g] + b_mass), P, dt)
    shear[touching] = s
    c = np.cross(n, f)
    ext_force[g] += f
    ext_torque[g] += ai[:, None] * c
    out[0:3] -= f.sum(axis=0)
    out[3:6] = (ab[:, None] * c).sum(axis=0)
    return ef, ed + e_damp_near


def facet_forces(pos, vel, omega, radius, mass, cand_grain, cand_facet, shear, vertices,
                 vertex_velocity, triangles, P, dt, ext_force, ext_torque, vertex_force,
                 rotate, vel_p, predicted, *, law_force):
    """Contacts of grains with moving triangle facets (see the Numba twin)."""
    if cand_grain.size == 0:
        return 0.0, 0.0, 0.0
    tri = triangles[cand_facet]
    bary, q, dx, d, touching = facet_geometry(pos, radius, cand_grain, cand_facet, vertices,
                                              triangles)
    r = radius[cand_grain]
    hand_over(cand_grain, cand_facet, triangles, touching, shear)
    if not touching.any():
        return 0.0, 0.0, 0.0
    g = cand_grain[touching]
    n = dx[touching] / d[touching, None]
    delta = r[touching] - d[touching]
    wv = np.einsum("kv,kvd->kd", bary[touching], vertex_velocity[tri[touching]])
    ai = radius[g] - 0.5 * delta
    v = vel[g] - wv
    if rotate:
        v += ai[:, None] * np.cross(omega[g], n)
    un = _approach_speed(vel_p[g] - wv, n) if predicted else np.zeros(g.size)
    f, s, ef, ed = law_force(delta, n, v, un, shear[touching], radius[g], mass[g], P, dt)
    shear[touching] = s
    np.add.at(ext_force, g, f)
    np.add.at(ext_torque, g, ai[:, None] * np.cross(n, f))
    for k in range(3):
        np.add.at(vertex_force, tri[touching, k], -bary[touching, k][:, None] * f)
    return ef, ed, float(np.sum(f * wv))


def pair_elastic_energy(pos, radius, offsets, partners, shear, P, *, law_energy):
    """Elastic energy stored in all grain-grain contacts [J]."""
    i, j = _rows(offsets), partners
    rs = radius[i] + radius[j]
    delta = rs - np.linalg.norm(pos[j] - pos[i], axis=1)
    return law_energy(delta, shear, radius[i] * radius[j] / rs, P)


def facet_elastic_energy(pos, radius, cand_grain, cand_facet, shear, vertices, triangles, P, *,
                         law_energy):
    """Elastic energy stored in the contacts of grains with one facet wall [J]: delta = r - d
    at the closest point of each touching candidate."""
    _, _, _, d, touching = facet_geometry(pos, radius, cand_grain, cand_facet, vertices,
                                          triangles)
    delta = np.where(touching, radius[cand_grain] - d, 0.0)
    return law_energy(delta, shear, radius[cand_grain], P)
