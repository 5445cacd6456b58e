"""Numba kernels of the contact geometry of triangle-facet walls: the closest point of a
triangle, which candidate pairs are contacts (one per shared edge or vertex, one per
nearly coplanar crease), and the hand-over of a spring across a facet edge."""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import prange

from ...jit import DEM_OPTIONS as _opts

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


@numba.njit(parallel=True, **_opts)
def _closest_points(pos, radius, cand_grain, cand_facet, vertices, triangles, bary, q, dist,
                    touch):
    """Each candidate's closest point on its facet (barycentric ``bary`` and ``q``), its
    distance, and whether the grain reaches it; one candidate per iteration, in parallel."""
    for c in prange(cand_grain.shape[0]):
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
    _closest_points(pos, radius, cand_grain, cand_facet, vertices, triangles, bary, q, dist,
                    touch)
    # which candidates are contacts: in candidate order, serial (a tie goes to the first)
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


@numba.njit(**_opts)
def facet_contacts(pos, radius, cand_grain, cand_facet, vertices, triangles):
    """The candidates' closest points, barycentric (n_c, 3) and in space (n_c, 3) [m], and
    which of them are contacts (:func:`_facet_geometry`)."""
    n_c = cand_grain.shape[0]
    bary = np.empty((n_c, 3))
    q = np.empty((n_c, 3))
    touch = np.zeros(n_c, dtype=np.bool_)
    _facet_geometry(pos, radius, cand_grain, cand_facet, vertices, triangles, bary, q, touch)
    return bary, q, touch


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


