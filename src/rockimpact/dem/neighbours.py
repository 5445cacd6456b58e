"""Neighbour search: cell list + Verlet list with a skin, rebuilt only when needed.

At a rebuild (a grain has moved more than its half-skin h_i since the last one):

1. each grain gets its half-skin h_i = h + e_i: the common one, h = skin/2, widened for
   the grains that are fast at the rebuild to what they would travel in
   ``fast_skin_steps`` steps at that speed, up to ``fast_skin`` h (e_i = 0 for the others,
   and for every grain where ``fast_skin`` = 1: one skin). A few fast grains (those the
   block throws) otherwise set off most rebuilds of an impact, each when it has moved h;
2. grains are binned in cells of side >= 2 max(r + e) + skin and re-sorted in cell order,
   so that neighbours sit close in memory;
3. the half list (i, j > i) of pairs closer than r_i + r_j + h_i + h_j is built from the 27
   surrounding cells, with its transposed index for the race-free gather;
4. the block (kept out of the grid: it is ~10 grains wide) gets the grains within
   R + r + 2 e + block_skin; facet walls get the grains within r + h_i + h of each
   triangle (the walls, like every grain, move at most h before a rebuild), and the planes
   are marked for the grains within r + h_i + h of them (or holding a spring);
5. every tangential history is carried to the new lists: a pair's by the old rows of its
   two grains (a Numba kernel), a facet's and the block's by grain ids. A pair's spring is
   its row grain's displacement relative to its partner's, so it changes sign where the
   re-sort made the old partner the row grain (before 2026-12-25 it kept its sign: every
   such pair in contact had its tangential force reversed, about 800 in the demo's impact).

Between two rebuilds grain i moves less than h_i and a pair approaches by less than
h_i + h_j, so no contact starts outside the list. The widening changes which pairs are
listed, not their forces (a listed pair apart exerts none); results move by round-off alone,
through the rows' order after re-sorts at other steps.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ParameterError, check_positive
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


#: A fast grain's half-skin is what it travels in this many steps at its speed at a rebuild
#: (within [1, ``fast_skin``] x the common one): with 40 and ``fast_skin`` 2 the demo impact
#: rebuilds its lists 36-40 times instead of 55-72 (five packings; 3 gains 0-3 more)
FAST_SKIN_STEPS = 40.0


def check_fast_skin(fast_skin: float, fast_skin_steps: float) -> None:
    """Refuse, by name and with its unit, a ``fast_skin`` below 1 or not finite, or a
    ``fast_skin_steps`` that is not positive (:class:`NeighbourList`)."""
    if not (np.isfinite(fast_skin) and fast_skin >= 1.0):
        raise ParameterError(f"fast_skin must be finite and >= 1, got {fast_skin!r} [-]")
    check_positive("fast_skin_steps", fast_skin_steps, "-")


class NeighbourList:
    """Owns the rebuild policy and counts rebuilds.

    Parameters
    ----------
    skin : float
        Verlet skin [m] (the benchmark: 0.1 D50).
    block_skin : float
        Skin of the block's candidate list [m]; rebuilt on its own when the block has moved
        more than half of it.
    fast_skin : float
        Largest half-skin of a fast grain over the common one, skin/2 [-] (>= 1; 1: one
        skin for every grain).
    fast_skin_steps : float
        A fast grain's half-skin is what it travels in this many steps at its speed at the
        rebuild [-], within [1, ``fast_skin``] x skin/2.
    """

    def __init__(self, skin: float, block_skin: float, kernels, fast_skin: float = 1.0,
                 fast_skin_steps: float = FAST_SKIN_STEPS):
        self.skin = float(skin)
        self.block_skin = float(block_skin)
        self.set_fast_skin(fast_skin, fast_skin_steps)
        self.kernels = kernels
        self.rebuilds = 0
        self.block_rebuilds = 0
        self._block_reference = None
        self._row_capacity = 0  # longest row of the last list, with a margin
        self.grid: CellGrid | None = None

    def set_fast_skin(self, fast_skin: float, fast_skin_steps: float = FAST_SKIN_STEPS) -> None:
        """The fast grains' own skins from the next rebuild on (the class's parameters)."""
        check_fast_skin(fast_skin, fast_skin_steps)
        self.fast_skin, self.fast_skin_steps = float(fast_skin), float(fast_skin_steps)

    def __setstate__(self, state: dict) -> None:
        """A list pickled before the grains' own skins (a kept equilibrium or a checkpoint
        of an older version) has one skin."""
        state.setdefault("fast_skin", 1.0)
        state.setdefault("fast_skin_steps", FAST_SKIN_STEPS)
        self.__dict__.update(state)

    def rebuild(self, particles: ParticleState, contacts: ContactState, facet_walls, block,
                old_ids: np.ndarray | None = None, planes=None, dt: float = 0.0) -> None:
        """Re-sort the grains and rebuild every list, carrying the histories. ``old_ids``:
        the ids of the rows the lists refer to, where grains came or went since they were
        built (their ``plane_shear`` already follows the new rows); the histories are then
        carried by ids, and those of grains that went are dropped. ``planes``: (points,
        unit normals) of the planes [m], (n_planes, 3) each, whose grains within reach are
        marked (:attr:`~rockimpact.state.ContactState.plane_near`); without them every
        grain is. ``dt``: the time step [s], for the fast grains' skins (none without it)."""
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

        widening = self._skin_widening(particles.velocity, dt)
        widest = (particles.radius if widening is None else particles.radius + widening).max()
        grid = CellGrid(particles.position, 2.0 * widest + self.skin)
        order, cell_start = k.cell_sort(particles.position, grid.lo, grid.inv_cell, grid.dims)
        particles.permute(order)
        if widening is not None:
            widening = np.take(widening, order)
        if contacts.plane_shear.shape[0] == len(particles):
            contacts.plane_shear[...] = np.take(contacts.plane_shear, order, axis=0)
        pos, radius, ids = particles.position, particles.radius, particles.ids
        # a grain's reach: its radius and its widening (the radius alone where none, so
        # that one skin lists the same pairs to the last bit)
        reach = radius if widening is None else radius + widening
        contacts.skin_widening = widening
        contacts.skin_weight = (None if widening is None else
                                (0.5 * self.skin / (0.5 * self.skin + widening)) ** 2)

        offsets, partners = k.build_pairs(pos, reach, cell_start, grid.lo, grid.inv_cell,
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
        contacts.plane_near = (planes_within_reach(pos, reach, *planes, self.skin,
                                                   contacts.plane_shear)
                               if planes is not None
                               and contacts.plane_shear.shape[0] == len(particles) else None)

        new_facets = []
        for w_index, wall in enumerate(facet_walls):
            grain, facet = k.facet_candidates(pos, reach, cell_start, grid.lo, grid.inv_cell,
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

    def _skin_widening(self, velocity: np.ndarray, dt: float) -> np.ndarray | None:
        """e_i = h_i - h [m] of every grain at its speed now (module docstring, step 1);
        None where every grain has the common half-skin h."""
        if not (self.fast_skin > 1.0 and dt > 0.0) or velocity.shape[0] == 0:
            return None
        half = 0.5 * self.skin
        speed = np.sqrt(velocity[:, 0] ** 2 + velocity[:, 1] ** 2 + velocity[:, 2] ** 2)
        own = np.clip(speed * (self.fast_skin_steps * dt), half, self.fast_skin * half)
        return own - half  # exactly 0 for the grains at the common half-skin

    def rebuild_block(self, particles: ParticleState, contacts: ContactState, block, old=None) -> None:
        """Candidate grains of the block: within R + r + 2 e + block_skin of its centre (a
        grain moves up to 2 h_i = 2 (h + e) between a block list and the next rebuild: the
        block's skin covers 2 h and the block's own half, Simulation's check)."""
        ids = particles.ids
        if old is None:
            old = (ids[contacts.block_grains], contacts.block_shear)
        # column by column: NumPy's reduction over the short axis of (n, 3) is several
        # times slower, and sums the three squares in the same order
        pos, centre = particles.position, block.position
        d2 = ((pos[:, 0] - centre[0]) ** 2 + (pos[:, 1] - centre[1]) ** 2
              + (pos[:, 2] - centre[2]) ** 2)
        reach = block.radius + particles.radius + self.block_skin
        if contacts.skin_widening is not None and contacts.skin_widening.shape == reach.shape:
            reach = reach + 2.0 * contacts.skin_widening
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
