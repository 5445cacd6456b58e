"""The grains' velocity field in a vertical section (the paper's Fig. 7): the grains whose
centres lie within ``half_width`` of the plane y = 0, binned on a regular x-z grid, each
cell's velocity the mass-weighted mean of its grains' (the momentum over the mass of the
cell, so that a cell's value is what its grains carry together)::

    v_cell = sum_i m_i v_i / sum_i m_i,   i: |y_i| < half_width, x_i and z_i in the cell
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError


@dataclass(frozen=True)
class SectionGrid:
    """A regular grid of the section y = 0.

    Attributes
    ----------
    x_edges, z_edges : ndarray
        The cells' edges along x and z [m], increasing.
    half_width : float
        The slab ``|y| < half_width`` whose grains are binned [m].
    """

    x_edges: np.ndarray
    z_edges: np.ndarray
    half_width: float

    @classmethod
    def covering(cls, x_range, z_range, cell: float, half_width: float) -> "SectionGrid":
        """Cells of about ``cell`` [m] a side over ``x_range`` and ``z_range`` (lo, hi) [m]:
        the whole number of cells nearest to each range's length over ``cell``, stretched
        or shrunk alike to end on the range."""
        for name, value in (("cell", cell), ("half_width", half_width)):
            if not value > 0:
                raise ParameterError(f"{name} must be positive, got {value:g} [m]")
        for name, (lo, hi) in (("x_range", x_range), ("z_range", z_range)):
            if not lo < hi:
                raise ParameterError(f"{name} must be (lo, hi) with lo < hi, got ({lo:g}, "
                                     f"{hi:g}) [m]")
        return cls(_edges(*x_range, cell), _edges(*z_range, cell), float(half_width))

    @property
    def centres(self) -> tuple[np.ndarray, np.ndarray]:
        """The cells' centres (x, z) [m], flattened x-major (the order of
        :func:`section_velocity`'s rows)."""
        xc = 0.5 * (self.x_edges[1:] + self.x_edges[:-1])
        zc = 0.5 * (self.z_edges[1:] + self.z_edges[:-1])
        x, z = np.meshgrid(xc, zc, indexing="ij")
        return x.ravel(), z.ravel()


def _edges(lo: float, hi: float, cell: float) -> np.ndarray:
    n = max(1, int(round((hi - lo) / cell)))
    return np.linspace(lo, hi, n + 1)


def section_velocity(grid: SectionGrid, position, velocity, mass) -> dict:
    """Each cell's grains and mean velocity: {"x", "z" (the cells' centres [m]), "vx",
    "vz" [m/s] (NaN in an empty cell), "n" (its grains) [-]}, one entry per cell, x-major.

    ``position``, ``velocity``: (n, 3) [m], [m/s]; ``mass``: (n,) [kg]."""
    position, velocity = np.asarray(position), np.asarray(velocity)
    mass = np.asarray(mass, dtype=float)
    x, y, z = position[:, 0], position[:, 1], position[:, 2]
    inside = ((np.abs(y) < grid.half_width)
              & (x >= grid.x_edges[0]) & (x < grid.x_edges[-1])
              & (z >= grid.z_edges[0]) & (z < grid.z_edges[-1]))
    nx, nz = grid.x_edges.size - 1, grid.z_edges.size - 1
    ix = np.clip(np.searchsorted(grid.x_edges, x[inside], side="right") - 1, 0, nx - 1)
    iz = np.clip(np.searchsorted(grid.z_edges, z[inside], side="right") - 1, 0, nz - 1)
    cell = ix * nz + iz
    m = mass[inside]
    cell_mass = np.bincount(cell, m, nx * nz)
    count = np.bincount(cell, minlength=nx * nz)
    with np.errstate(invalid="ignore", divide="ignore"):  # an empty cell is NaN
        vx = np.bincount(cell, m * velocity[inside, 0], nx * nz) / cell_mass
        vz = np.bincount(cell, m * velocity[inside, 2], nx * nz) / cell_mass
    xc, zc = grid.centres
    return {"x": xc, "z": zc, "vx": vx, "vz": vz, "n": count.astype(float)}
