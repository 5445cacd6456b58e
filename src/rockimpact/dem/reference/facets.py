"""NumPy twin of :mod:`rockimpact.dem.kernels.facets`: the closest point of a triangle, the
contacts among the grain-facet candidates, and the hand-over of springs across edges."""

from __future__ import annotations

import numpy as np

from ..kernels.facets import COPLANAR


def _dot(a, b):
    return np.einsum("ij,ij->i", a, b)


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


