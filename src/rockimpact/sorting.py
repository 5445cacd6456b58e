"""Sorting helpers shared by the DEM and the far field: a counting sort by key, the CSR of a
transposed index (race-free gathers), and values carried from one set of keys to another
(contact histories across a rebuild). ``group_by_key`` is compiled by Numba;
``group_by_key_reference`` is its NumPy specification."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def group_by_key(keys, n_keys):
    """Counting sort of positions by key: the positions q with keys[q] == k are
    ``order[offsets[k]:offsets[k + 1]]``, ascending (CSR of a transposed index)."""
    offsets = np.zeros(n_keys + 1, dtype=np.int64)
    for q in range(keys.shape[0]):
        offsets[keys[q] + 1] += 1
    for k in range(n_keys):
        offsets[k + 1] += offsets[k]
    fill = offsets[:-1].copy()
    order = np.empty(keys.shape[0], dtype=np.int64)
    for q in range(keys.shape[0]):
        k = keys[q]
        order[fill[k]] = q
        fill[k] += 1
    return offsets, order


def group_by_key_reference(keys, n_keys):
    """NumPy twin of :func:`group_by_key`: a stable argsort and the counts' running sum."""
    order = np.argsort(keys, kind="stable").astype(np.int64)
    counts = np.bincount(keys, minlength=n_keys)
    return np.concatenate(([0], np.cumsum(counts))).astype(np.int64), order


def carry_history(old_keys: np.ndarray, old_values: np.ndarray, new_keys: np.ndarray) -> np.ndarray:
    """Values of ``old_values`` (k, 3) moved to the rows whose key is in ``new_keys``;
    rows with a new key start from zero."""
    out = np.zeros((new_keys.shape[0], 3))
    live = np.any(old_values != 0.0, axis=1)
    old_keys, old_values = old_keys[live], old_values[live]
    if old_keys.size == 0 or new_keys.size == 0:
        return out
    order = np.argsort(old_keys)
    sorted_keys = old_keys[order]
    where = np.clip(np.searchsorted(sorted_keys, new_keys), 0, sorted_keys.size - 1)
    hit = sorted_keys[where] == new_keys
    out[hit] = old_values[order[where[hit]]]
    return out
