"""NumPy twin of :mod:`rockimpact.dem.kernels.search`: the cell sort, the pair list by a
k-d tree, its transposed index, and the grain-facet candidates by brute force."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ...sorting import carry_history, group_by_key_reference
from .facets import closest_on_triangle


def _cells(pos, lo, inv_cell, dims):
    ijk = np.clip(((pos - lo) * inv_cell).astype(np.int64), 0, np.asarray(dims) - 1)
    return ijk, (ijk[:, 2] * dims[1] + ijk[:, 1]) * dims[0] + ijk[:, 0]


def cell_sort(pos, lo, inv_cell, dims):
    _, cell = _cells(pos, lo, inv_cell, dims)
    order = np.argsort(cell, kind="stable")
    counts = np.bincount(cell, minlength=int(np.prod(dims)))
    return order, np.concatenate(([0], np.cumsum(counts))).astype(np.int64)


def build_pairs(pos, radius, cell_start, lo, inv_cell, dims, skin, capacity=0):
    """All pairs (i < j) with |x_j - x_i| < r_i + r_j + skin, by a k-d tree (``capacity``,
    the compiled kernel's hint, changes nothing here)."""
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


def carry_pair_history(old_offsets, old_partners, old_shear, order, offsets, partners):
    """The tangential springs of the new half list, carried from the old one by pair: new
    row k was old row ``order[k]``; a pair keeps its spring when the same two grains were a
    pair before, and starts from zero otherwise. A spring is the row grain's displacement
    relative to its partner's: it is negated where the old row grain is the new partner.
    Returns the springs (M, 3) and whether each is not zero (M,) uint8."""
    n = offsets.shape[0] - 1
    old_rows = np.repeat(np.arange(n), np.diff(old_offsets))
    new_rows = np.repeat(np.arange(n), np.diff(offsets))
    # both lists keyed by the old row numbers of their two grains
    old_keys = np.minimum(old_rows, old_partners) * n + np.maximum(old_rows, old_partners)
    a, b = order[new_rows], order[partners]
    new_keys = np.minimum(a, b) * n + np.maximum(a, b)
    # the old list's row grain is the pair's lower old row: the roles swapped where a > b
    swapped = a > b
    out = carry_history(old_keys, old_shear, new_keys)
    out[swapped] = -out[swapped]
    return out, np.any(out != 0.0, axis=1).astype(np.uint8)


def transpose_pairs(offsets, partners):
    """For each grain j, the pairs whose partner is j (CSR), ascending."""
    return group_by_key_reference(partners, offsets.shape[0] - 1)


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
