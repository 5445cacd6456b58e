"""Numba kernels of the far field: the internal force K u element by element.

Race-free like the DEM's: each element's force vector is written by its own iteration,
then every dof gathers its share through a transposed index. The NumPy twin of each kernel
is in :mod:`rockimpact.farfield.reference`.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import prange

from ..sorting import group_by_key

_opts = dict(cache=True, error_model="numpy", fastmath={"contract"})


def transpose_dofs(dofs, n_dofs):
    """For each global dof, the flat slots e * nd + l of the elements that hold it."""
    return group_by_key(np.ascontiguousarray(dofs).ravel(), n_dofs)


@numba.njit(parallel=True, **_opts)
def internal_force(u, dofs, group, matrices_t, t_offsets, t_slots, fe, f):
    """f = K u [N], element by element: fe[e] = K_e u_e, then f[d] = sum of its slots.
    ``matrices_t`` holds each element matrix transposed, K_e^T (ng, nd, nd)."""
    ne, nd = dofs.shape
    for e in prange(ne):
        kt = matrices_t[group[e]]
        for a in range(nd):
            fe[e, a] = 0.0
        # column by column: each nodal displacement is fetched once (not once per row), the
        # column K_e[:, b] is the contiguous row b of K_e^T, and every row still sums its
        # terms in the order b = 0, 1, ...
        for b in range(nd):
            ub = u[dofs[e, b]]
            for a in range(nd):
                fe[e, a] += kt[b, a] * ub
    flat = fe.ravel()
    for d in prange(f.shape[0]):
        acc = 0.0
        for q in range(t_offsets[d], t_offsets[d + 1]):
            acc += flat[t_slots[q]]
        f[d] = acc
