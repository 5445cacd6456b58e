"""Measurement spheres: average stress, porosity and coordination inside a sphere.

Average stress of the grains whose centres lie in the sphere (volume V), tension positive
as in the far field (Love-Weber, with the kinetic part; e.g. Christoffersen et al. 1981)::

    sigma = (1/V) [ sum_p sum_c sym((x_c - x_p) (x) f_c,p)  -  sum_p m_p v'_p (x) v'_p ]

f_c,p is the force of contact c on grain p, x_c its contact point, v' the velocity relative
to the sphere's mean. Each grain-grain contact counts once for each of its grains inside,
so a contact with both grains inside gives its full branch term (x_j - x_i) (x) f. Only
grain-grain contacts are counted: place spheres inside the granular mass (a sphere that
reaches a wall or the block misses their contacts). Porosity uses the exact volume of each grain inside
the sphere (sphere-sphere lens); coordination is the mean number of contacts of the grains
whose centres are inside.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import check_positive


@dataclass
class SphereMeasurement:
    """What a measurement sphere saw.

    Attributes
    ----------
    stress : (3, 3) float array
        Average stress [Pa], tension positive.
    porosity : float
        Void fraction of the sphere [-].
    coordination : float
        Mean contacts per grain (centres inside) [-].
    n_grains : int
        Grains whose centres are inside.
    """

    stress: np.ndarray
    porosity: float
    coordination: float
    n_grains: int

    @property
    def void_ratio(self) -> float:
        """e = n / (1 - n) [-]."""
        return self.porosity / (1.0 - self.porosity)


def lens_volume(d, r_big, r_small):
    """Volume common to two spheres of radii ``r_big``, ``r_small`` [m] whose centres are
    ``d`` apart [m3] (vectorised over ``d`` and ``r_small``)."""
    d = np.asarray(d, dtype=float)
    r = np.asarray(r_small, dtype=float)
    R = float(r_big)
    full = d <= R - r
    none = d >= R + r
    dd = np.where(full | none, 1.0, d)
    lens = (math.pi * (R + r - dd) ** 2
            * (dd**2 + 2 * dd * r - 3 * r**2 + 2 * dd * R + 6 * r * R - 3 * R**2) / (12 * dd))
    return np.where(full, 4.0 / 3.0 * math.pi * r**3, np.where(none, 0.0, lens))


def row_squared_norms(v: np.ndarray) -> np.ndarray:
    """The squared length of every row of (n, 3) ``v`` (in the square of ``v``'s unit),
    column by column (NumPy's reductions over the short axis of an (n, 3) array are several
    times slower; the three squares are summed in their order, so the values are the same)."""
    return v[:, 0] * v[:, 0] + v[:, 1] * v[:, 1] + v[:, 2] * v[:, 2]


def _row_norms(v: np.ndarray) -> np.ndarray:
    """The length of every row of (n, 3) ``v`` (:func:`row_squared_norms`)."""
    return np.sqrt(row_squared_norms(v))


def _squared_distances(position: np.ndarray, center) -> np.ndarray:
    """|x - c|^2 of every row of ``position`` (n, 3) [m2], column by column."""
    dx, dy, dz = (position[:, k] - center[k] for k in range(3))
    return dx * dx + dy * dy + dz * dz


def measure_sphere(particles, contacts, center, radius: float) -> SphereMeasurement:
    """Stress, porosity and coordination in the sphere of ``center`` [m] and ``radius`` [m]
    of the grains ``particles`` and their ``contacts`` (a simulation's, or a snapshot's)."""
    return measure_spheres(particles, contacts, [center], radius)[0]


def measure_spheres(particles, contacts, centers, radius: float) -> list[SphereMeasurement]:
    """:func:`measure_sphere` for each of ``centers`` (k, 3) [m], all of ``radius`` [m]: the
    contact geometry of the packing is computed once for all of them."""
    check_positive("radius", radius, "m")
    centers = np.asarray(centers, dtype=float).reshape(-1, 3)
    # only the grains that reach a sphere, and their contacts, can count: the work below
    # runs on them, numbered locally (-1 for a partner farther out)
    p = particles
    reach = radius + (float(p.radius.max()) if len(p) else 0.0)
    near = np.zeros(len(p), dtype=bool)
    for c in centers:
        near |= _squared_distances(p.position, c) < reach * reach
    grains = np.flatnonzero(near)
    local = np.full(len(p), -1, dtype=np.int64)
    local[grains] = np.arange(grains.size)
    arms = _contact_arms(particles, contacts, near, local, grains.size)
    return [_in_sphere(particles, grains, c, radius, *arms) for c in centers]


def _contact_arms(particles, contacts, near, local, n_near):
    """Touching grain pairs with a grain in ``near``, as local indices (rows, cols; -1 for a
    grain not near), their arms x_c - x_i and x_c - x_j [m], the force on the row grain
    [N], and the contact count of each near grain."""
    # np.take and np.compress pick rows of (n, k) arrays several times faster than
    # fancy and boolean indexing, and pick the same ones
    p, c = particles, contacts
    rows, cols = c.pair_rows(), c.partners
    keep = near[rows] | near[cols]
    rows, cols = rows[keep], cols[keep]
    pair_force = np.compress(keep, c.pair_force[:, 0:3], axis=0)
    branch = np.take(p.position, cols, axis=0) - np.take(p.position, rows, axis=0)
    length = _row_norms(branch)
    touching = length < p.radius[rows] + p.radius[cols]
    rows, cols, length = rows[touching], cols[touching], length[touching]
    branch = np.compress(touching, branch, axis=0)
    force = np.compress(touching, pair_force, axis=0)  # on the row grain
    normal = branch / length[:, None]
    delta = p.radius[rows] + p.radius[cols] - length
    arm_i = (p.radius[rows] - 0.5 * delta)[:, None] * normal  # x_c - x_i
    arm_j = arm_i - branch  # x_c - x_j
    rows, cols = local[rows], local[cols]
    count = (np.bincount(rows[rows >= 0], minlength=n_near)
             + np.bincount(cols[cols >= 0], minlength=n_near))
    return rows, cols, arm_i, arm_j, force, count


def _in_sphere(p, grains, center, radius, rows, cols, arm_i, arm_j, force,
               count) -> SphereMeasurement:
    """The sphere's measurement from the near ``grains`` (global rows) and their contacts
    in local indices."""
    volume = 4.0 / 3.0 * math.pi * radius**3
    dist = np.sqrt(_squared_distances(np.take(p.position, grains, axis=0), center))
    inside = dist < radius
    solid = float(np.sum(lens_volume(dist, radius, p.radius[grains])))
    inside_or_far = np.append(inside, False)  # index -1: a partner that is not near
    w_i, w_j = inside_or_far[rows], inside_or_far[cols]
    s = np.einsum("ka,kb->ab", np.compress(w_i, arm_i, axis=0), np.compress(w_i, force, axis=0))
    s += np.einsum("ka,kb->ab", np.compress(w_j, arm_j, axis=0),
                   -np.compress(w_j, force, axis=0))
    s = 0.5 * (s + s.T)
    if inside.any():
        v = np.take(p.velocity, grains[inside], axis=0)
        m = p.mass[grains[inside]]
        vp = v - np.average(v, axis=0, weights=m)
        s -= np.einsum("p,pa,pb->ab", m, vp, vp)
    n_in = int(inside.sum())
    return SphereMeasurement(stress=s / volume, porosity=1.0 - solid / volume,
                             coordination=float(count[inside].mean()) if n_in else 0.0,
                             n_grains=n_in)
