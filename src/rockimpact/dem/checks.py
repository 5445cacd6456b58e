"""Checks made once, before a run: the time step against the critical one, and the
overlaps of the starting state. Each error names the quantity, its value and its unit."""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError, TimeStepError, check_positive
from .reference.facets import facet_geometry


def critical_time_step(law, particles, far_field=None, subcycle: int = 1) -> tuple[float, str]:
    """The smallest of the contact law's critical step for the lightest grain and the far
    field's stable step over its ``subcycle`` (it steps k dt at a time) [s], and which it is."""
    p = particles
    candidates = []
    if len(p):
        i = int(np.argmin(p.mass))
        candidates.append((law.critical_time_step(float(p.radius[i]), float(p.mass[i])),
                           "lightest grain"))
    if far_field is not None:
        # the exact step costs a global eigenvalue solve: skip it where the cheap bound
        # shows that the far field cannot set the step
        bound = far_field.stable_time_step_bound() / subcycle
        if not candidates or bound < candidates[0][0]:
            bound = far_field.stable_time_step() / subcycle
        candidates.append((bound, "far field"))
    if not candidates:
        raise ParameterError("a simulation needs grains or a far field")
    dt, reason = min(candidates)
    return float(dt), reason


def time_step(dt: float | None, safety: float, critical: float, reason: str,
              allow_supercritical: bool) -> float:
    """``dt`` [s], or ``safety`` x the ``critical`` step; a step above the critical one is
    refused unless ``allow_supercritical`` (stability studies)."""
    given = dt is not None
    if not given:
        check_positive("safety", safety, "-")
        dt = safety * critical
    check_positive("dt", dt, "s")
    if dt > critical and not allow_supercritical:
        asked = "" if given else f"safety = {safety:g} [-] gives "
        fix = f"dt <= {critical:.4g} s" if given else "safety <= 1"
        raise TimeStepError(f"{asked}dt = {dt:.4g} s, which exceeds the critical time step "
                            f"{critical:.4g} s ({reason}); use {fix}")
    return float(dt)


def check_initial_overlap(particles, contacts, block, planes, walls, limit: float) -> None:
    """Refuse a start where a grain overlaps the block, a plane, a facet wall or another
    grain by more than ``limit`` of its (the smaller) radius [-]."""
    p, c, b = particles, contacts, block
    if b is not None and c.block_grains.size:
        g = c.block_grains
        over = p.radius[g] + b.radius - np.linalg.norm(p.position[g] - b.position, axis=1)
        worst = int(np.argmax(over / p.radius[g]))
        if over[worst] > limit * p.radius[g][worst]:
            raise ParameterError(
                f"the block overlaps grain {p.ids[g[worst]]} by {over[worst]:.4g} m = "
                f"{over[worst] / p.radius[g][worst]:.3g} of its radius at the start "
                f"(max_initial_overlap = {limit:g} [-])")
    for k, plane in enumerate(planes):
        dist = (p.position - plane.point) @ plane.normal
        worst = int(np.argmin(dist / p.radius)) if len(p) else 0
        if len(p) and dist[worst] < (1.0 - limit) * p.radius[worst]:
            raise ParameterError(
                f"grain {p.ids[worst]} starts {'behind' if dist[worst] < 0 else 'into'} "
                f"plane {k}: its centre is {dist[worst]:.4g} m from it, radius "
                f"{p.radius[worst]:.4g} m (max_initial_overlap = {limit:g} [-])")
    for k, (wall, fc) in enumerate(zip(walls, c.facets)):
        if fc.grain.size:
            _, _, _, d, touching = facet_geometry(p.position, p.radius, fc.grain, fc.facet,
                                                  wall.vertices, wall.triangles)
            over = np.where(touching, p.radius[fc.grain] - d, 0.0) / p.radius[fc.grain]
            worst = int(np.argmax(over))
            if over[worst] > limit:
                raise ParameterError(
                    f"grain {p.ids[fc.grain[worst]]} overlaps facet wall {k} by "
                    f"{over[worst]:.3g} of its radius at the start "
                    f"(max_initial_overlap = {limit:g} [-])")
    if c.n_pairs == 0:
        return
    rows = c.pair_rows()
    d = np.linalg.norm(p.position[c.partners] - p.position[rows], axis=1)
    r_small = np.minimum(p.radius[rows], p.radius[c.partners])
    ratio = (p.radius[rows] + p.radius[c.partners] - d) / r_small
    worst = int(np.argmax(ratio))
    if ratio[worst] > limit:
        raise ParameterError(
            f"grains {p.ids[rows[worst]]} and {p.ids[c.partners[worst]]} overlap by "
            f"{ratio[worst] * r_small[worst]:.4g} m = {ratio[worst]:.3g} of the smaller "
            f"radius at the start (max_initial_overlap = {limit:g} [-])")
