"""NumPy twin of :mod:`rockimpact.dem.kernels.crushing`: each grain's largest contact
loading against its strength, (sigma_F / sigma_lim)^2 = (delta / R*) / threshold, where a
contact's mean Hertz pressure is sigma_F = 4 E* / (3 pi) sqrt(delta / R*) and
threshold = (3 pi sigma_lim / (4 E*))^2 (:mod:`rockimpact.dem.crushing.strength`)."""

from __future__ import annotations

import numpy as np

from .facets import facet_geometry


def pair_stress_ratio(pos, radius, offsets, partners, active, t_offsets, t_pairs,
                      threshold_grain, ratio):
    """``ratio`` = each grain's largest delta/R* over its grain contacts (the pairs the force
    kernel found touching, ``active`` 1), over its ``threshold_grain``."""
    rows = np.repeat(np.arange(pos.shape[0]), np.diff(offsets))
    ri, rj = radius[rows], radius[partners]
    delta = ri + rj - np.linalg.norm(pos[partners] - pos[rows], axis=1)
    load = np.where((delta > 0.0) & (active == 1), delta * (ri + rj) / (ri * rj), 0.0)
    top = np.zeros(pos.shape[0])
    np.maximum.at(top, rows, load)  # both grains of a pair see its delta/R*
    np.maximum.at(top, partners, load)
    ratio[...] = top / threshold_grain


def plane_stress_ratio(pos, radius, plane_point, plane_normal, threshold_rigid, ratio):
    """``ratio`` raised to the loading against each plane, (delta / r) / threshold."""
    for point, normal in zip(plane_point, plane_normal):
        delta = radius - (pos - point) @ normal
        ratio[...] = np.maximum(ratio, np.where(delta > 0.0, delta / radius, 0.0)
                                / threshold_rigid)


def sphere_stress_ratio(pos, radius, grains, centre, sphere_radius, threshold_rigid, ratio):
    """``ratio`` of ``grains`` raised to their loading against a rigid sphere."""
    r = radius[grains]
    delta = r + sphere_radius - np.linalg.norm(pos[grains] - centre, axis=1)
    load = np.where(delta > 0.0, delta * (r + sphere_radius) / (r * sphere_radius), 0.0)
    np.maximum.at(ratio, grains, load / threshold_rigid[grains])


def facet_stress_ratio(pos, radius, cand_grain, cand_facet, vertices, triangles,
                       threshold_rigid, ratio):
    """``ratio`` raised to the loading against a facet wall's contacts."""
    _, _, _, d, touching = facet_geometry(pos, radius, cand_grain, cand_facet, vertices,
                                          triangles)
    g = cand_grain[touching]
    np.maximum.at(ratio, g, (radius[g] - d[touching]) / radius[g] / threshold_rigid[g])
