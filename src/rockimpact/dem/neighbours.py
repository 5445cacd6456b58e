"""Neighbour search: cell list + Verlet list with a skin, rebuilt only when needed.

At a rebuild (largest grain displacement > skin/2 since the last one):

1. grains are binned in cells of side >= 2 r_max + skin and re-sorted in cell order, so
   that neighbours sit close in memory;
2. the half list (i, j > i) of pairs closer than r_i + r_j + skin is built from the 27
   surrounding cells, with its transposed index for the race-free gather;
3. the block (kept out of the grid: it is ~10 grains wide) gets the grains within
   R + r + block_skin; facet walls get the grains within r + skin of each triangle, and
   the planes are marked for the grains within r + skin of them (or holding a spring);
4. every tangential history is carried to the new lists: a pair's by the old rows of its
   two grains (a Numba kernel), a facet's and the block's by grain ids. A pair's spring is
   its row grain's displacement relative to its partner's, so it changes sign where the
   re-sort made the old partner the row grain (before 2026-12-25 it kept its sign: every
   such pair in contact had its tangential force reversed, about 800 in the demo's impact).
"""

from __future__ import annotations

import math

import numpy as np

from ..sorting import carry_history
from ..state import ContactState, FacetContacts, ParticleState


def _pair_keys(ids: np.ndarray, rows: np.ndarray, partners: np.ndarray,
               base: np.int64) -> np.ndarray:
    """One key per pair from its grains' ids (``base`` > every id)."""
    a, b = ids[rows], ids[partners]
    return np.minimum(a, b) * base + np.maximum(a, b)


def _by_lower_id(ids: np.ndarray, rows: np.ndarray, partners: np.ndarray,
                 shear: np.ndarray) -> np.ndarray:
    """The pairs' springs (row grain relative to partner [m]) turned to the grain of lower
    id relative to the other's, by negating those whose row grain has the higher id (its
    own inverse: it turns them back too)."""
    out = shear.copy()
    swapped = ids[rows] > ids[partners]
    out[swapped] = -out[swapped]
    return out


def planes_within_reach(position, radius, plane_point, plane_normal, skin, plane_shear):
    """:attr:`~rockimpact.state.ContactState.plane_near`: 1 where grain i lies within
    r_i + ``skin`` [m] of plane w (positions [m], radii [m], the planes' points [m] and unit
    normals, ``plane_shear`` (n, n_planes, 3) [m]) or holds a spring with it."""
    near = np.empty(plane_shear.shape[:2], dtype=np.uint8)
    for w in range(near.shape[1]):
        (px, py, pz), (nx, ny, nz) = plane_point[w], plane_normal[w]
        # column by column (NumPy's reductions over the short axis of (n, 3) are slow)
        dist = ((position[:, 0] - px) * nx + (position[:, 1] - py) * ny
                + (position[:, 2] - pz) * nz)
        sprung = ((plane_shear[:, w, 0] != 0.0) | (plane_shear[:, w, 1] != 0.0)
                  | (plane_shear[:, w, 2] != 0.0))
        near[:, w] = (dist < radius + skin) | sprung
    return near


class CellGrid:
    """A regular grid over the grains' bounding box.

    Cells are at least ``min_cell`` [m] wide; the cell count is capped near 8 n so that a
    few far-flung grains cannot blow up memory (the cells then grow).
    """

    def __init__(self, position: np.ndarray, min_cell: float):
        # column by column: NumPy's reduction over axis 0 of an (n, 3) array is 25 times
        # slower
        lo = np.array([position[:, k].min() for k in range(3)]) - 1e-9
        hi = np.array([position[:, k].max() for k in range(3)]) + 1e-9
        cell = min_cell
        cap = 8 * position.shape[0] + 1000
        while True:
            dims = np.maximum(np.floor((hi - lo) / cell).astype(np.int64), 1)
            if np.prod(dims) <= cap:
                break
            cell *= 1.5
        # one cubic cell size, the largest of the three axes' (>= the cell asked for); the
        # kernels clip coordinates into the grid
        self.lo = lo
        self.dims = dims
        self.inv_cell = float(np.min(dims / (hi - lo)))


class NeighbourList:
    """Owns the rebuild policy and counts rebuilds.

    Parameters
    ----------
    skin : float
        Verlet skin [m] (the benchmark: 0.1 D50).
    block_skin : float
        Skin of the block's candidate list [m]; rebuilt on its own when the block has moved
        more than half of it.
    """

    def __init__(self, skin: float, block_skin: float, kernels):
        self.skin = float(skin)
        self.block_skin = float(block_skin)
        self.kernels = kernels
        self.rebuilds = 0
        self.block_rebuilds = 0
        self._block_reference = None
        self._row_capacity = 0  # longest row of the last list, with a margin
        self.grid: CellGrid | None = None

    def rebuild(self, particles: ParticleState, contacts: ContactState, facet_walls, block,
                old_ids: np.ndarray | None = None, planes=None) -> None:
        """Re-sort the grains and rebuild every list, carrying the histories. ``old_ids``:
        the ids of the rows the lists refer to, where grains came or went since they were
        built (their ``plane_shear`` already follows the new rows); the histories are then
        carried by ids, and those of grains that went are dropped. ``planes``: (points,
        unit normals) of the planes [m], (n_planes, 3) each, whose grains within reach are
        marked (:attr:`~rockimpact.state.ContactState.plane_near`); without them every
        grain is."""
        k = self.kernels
        same_grains = old_ids is None and contacts.offsets.shape[0] == len(particles) + 1
        ids = particles.ids if old_ids is None else old_ids
        old_pairs = (contacts.offsets, contacts.partners, contacts.shear)
        base = np.int64(max(ids.max(initial=0), particles.ids.max(initial=0)) + 1)
        if not same_grains:  # carried by the grains' ids, each spring the lower id's
            old_rows = contacts.pair_rows()
            old_pair_keys = _pair_keys(ids, old_rows, contacts.partners, base)
            old_springs = _by_lower_id(ids, old_rows, contacts.partners, contacts.shear)
        old_block = (ids[contacts.block_grains], contacts.block_shear)
        old_facets = [(ids[fc.grain] * max(len(w.triangles), 1) + fc.facet, fc.shear)
                      for fc, w in zip(contacts.facets, facet_walls)]

        grid = CellGrid(particles.position, 2.0 * particles.radius.max() + self.skin)
        order, cell_start = k.cell_sort(particles.position, grid.lo, grid.inv_cell, grid.dims)
        particles.permute(order)
        if contacts.plane_shear.shape[0] == len(particles):
            contacts.plane_shear[...] = np.take(contacts.plane_shear, order, axis=0)
        pos, radius, ids = particles.position, particles.radius, particles.ids

        offsets, partners = k.build_pairs(pos, radius, cell_start, grid.lo, grid.inv_cell,
                                          grid.dims, self.skin, self._row_capacity)
        # the next list's rows will be about as long: one pass over the cells then
        longest = int(np.diff(offsets).max()) if len(particles) else 0
        self._row_capacity = longest + max(4, longest // 4)
        contacts.offsets, contacts.partners = offsets, partners
        contacts.t_offsets, contacts.t_pairs = k.transpose_pairs(offsets, partners)
        # a carried spring marks its pair live (active), so that the force kernel resets it
        # if the pair turns out to be apart
        if same_grains:
            contacts.shear, contacts.active = k.carry_pair_history(*old_pairs, order, offsets,
                                                                   partners)
        else:  # the first list, or grains came or went: carried by grain ids
            rows = contacts.pair_rows()
            carried = carry_history(old_pair_keys, old_springs,
                                    _pair_keys(ids, rows, partners, base))
            contacts.shear = _by_lower_id(ids, rows, partners, carried)
            contacts.active = np.any(contacts.shear != 0.0, axis=1).astype(np.uint8)
        columns = ContactState.pair_force_columns(particles.may_rotate())
        contacts.pair_force = np.zeros((partners.shape[0], columns))
        contacts.reference_position = pos.copy()
        contacts.plane_near = (planes_within_reach(pos, radius, *planes, self.skin,
                                                   contacts.plane_shear)
                               if planes is not None
                               and contacts.plane_shear.shape[0] == len(particles) else None)

        new_facets = []
        for w_index, wall in enumerate(facet_walls):
            grain, facet = k.facet_candidates(pos, radius, cell_start, grid.lo, grid.inv_cell,
                                              grid.dims, wall.vertices, wall.triangles, self.skin)
            keys = ids[grain] * max(len(wall.triangles), 1) + facet
            shear = (carry_history(*old_facets[w_index], keys) if w_index < len(old_facets)
                     else np.zeros((grain.shape[0], 3)))
            new_facets.append(FacetContacts(grain, facet, shear))
            wall.mark_rebuilt()
        contacts.facets = new_facets
        self.grid = grid
        self.rebuilds += 1
        if block is not None:
            self.rebuild_block(particles, contacts, block, old=old_block)

    def rebuild_block(self, particles: ParticleState, contacts: ContactState, block, old=None) -> None:
        """Candidate grains of the block: within R + r + block_skin of its centre."""
        ids = particles.ids
        if old is None:
            old = (ids[contacts.block_grains], contacts.block_shear)
        # column by column: NumPy's reduction over the short axis of (n, 3) is several
        # times slower, and sums the three squares in the same order
        pos, centre = particles.position, block.position
        d2 = ((pos[:, 0] - centre[0]) ** 2 + (pos[:, 1] - centre[1]) ** 2
              + (pos[:, 2] - centre[2]) ** 2)
        reach = block.radius + particles.radius + self.block_skin
        grains = np.flatnonzero(d2 < reach**2).astype(np.int64)
        contacts.block_grains = grains
        contacts.block_shear = carry_history(old[0], old[1], ids[grains])
        self._block_reference = block.position.copy()
        self.block_rebuilds += 1

    def block_moved_too_far(self, block) -> bool:
        if self._block_reference is None:
            return True
        d = block.position - self._block_reference
        return math.sqrt(float(d @ d)) > 0.5 * self.block_skin
