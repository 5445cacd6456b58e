"""Numba kernels of the neighbour search: the cell sort, the half Verlet list of grain
pairs with its transposed index, and the grain-facet candidates (the policy that calls them
is :mod:`rockimpact.dem.neighbours`)."""

from __future__ import annotations

import numba
import numpy as np
from numba import prange

from ...jit import DEM_OPTIONS as _opts
from ...jit import kernel
from ...sorting import group_by_key
from .facets import closest_on_triangle


@numba.njit(**_opts)
def cell_sort(pos, lo, inv_cell, dims):
    """Counting sort of grains by cell (z-major, then y, then x; stable).

    Returns ``order`` (new row k is old row order[k]) and ``cell_start`` (ncell + 1,) for
    the sorted rows.
    """
    n = pos.shape[0]
    nx, ny, nz = dims[0], dims[1], dims[2]
    cell = np.empty(n, dtype=np.int64)
    counts = np.zeros(nx * ny * nz + 1, dtype=np.int64)
    for i in range(n):
        ix = min(max(int((pos[i, 0] - lo[0]) * inv_cell), 0), nx - 1)
        iy = min(max(int((pos[i, 1] - lo[1]) * inv_cell), 0), ny - 1)
        iz = min(max(int((pos[i, 2] - lo[2]) * inv_cell), 0), nz - 1)
        c = (iz * ny + iy) * nx + ix
        cell[i] = c
        counts[c + 1] += 1
    for c in range(nx * ny * nz):
        counts[c + 1] += counts[c]
    cell_start = counts.copy()
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        c = cell[i]
        order[counts[c]] = i
        counts[c] += 1
    return order, cell_start


@numba.njit(inline="always", **_opts)
def _cell_coords(x, lo, inv_cell, n):
    return min(max(int((x - lo) * inv_cell), 0), n - 1)


#: Modes of :func:`_pair_pass`: count each row, fill the CSR rows, or fill rows of a fixed
#: capacity (counting them whole).
COUNT, FILL, CAPPED = 0, 1, 2


@numba.njit(parallel=True, **_opts)
def _pair_pass(pos, radius, cell_start, lo, inv_cell, dims, skin, offsets, partners, mode,
               capacity):
    n = pos.shape[0]
    nx, ny, nz = dims[0], dims[1], dims[2]
    for i in prange(n):
        ix = _cell_coords(pos[i, 0], lo[0], inv_cell, nx)
        iy = _cell_coords(pos[i, 1], lo[1], inv_cell, ny)
        iz = _cell_coords(pos[i, 2], lo[2], inv_cell, nz)
        count = 0
        slot = offsets[i] if mode == FILL else i * capacity
        for cz in range(max(iz - 1, 0), min(iz + 2, nz)):
            for cy in range(max(iy - 1, 0), min(iy + 2, ny)):
                for cx in range(max(ix - 1, 0), min(ix + 2, nx)):
                    c = (cz * ny + cy) * nx + cx
                    for j in range(max(cell_start[c], i + 1), cell_start[c + 1]):
                        cut = radius[i] + radius[j] + skin
                        dx = pos[j, 0] - pos[i, 0]
                        dy = pos[j, 1] - pos[i, 1]
                        dz = pos[j, 2] - pos[i, 2]
                        if dx * dx + dy * dy + dz * dz < cut * cut:
                            if mode == FILL or (mode == CAPPED and count < capacity):
                                partners[slot + count] = j
                            count += 1
        if mode != FILL:
            offsets[i + 1] = count


@numba.njit(parallel=True, **_opts)
def _compact(rows, capacity, offsets, partners):
    """The rows of capacity ``capacity`` (flat) packed into the CSR ``partners``."""
    for i in prange(offsets.shape[0] - 1):
        for k in range(offsets[i + 1] - offsets[i]):
            partners[offsets[i] + k] = rows[i * capacity + k]


def build_pairs(pos, radius, cell_start, lo, inv_cell, dims, skin, capacity=0):
    """Half Verlet list of the cell-sorted grains: pairs (i, j > i) closer than
    r_i + r_j + skin. Returns CSR ``offsets`` (n + 1,) and ``partners`` (M,), each row sorted.

    One pass over the cells fills rows of ``capacity`` pairs (a hint: the longest row of
    the last list, with a margin) and packs them; without one, or when a row is longer, a
    counting pass and a filling pass run instead. Either way the list is the same."""
    n = pos.shape[0]
    offsets = np.zeros(n + 1, dtype=np.int64)
    if capacity > 0:
        rows = np.empty(n * capacity, dtype=np.int64)
        _pair_pass(pos, radius, cell_start, lo, inv_cell, dims, skin, offsets, rows, CAPPED,
                   capacity)
        longest = offsets.max()
    else:
        rows, longest = np.empty(0, dtype=np.int64), 0
        _pair_pass(pos, radius, cell_start, lo, inv_cell, dims, skin, offsets, rows, COUNT, 0)
    np.cumsum(offsets, out=offsets)
    partners = np.empty(offsets[-1], dtype=np.int64)
    # each row comes out sorted: the cells are visited in ascending index and the grains
    # are sorted by cell, so j only grows along a row
    if capacity > 0 and longest <= capacity:
        _compact(rows, capacity, offsets, partners)
    else:
        _pair_pass(pos, radius, cell_start, lo, inv_cell, dims, skin, offsets, partners, FILL,
                   0)
    return offsets, partners


@numba.njit(parallel=True, **_opts)
def carry_pair_history(old_offsets, old_partners, old_shear, order, offsets, partners):
    """The tangential springs of the new half list, carried from the old one: new row k
    was old row ``order[k]``, and a pair (a, b) of the old list sits in row min(a, b) with
    partner max(a, b) (rows sorted). A spring is the row grain's displacement relative to
    its partner's (:func:`~rockimpact.dem.kernels.forces.pair_forces`), so it changes sign
    where the re-sort swapped the two grains' roles (the old row grain is the new partner).
    Pairs that are new start from zero. Returns the springs (M, 3) and whether each is not
    zero (M,) uint8."""
    out = np.zeros((partners.shape[0], 3))
    live = np.zeros(partners.shape[0], dtype=np.uint8)
    n = offsets.shape[0] - 1
    for i in prange(n):
        ri = order[i]
        for p in range(offsets[i], offsets[i + 1]):
            rj = order[partners[p]]
            a, b = (ri, rj) if ri < rj else (rj, ri)
            sign = 1.0 if ri < rj else -1.0
            for q in range(old_offsets[a], old_offsets[a + 1]):
                if old_partners[q] == b:
                    out[p, 0] = sign * old_shear[q, 0]
                    out[p, 1] = sign * old_shear[q, 1]
                    out[p, 2] = sign * old_shear[q, 2]
                    live[p] = (out[p, 0] != 0.0) or (out[p, 1] != 0.0) or (out[p, 2] != 0.0)
                    break
                if old_partners[q] > b:
                    break
    return out, live


def transpose_pairs(offsets, partners):
    """Transposed index: for each grain j, the pairs p whose partner is j, ascending."""
    return group_by_key(partners, offsets.shape[0] - 1)


@kernel(parallel=True)
def _facet_pass(pos, radius, cell_start, lo, inv_cell, dims, vertices, triangles, skin,
                r_max, counts, out_grain, out_facet, fill):
    """Per triangle, in parallel: count its candidates into ``counts`` (not ``fill``), or
    write them from ``counts[t]`` on (``fill``: the counts' running sum)."""
    nx, ny = dims[0], dims[1]
    reach = r_max + skin
    for t in prange(triangles.shape[0]):
        a, b, c = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        lo_c = np.empty(3, dtype=np.int64)
        hi_c = np.empty(3, dtype=np.int64)
        for k in range(3):
            vmin = min(vertices[a, k], vertices[b, k], vertices[c, k]) - reach
            vmax = max(vertices[a, k], vertices[b, k], vertices[c, k]) + reach
            lo_c[k] = _cell_coords(vmin, lo[k], inv_cell, dims[k])
            hi_c[k] = _cell_coords(vmax, lo[k], inv_cell, dims[k])
        # the triangle's unit normal: a grain farther from its plane than r + skin is
        # farther from the triangle too (the closest point's test, 3 times the work, is
        # then skipped; the margin keeps round-off from dropping a candidate it keeps)
        ux, uy, uz = (vertices[b, 0] - vertices[a, 0], vertices[b, 1] - vertices[a, 1],
                      vertices[b, 2] - vertices[a, 2])
        vx, vy, vz = (vertices[c, 0] - vertices[a, 0], vertices[c, 1] - vertices[a, 1],
                      vertices[c, 2] - vertices[a, 2])
        nxx, nyy, nzz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
        norm = (nxx * nxx + nyy * nyy + nzz * nzz) ** 0.5
        # a sliver's rounded normal is not trusted: it goes without the pre-test
        sides = ((ux * ux + uy * uy + uz * uz) * (vx * vx + vy * vy + vz * vz)) ** 0.5
        if not norm > 1e-8 * sides:
            norm = 0.0
        if norm > 0.0:
            nxx, nyy, nzz = nxx / norm, nyy / norm, nzz / norm
        count = counts[t] if fill else 0
        for cz in range(lo_c[2], hi_c[2] + 1):
            for cy in range(lo_c[1], hi_c[1] + 1):
                for cx in range(lo_c[0], hi_c[0] + 1):
                    cell = (cz * ny + cy) * nx + cx
                    for i in range(cell_start[cell], cell_start[cell + 1]):
                        cut = radius[i] + skin
                        h = ((pos[i, 0] - vertices[a, 0]) * nxx + (pos[i, 1] - vertices[a, 1])
                             * nyy + (pos[i, 2] - vertices[a, 2]) * nzz)
                        if norm > 0.0 and abs(h) > cut * (1.0 + 1e-9) + 1e-12:
                            continue
                        u, v, w = closest_on_triangle(
                            pos[i, 0], pos[i, 1], pos[i, 2], vertices[a, 0], vertices[a, 1],
                            vertices[a, 2], vertices[b, 0], vertices[b, 1], vertices[b, 2],
                            vertices[c, 0], vertices[c, 1], vertices[c, 2])
                        d2 = 0.0
                        for k in range(3):
                            q = u * vertices[a, k] + v * vertices[b, k] + w * vertices[c, k]
                            d2 += (q - pos[i, k]) ** 2
                        if d2 < cut * cut:
                            if fill:
                                out_grain[count] = i
                                out_facet[count] = t
                            count += 1
        if not fill:
            counts[t] = count


def facet_candidates(pos, radius, cell_start, lo, inv_cell, dims, vertices, triangles, skin):
    """Grain-facet pairs closer than r + skin, sorted by grain then facet."""
    r_max = float(radius.max()) if radius.size else 0.0
    counts = np.zeros(triangles.shape[0], dtype=np.int64)
    empty = np.empty(0, dtype=np.int64)
    _facet_pass(pos, radius, cell_start, lo, inv_cell, dims, vertices, triangles, skin, r_max,
                counts, empty, empty, False)
    starts = np.concatenate((np.zeros(1, dtype=np.int64), np.cumsum(counts)))
    grain = np.empty(starts[-1], dtype=np.int64)
    facet = np.empty(starts[-1], dtype=np.int64)
    _facet_pass(pos, radius, cell_start, lo, inv_cell, dims, vertices, triangles, skin, r_max,
                starts[:-1].copy(), grain, facet, True)
    order = np.lexsort((facet, grain))
    return grain[order], facet[order]
