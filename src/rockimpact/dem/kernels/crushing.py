"""Numba kernels of the breakage criterion (:mod:`rockimpact.dem.crushing`): every grain's
largest contact loading against its own strength, (sigma_F / sigma_lim)^2 =
(delta / R*) / threshold, with threshold = (3 pi sigma_lim / (4 E*))^2 per grain and kind of
partner (another grain, or a rigid body: planes, the block, facets). Two passes over the
pair list (each pair's delta/R*, then each grain's largest over its rows and its transposed
rows), so that no two threads write one grain."""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from ...jit import kernel
from .facets import facet_contacts


@kernel(parallel=True)
def pair_stress_ratio(pos, radius, offsets, partners, active, t_offsets, t_pairs,
                      threshold_grain, ratio):
    """``ratio`` (n,) = the largest delta/R* of each grain's pair contacts over its
    ``threshold_grain`` [-] (0 for a grain that touches no other). Pairs the force kernel
    found apart (``active`` 0) are skipped: the criterion reads the forces' state."""
    n = pos.shape[0]
    load = np.empty(partners.shape[0])
    row_max = np.empty(n)
    for i in prange(n):
        top = 0.0
        for p in range(offsets[i], offsets[i + 1]):
            load[p] = 0.0
            if active[p] != 1:
                continue
            j = partners[p]
            dx = pos[j, 0] - pos[i, 0]
            dy = pos[j, 1] - pos[i, 1]
            dz = pos[j, 2] - pos[i, 2]
            delta = radius[i] + radius[j] - math.sqrt(dx * dx + dy * dy + dz * dz)
            if delta > 0.0:
                q = delta * (radius[i] + radius[j]) / (radius[i] * radius[j])
                load[p] = q
                top = max(top, q)
        row_max[i] = top
    for j in prange(n):
        top = row_max[j]
        for t in range(t_offsets[j], t_offsets[j + 1]):
            top = max(top, load[t_pairs[t]])
        ratio[j] = top / threshold_grain[j]


@kernel(parallel=True)
def plane_stress_ratio(pos, radius, plane_point, plane_normal, threshold_rigid, ratio):
    """Raise ``ratio`` to each grain's loading against the planes, (delta / r) /
    ``threshold_rigid`` [-]."""
    for i in prange(pos.shape[0]):
        top = ratio[i]
        for w in range(plane_point.shape[0]):
            dist = 0.0
            for k in range(3):
                dist += (pos[i, k] - plane_point[w, k]) * plane_normal[w, k]
            delta = radius[i] - dist
            if delta > 0.0:
                top = max(top, delta / radius[i] / threshold_rigid[i])
        ratio[i] = top


@kernel()
def sphere_stress_ratio(pos, radius, grains, centre, sphere_radius, threshold_rigid, ratio):
    """Raise ``ratio`` of the candidate ``grains`` to their loading against a rigid sphere
    (the block) of ``centre`` [m] and ``sphere_radius`` [m]."""
    for c in range(grains.shape[0]):
        i = grains[c]
        dx = pos[i, 0] - centre[0]
        dy = pos[i, 1] - centre[1]
        dz = pos[i, 2] - centre[2]
        delta = radius[i] + sphere_radius - math.sqrt(dx * dx + dy * dy + dz * dz)
        if delta > 0.0:
            r_eff = radius[i] * sphere_radius / (radius[i] + sphere_radius)
            ratio[i] = max(ratio[i], delta / r_eff / threshold_rigid[i])


@kernel()
def facet_stress_ratio(pos, radius, cand_grain, cand_facet, vertices, triangles,
                       threshold_rigid, ratio):
    """Raise ``ratio`` of the grains touching a facet wall (its contacts as the force
    kernels count them) to their loading against it, (delta / r) / ``threshold_rigid``."""
    _, q, touch = facet_contacts(pos, radius, cand_grain, cand_facet, vertices, triangles)
    for c in range(cand_grain.shape[0]):
        if touch[c]:
            i = cand_grain[c]
            dx = q[c, 0] - pos[i, 0]
            dy = q[c, 1] - pos[i, 1]
            dz = q[c, 2] - pos[i, 2]
            delta = radius[i] - math.sqrt(dx * dx + dy * dy + dz * dz)
            ratio[i] = max(ratio[i], delta / radius[i] / threshold_rigid[i])
