"""NumPy reference of :mod:`rockimpact.dem.kernels`: same names, same signatures, the
readable specification. Vectorised over contacts; used by the tests (and by
``Simulation(backend="numpy")``) to check the compiled kernels.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .kernels import (
    COPLANAR, FIXED, HERTZ_DAMP, MODEL_LINEAR, NO_ROTATION, P_DAMP, P_ESTAR, P_GSTAR, P_KAPPA, P_KN,
    P_KT_RATIO, P_MODEL, P_MU,
)


def _dot(a, b):
    return np.einsum("ij,ij->i", a, b)


def contact(delta, n, v, s, r_eff, m_eff, P, dt):
    """Vectorised contact law (see :mod:`rockimpact.dem.kernels` for the equations).

    delta (K,) > 0, n, v, s (K, 3), r_eff, m_eff (K,). Returns force on the grain (K, 3),
    new spring (K, 3), friction and damping energy of the step [J] (summed).
    """
    vn = _dot(v, n)
    t = v - vn[:, None] * n
    if P[P_MODEL] == MODEL_LINEAR:
        kn = 4.0 * P[P_KAPPA] * r_eff if P[P_KAPPA] > 0 else np.full_like(delta, P[P_KN])
        kt = P[P_KT_RATIO] * kn
        f_el = kn * delta
        cn = 2.0 * P[P_DAMP] * np.sqrt(kn * m_eff)
        ct = 2.0 * P[P_DAMP] * np.sqrt(kt * m_eff)
    else:
        a = np.sqrt(r_eff * delta)
        kn = 2.0 * P[P_ESTAR] * a
        kt = 8.0 * P[P_GSTAR] * a
        f_el = (4.0 / 3.0) * P[P_ESTAR] * a * delta
        cn = HERTZ_DAMP * P[P_DAMP] * np.sqrt(kn * m_eff)
        ct = HERTZ_DAMP * P[P_DAMP] * np.sqrt(kt * m_eff)
    fn = f_el + cn * vn
    e_damp = np.sum(cn * vn * vn * dt)

    s_old = np.linalg.norm(s, axis=1)
    s = s - _dot(s, n)[:, None] * n
    s_new = np.linalg.norm(s, axis=1)
    scale = np.where(s_new > 0, s_old / np.where(s_new > 0, s_new, 1.0), 1.0)
    s0 = s * scale[:, None]
    s = s0 + t * dt
    ft = -kt[:, None] * s - ct[:, None] * t
    ft_mag = np.linalg.norm(ft, axis=1)
    cap = P[P_MU] * np.maximum(fn, 0.0)
    slip = ft_mag > cap
    e_damp += np.sum(np.where(slip, 0.0, ct * _dot(t, t) * dt))
    e_fric = 0.0
    if slip.any():
        ft[slip] *= (cap[slip] / ft_mag[slip])[:, None]
        kt_s = kt[slip][:, None]
        s1 = np.where(kt_s > 0, -ft[slip] / np.where(kt_s > 0, kt_s, 1.0), 0.0)
        s0s, ks = s0[slip], kt[slip]
        e_fric = np.sum(0.5 * ks * _dot(s0s + s1, t[slip]) * dt
                        - 0.5 * ks * (_dot(s1, s1) - _dot(s0s, s0s)))
        s[slip] = s1
    return -fn[:, None] * n + ft, s, float(e_fric), float(e_damp)


def elastic_energy(delta, s, r_eff, P):
    """Elastic energy of contacts [J] (delta <= 0 counts zero)."""
    d = np.maximum(delta, 0.0)
    s2 = _dot(s, s)
    if P[P_MODEL] == MODEL_LINEAR:
        kn = 4.0 * P[P_KAPPA] * r_eff if P[P_KAPPA] > 0 else P[P_KN]
        e = 0.5 * kn * d**2 + 0.5 * P[P_KT_RATIO] * kn * s2
    else:
        a = np.sqrt(r_eff * d)
        e = (8.0 / 15.0) * P[P_ESTAR] * a * d**2 + 4.0 * P[P_GSTAR] * a * s2
    return float(np.sum(np.where(delta > 0, e, 0.0)))


def drift(pos, vel, omega, force, torque, inv_mass, inv_inertia, flags, ref_pos, dt):
    free = (flags & FIXED) == 0
    spin = free & ((flags & NO_ROTATION) == 0)
    vel[free] += 0.5 * dt * force[free] * inv_mass[free, None]
    omega[spin] += 0.5 * dt * torque[spin] * inv_inertia[spin, None]
    pos += dt * vel
    d2 = np.sum((pos - ref_pos) ** 2, axis=1)
    return (float(d2.max()) if d2.size else 0.0), float(d2.sum())


def _cells(pos, lo, inv_cell, dims):
    ijk = np.clip(((pos - lo) * inv_cell).astype(np.int64), 0, np.asarray(dims) - 1)
    return ijk, (ijk[:, 2] * dims[1] + ijk[:, 1]) * dims[0] + ijk[:, 0]


def cell_sort(pos, lo, inv_cell, dims):
    _, cell = _cells(pos, lo, inv_cell, dims)
    order = np.argsort(cell, kind="stable")
    counts = np.bincount(cell, minlength=int(np.prod(dims)))
    return order, np.concatenate(([0], np.cumsum(counts))).astype(np.int64)


def build_pairs(pos, radius, cell_start, lo, inv_cell, dims, skin):
    """All pairs (i < j) with |x_j - x_i| < r_i + r_j + skin, by a k-d tree."""
    n = pos.shape[0]
    if n < 2:
        return np.zeros(n + 1, dtype=np.int64), np.zeros(0, dtype=np.int64)
    pairs = cKDTree(pos).query_pairs(2.0 * radius.max() + skin, output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    keep = np.linalg.norm(pos[j] - pos[i], axis=1) < radius[i] + radius[j] + skin
    i, j = i[keep], j[keep]
    lo_, hi_ = np.minimum(i, j), np.maximum(i, j)
    order = np.lexsort((hi_, lo_))
    i, j = lo_[order], hi_[order]
    offsets = np.concatenate(([0], np.cumsum(np.bincount(i, minlength=n)))).astype(np.int64)
    return offsets, j.astype(np.int64)


def group_by_key(keys, n_keys):
    order = np.argsort(keys, kind="stable").astype(np.int64)
    offsets = np.concatenate(([0], np.cumsum(np.bincount(keys, minlength=n_keys)))).astype(np.int64)
    return offsets, order


def transpose_pairs(offsets, partners):
    return group_by_key(partners, offsets.shape[0] - 1)


def _rows(offsets):
    return np.repeat(np.arange(offsets.shape[0] - 1), np.diff(offsets))


def pair_forces(pos, vel, omega, radius, mass, offsets, partners, shear, pf, active, force,
                torque, P, dt, rotate):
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
    i, j, dx, d, rs = rows[touching], j[touching], dx[touching], d[touching], rs[touching]
    if i.size == 0:
        return 0.0, 0.0
    n_hat = dx / d[:, None]
    delta = rs - d
    ai, aj = radius[i] - 0.5 * delta, radius[j] - 0.5 * delta
    v = vel[i] - vel[j]
    if rotate:
        v = v + np.cross(ai[:, None] * omega[i] + aj[:, None] * omega[j], n_hat)
    f, s, ef, ed = contact(delta, n_hat, v, shear[touching], radius[i] * radius[j] / rs,
                           mass[i] * mass[j] / (mass[i] + mass[j]), P, dt)
    shear[touching] = s
    pf[touching, 0:3] = f
    for k in range(3):
        force[:, k] = np.bincount(i, f[:, k], minlength=n)
    if rotate:
        c = np.cross(n_hat, f)
        pf[touching, 3:6] = aj[:, None] * c
        for k in range(3):
            torque[:, k] = np.bincount(i, ai * c[:, k], minlength=n)
    return ef, ed


def _plane_contacts(vel, omega, pos, radius, mass, plane_point, plane_normal, plane_shear,
                    P_rigid, dt, rotate):
    force = np.zeros_like(pos)
    torque = np.zeros_like(pos)
    e_fric = e_damp = 0.0
    for w in range(plane_point.shape[0]):
        dist = (pos - plane_point[w]) @ plane_normal[w]
        delta = radius - dist
        touching = delta > 0
        plane_shear[~touching, w] = 0.0
        if not touching.any():
            continue
        n = np.broadcast_to(-plane_normal[w], (int(touching.sum()), 3))
        a = radius[touching] - 0.5 * delta[touching]
        v = vel[touching].copy()
        if rotate:
            v += a[:, None] * np.cross(omega[touching], n)
        f, s, ef, ed = contact(delta[touching], n, v, plane_shear[touching, w],
                               radius[touching], mass[touching], P_rigid, dt)
        plane_shear[touching, w] = s
        force[touching] += f
        if rotate:
            torque[touching] += a[:, None] * np.cross(n, f)
        e_fric += ef
        e_damp += ed
    return force, torque, e_fric, e_damp


def gather_kick(vel, omega, pos, radius, mass, inv_mass, inv_inertia, flags, force, torque,
                t_offsets, t_pairs, pf, plane_point, plane_normal, plane_shear,
                P_rigid, ext_force, ext_torque, has_ext, gravity, dt, rotate):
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
                                             plane_normal, plane_shear, P_rigid, dt, rotate)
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


def fixed_power(fixed, force, torque, mass, vel, omega, gravity):
    """Power delivered to the free grains by the grains of prescribed motion [W]."""
    contact = force[fixed] - mass[fixed, None] * gravity
    return -float(np.sum(contact * vel[fixed]) + np.sum(torque[fixed] * omega[fixed]))


def block_forces(pos, vel, omega, radius, mass, grains, shear, bpos, bvel, bomega, b_radius,
                 b_mass, P, dt, ext_force, ext_torque, rotate, out):
    out[:] = 0.0
    dx = bpos[None, :] - pos[grains]
    d = np.linalg.norm(dx, axis=1)
    rs = radius[grains] + b_radius
    touching = d < rs
    shear[~touching] = 0.0
    if not touching.any():
        return 0.0, 0.0
    g = grains[touching]
    n = dx[touching] / d[touching, None]
    delta = rs[touching] - d[touching]
    ai = radius[g] - 0.5 * delta
    ab = b_radius - 0.5 * delta
    w = ab[:, None] * bomega[None, :]
    if rotate:
        w = w + ai[:, None] * omega[g]
    v = vel[g] - bvel[None, :] + np.cross(w, n)
    f, s, ef, ed = contact(delta, n, v, shear[touching], radius[g] * b_radius / rs[touching],
                           mass[g] * b_mass / (mass[g] + b_mass), P, dt)
    shear[touching] = s
    c = np.cross(n, f)
    ext_force[g] += f
    ext_torque[g] += ai[:, None] * c
    out[0:3] = -f.sum(axis=0)
    out[3:6] = (ab[:, None] * c).sum(axis=0)
    return ef, ed


def closest_on_triangle(p, a, b, c):
    """Barycentric weights (K, 3) of the closest points of triangles (a, b, c) (each (K, 3))
    to points p (K, 3): projection on the plane, else the closest of the three edges."""
    ab, ac = b - a, c - a
    nrm = np.cross(ab, ac)
    nn = _dot(nrm, nrm)
    q = p - (_dot(p - a, nrm) / nn)[:, None] * nrm
    # barycentric coordinates of the projection
    v0, v1, v2 = ab, ac, q - a
    d00, d01, d11 = _dot(v0, v0), _dot(v0, v1), _dot(v1, v1)
    d20, d21 = _dot(v2, v0), _dot(v2, v1)
    den = d00 * d11 - d01 * d01
    v = (d11 * d20 - d01 * d21) / den
    w = (d00 * d21 - d01 * d20) / den
    bary = np.stack([1 - v - w, v, w], axis=1)
    inside = (bary >= 0).all(axis=1)
    best = np.where(inside[:, None], bary, 0.0)
    best_d = np.where(inside, 0.0, np.inf)
    for (e0, e1, k0, k1) in ((a, b, 0, 1), (b, c, 1, 2), (a, c, 0, 2)):
        e = e1 - e0
        t = np.clip(_dot(p - e0, e) / _dot(e, e), 0.0, 1.0)
        pt = e0 + t[:, None] * e
        dist = np.linalg.norm(p - pt, axis=1)
        better = ~inside & (dist < best_d)
        cand = np.zeros_like(bary)
        cand[:, k0] = 1 - t
        cand[:, k1] = t
        best[better] = cand[better]
        best_d[better] = dist[better]
    return best


def facet_geometry(pos, radius, cand_grain, cand_facet, vertices, triangles):
    """Closest points of the candidate pairs: (bary, q, dx, d, touching).

    A closest point on a facet's edge or vertex is a contact only if no other facet of the
    grain is closer, and equal closest points count once; of two face contacts on nearly
    coplanar facets only the deeper counts (see kernels._facet_geometry).
    """
    tri = triangles[cand_facet]
    bary = closest_on_triangle(pos[cand_grain], vertices[tri[:, 0]], vertices[tri[:, 1]],
                               vertices[tri[:, 2]])
    q = np.einsum("kv,kvd->kd", bary, vertices[tri])
    dx = q - pos[cand_grain]
    d = np.linalg.norm(dx, axis=1)
    r = radius[cand_grain]
    raw = (d < r) & (d > 0)
    touching = raw.copy()
    for c in np.flatnonzero(raw & (bary.min(axis=1) <= 0.0)):
        tol = 1e-9 * r[c]
        same = (cand_grain == cand_grain[c]) & raw
        same[c] = False
        # a tie goes to a face contact, then to the first edge contact
        winners = same & ((bary.min(axis=1) > 0.0) | ((np.arange(len(d)) < c) & touching))
        if (same & (d < d[c] - tol)).any() or (winners & (d <= d[c] + tol)).any():
            touching[c] = False
    face = touching & (bary.min(axis=1) > 0.0)
    corners = vertices[triangles[cand_facet]]
    normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    normal /= np.linalg.norm(normal, axis=1)[:, None]
    index = np.arange(len(d))
    for c in np.flatnonzero(face):
        tol = 1e-9 * r[c]
        rivals = (face & (cand_grain == cand_grain[c]) & (index != c)
                  & (np.abs(normal @ normal[c]) > COPLANAR))
        if (rivals & ((d < d[c] - tol) | ((d <= d[c] + tol) & (index < c)))).any():
            touching[c] = False
    return bary, q, dx, d, touching


def hand_over(cand_grain, cand_facet, triangles, touching, shear):
    """A new contact (no spring) takes the spring of a contact of the same grain, on a
    facet sharing a vertex, that has just ended: a grain sliding across a facet edge keeps
    its history."""
    orphan = ~touching & np.any(shear != 0, axis=1)
    for c in np.flatnonzero(touching & ~np.any(shear != 0, axis=1)):
        adjacent = np.isin(triangles[cand_facet], triangles[cand_facet[c]]).any(axis=1)
        donors = np.flatnonzero(orphan & adjacent & (cand_grain == cand_grain[c]))
        if donors.size:
            shear[c] = shear[donors[0]]
            shear[donors[0]] = 0.0
            orphan[donors[0]] = False
    shear[~touching] = 0.0


def facet_forces(pos, vel, omega, radius, mass, cand_grain, cand_facet, shear, vertices,
                 vertex_velocity, triangles, P, dt, ext_force, ext_torque, vertex_force,
                 rotate):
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
    f, s, ef, ed = contact(delta, n, v, shear[touching], radius[g], mass[g], P, dt)
    shear[touching] = s
    np.add.at(ext_force, g, f)
    np.add.at(ext_torque, g, ai[:, None] * np.cross(n, f))
    for k in range(3):
        np.add.at(vertex_force, tri[touching, k], -bary[touching, k][:, None] * f)
    return ef, ed, float(np.sum(f * wv))


def pair_elastic_energy(pos, radius, offsets, partners, shear, P):
    i, j = _rows(offsets), partners
    rs = radius[i] + radius[j]
    delta = rs - np.linalg.norm(pos[j] - pos[i], axis=1)
    return elastic_energy(delta, shear, radius[i] * radius[j] / rs, P)


def facet_candidates(pos, radius, cell_start, lo, inv_cell, dims, vertices, triangles, skin):
    """Grain-facet pairs closer than r + skin (brute force), sorted by grain then facet."""
    n, m = pos.shape[0], triangles.shape[0]
    if n == 0 or m == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    g = np.repeat(np.arange(n), m)
    t = np.tile(np.arange(m), n)
    tri = triangles[t]
    bary = closest_on_triangle(pos[g], vertices[tri[:, 0]], vertices[tri[:, 1]], vertices[tri[:, 2]])
    q = np.einsum("kv,kvd->kd", bary, vertices[tri])
    keep = np.linalg.norm(q - pos[g], axis=1) < radius[g] + skin
    return g[keep].astype(np.int64), t[keep].astype(np.int64)
