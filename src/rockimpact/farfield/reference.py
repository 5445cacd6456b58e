"""NumPy reference of :mod:`rockimpact.farfield.kernels` (same names and signatures)."""

from __future__ import annotations

import numpy as np

from ..sorting import group_by_key_reference as group_by_key


def transpose_dofs(dofs, n_dofs):
    return group_by_key(dofs.ravel(), n_dofs)


def internal_force(u, dofs, group, matrices_t, t_offsets, t_slots, fe, f):
    """f = K u: fe = K_e u_e per element (``matrices_t`` = K_e^T), summed at each dof."""
    fe[...] = np.einsum("eba,eb->ea", matrices_t[group], u[dofs])
    f[...] = np.bincount(dofs.ravel(), fe.ravel(), minlength=f.shape[0])
