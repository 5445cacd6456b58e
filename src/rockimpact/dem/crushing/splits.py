"""Split tables: the fragments that replace a broken grain, inscribed in it.

A table is an (n, 4) array of rows (c_x, c_y, c_z, rho): the fragments' centres and radii in
units of the parent's radius, in the parent's frame. Inscribed fragments (``|c| + rho <= 1``)
that do not overlap one another cannot raise any contact's overlap or force: every
neighbour's overlap with a fragment is at most its overlap with the parent
(``../shared/reference/crushing.md``, sections 4.2-4.5, marked [D] there; which table
Ciantia et al. 2015 used is not known, so the table is data, to be replaced).

- ``"hexlet-14"`` (the default): two halves R/2 at (0, 0, +-1/2), a Soddy hexlet of six
  R/3 on the ring of radius 2/3, and six R/5 in alternating cusps at radius 4/5 (Descartes:
  curvatures -1, 2, 3, 3 give 5). Keeps sum rho^3 = 2341/4500 = 0.520222 of the mass.
- ``"tetra-14"``: four of 2/(2 + sqrt 6) on a tetrahedron, four of 1/(1 + sqrt 6) in the
  outer holes, six of 3 sqrt 6 + 4 sqrt 3 - 5 sqrt 2 - 7 on the axes; cubic symmetry,
  isotropic inertia; keeps 0.512864.

The mass a split does not keep is the fines below the model's resolution (booked, not lost:
:class:`~rockimpact.dem.crushing.Breakage`).
"""

from __future__ import annotations

import math

import numpy as np

from ...errors import ParameterError


def hexlet_14() -> np.ndarray:
    """The hexlet split (module docstring), (14, 4)."""
    rows = [(0.0, 0.0, 0.5, 0.5), (0.0, 0.0, -0.5, 0.5)]
    rows += [((2 / 3) * math.cos(k * math.pi / 3), (2 / 3) * math.sin(k * math.pi / 3), 0.0,
              1 / 3) for k in range(6)]
    ring = 2.0 * math.sqrt(3.0) / 5.0
    rows += [(ring * math.cos(math.pi / 6 + k * math.pi / 3),
              ring * math.sin(math.pi / 6 + k * math.pi / 3), 0.4 * (-1) ** k, 0.2)
             for k in range(6)]
    return np.array(rows)


def tetra_14() -> np.ndarray:
    """The tetrahedral split (module docstring), (14, 4)."""
    s6 = math.sqrt(6.0)
    big, hole = 2.0 / (2.0 + s6), 1.0 / (1.0 + s6)
    edge = 3.0 * s6 + 4.0 * math.sqrt(3.0) - 5.0 * math.sqrt(2.0) - 7.0
    corners = np.array([(1, 1, 1), (1, -1, -1), (-1, 1, -1), (-1, -1, 1)]) / math.sqrt(3.0)
    rows = [(*((1.0 - big) * v), big) for v in corners]
    rows += [(*(-(1.0 - hole) * v), hole) for v in corners]
    for axis in range(3):
        for sign in (1.0, -1.0):
            c = np.zeros(3)
            c[axis] = sign * (1.0 - edge)
            rows.append((*c, edge))
    return np.array(rows)


#: The split tables by name.
SPLITS = {"hexlet-14": hexlet_14, "tetra-14": tetra_14}


def split_table(split) -> np.ndarray:
    """A split table by name (:data:`SPLITS`), or an (n, 4) array checked by
    :func:`check_split_table`."""
    if isinstance(split, str):
        if split not in SPLITS:
            raise ParameterError(f"split must be one of {sorted(SPLITS)} or an (n, 4) table, "
                                 f"got {split!r}")
        table = SPLITS[split]()
    else:
        table = np.array(split, dtype=np.float64)
    check_split_table(table)
    return table


def check_split_table(table: np.ndarray, tol: float = 1e-9) -> None:
    """Refuse a table whose fragments leave the parent or overlap each other (by more than
    ``tol`` parent radii), or whose centre of mass is off the parent's centre."""
    if table.ndim != 2 or table.shape[1] != 4 or table.shape[0] < 2:
        raise ParameterError(f"a split table has rows (c_x, c_y, c_z, rho), at least two, "
                             f"got shape {table.shape}")
    c, rho = table[:, :3], table[:, 3]
    if not (np.isfinite(table).all() and (rho > 0).all()):
        raise ParameterError("a split table's radii must be positive and its entries finite")
    reach = np.linalg.norm(c, axis=1) + rho
    if reach.max() > 1.0 + tol:
        k = int(np.argmax(reach))
        raise ParameterError(f"fragment {k} of the split table reaches {reach[k]:.6g} parent "
                             "radii from the centre: fragments must be inscribed (<= 1)")
    gap = np.linalg.norm(c[:, None] - c[None], axis=2) - (rho[:, None] + rho[None])
    np.fill_diagonal(gap, np.inf)
    if gap.min() < -tol:
        i, j = np.unravel_index(int(np.argmin(gap)), gap.shape)
        raise ParameterError(f"fragments {i} and {j} of the split table overlap by "
                             f"{-gap[i, j]:.3g} parent radii")
    centre = (rho[:, None] ** 3 * c).sum(axis=0) / np.sum(rho**3)
    if np.linalg.norm(centre) > tol:
        raise ParameterError(f"the split table's centre of mass is at {centre} parent radii, "
                             "not the parent's centre (the split would move mass)")


def retained_fraction(table: np.ndarray) -> float:
    """The parent's mass the fragments keep, sum rho^3 [-]."""
    return float(np.sum(table[:, 3] ** 3))


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A rotation matrix drawn uniformly (Shoemake's unit quaternion), (3, 3)."""
    u1, u2, u3 = rng.uniform(0.0, 1.0, 3)
    a, b = math.sqrt(1.0 - u1), math.sqrt(u1)
    w, x, y, z = (a * math.sin(2 * math.pi * u2), a * math.cos(2 * math.pi * u2),
                  b * math.sin(2 * math.pi * u3), b * math.cos(2 * math.pi * u3))
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


#: The fragments' radii are shrunk by this fraction, so that tangent fragments do not touch
SHRINK = 1e-9


def fragments(table: np.ndarray, position, radius: float, velocity, angular_velocity,
              rotation: np.ndarray, shrink: float = SHRINK):
    """The fragments of one grain: (positions (n, 3) [m], radii (n,) [m], velocities (n, 3)
    [m/s]). Centres x + R Q c_k; radii rho_k R (1 - ``shrink``), so that tangent fragments
    do not touch; velocities of the rigid-body motion, v + w x (x_k - x) (the fragments keep
    the parent's spin, set by the caller)."""
    arm = radius * table[:, :3] @ rotation.T
    position = np.asarray(position, dtype=np.float64) + arm
    velocity = np.asarray(velocity, dtype=np.float64) + np.cross(angular_velocity, arm)
    return position, radius * table[:, 3] * (1.0 - shrink), velocity
