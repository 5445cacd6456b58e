"""Checks made once, before a run: the time step against the critical one, and the
overlaps of the starting state. Each error names the quantity, its value and its unit."""

from __future__ import annotations

import math

import numpy as np

from ..errors import ParameterError, TimeStepError, check_positive
from .reference.facets import facet_geometry


#: The densest packing of equal discs on a surface (hexagonal), pi / (2 sqrt 3) [-]: the
#: bound on the grains' shadows that can cover a surface at once
DISC_PACKING = math.pi / (2.0 * math.sqrt(3.0))


#: The fraction of the far field's stable step that the coupled step may reach [-]: the
#: grains on its interface add their springs to its nodes (``benchmarks/impact_stability.py``:
#: a demo impact subcycled to the far field's step closed its ledger within 5 % up to 0.92
#: of that step and broke at 1.0 on the paper's far field, at 1.2 on a 1 GPa one)
FAR_FIELD_MARGIN = 0.8


def contact_stiffness(law, r_eff: float, m_eff: float) -> float:
    """The stiffness [N/m] that the law's critical step implies for a contact of effective
    radius ``r_eff`` [m] and effective mass ``m_eff`` [kg]: m* / t_c(r*, m*)^2 (exactly
    k_n for the linear law without dashpots; Hertz's Rayleigh time gives the stiffness of a
    typical overlap)."""
    return m_eff / law.critical_time_step(r_eff, m_eff) ** 2


def time_step_limits(law, particles, block=None, far_field=None,
                     subcycle: int = 1) -> dict[str, float]:
    """The critical step of each component that can set it [s], by name.

    ``"lightest grain"``
        The law's t_c for the lightest grain against a rigid wall, the stiffest contact it
        has (planes, facet walls, the far field's interface; a grain pair is as stiff per
        unit of effective mass).
    ``"block and lightest grain"``
        The pair's t_c(R*, m*), R* = rR/(r + R), m* = mM/(m + M): a light block.
    ``"block on its grains"``
        sqrt(M / K), K the stiffness of every grain that can touch the block's hemisphere
        facing the motion: their shadows on it, of solid angle pi (r/(R + r))^2 each,
        cover at most :data:`DISC_PACKING` of its 2 pi (equal discs; a few per cent more
        for mixed sizes), each at its full normal stiffness along the motion. Evaluated at
        the smallest grain, where the stiffness per shadow is largest for a stiffness that
        grows more slowly than r^2. Derived for the linear law (k_n = 4 (K_n/D) R*); under
        Hertz-Mindlin the stiffness is the one its Rayleigh time implies at (R*, m*)
        (:func:`contact_stiffness`), an estimate, and its tangential springs (k_t/k_n near
        0.86) are not counted. Measured (linear law): the block's rows hold a margin of 4
        at least.
    ``"far field"``
        :data:`FAR_FIELD_MARGIN` of its stable step over its ``subcycle`` (it steps k dt
        at a time): of the exact one where it may set the step, else of its cheap lower
        bound. The grains' contacts on its interface stiffen its nodes a little: a
        subcycled impact broke at 1.0-1.2 of the far field's own stable step.

    The grains' rows follow the laws' convention (t_c = 1/omega of one contact, half its
    stable step: the margin a dense bed needs, ``benchmarks/dem_stability.py``); the far
    field's keeps the smaller margin above. ``benchmarks/impact_stability.py`` measures how
    far past each a coupled impact stays stable."""
    p = particles
    limits = {}
    if len(p):
        light = int(np.argmin(p.mass))
        r, m = float(p.radius[light]), float(p.mass[light])
        limits["lightest grain"] = law.critical_time_step(r, m)
        if block is not None:
            small = int(np.argmin(p.radius))
            r_small, m_small = float(p.radius[small]), float(p.mass[small])
            big_r, big_m = float(block.radius), float(block.mass)
            limits["block and lightest grain"] = law.critical_time_step(
                r * big_r / (r + big_r), m * big_m / (m + big_m))
            k = contact_stiffness(law, r_small * big_r / (r_small + big_r),
                                  m_small * big_m / (m_small + big_m))
            grains = 2.0 * DISC_PACKING * ((big_r + r_small) / r_small) ** 2
            limits["block on its grains"] = math.sqrt(big_m / (grains * k))
    if far_field is not None:
        # the exact step costs a global eigenvalue solve: skip it where the cheap bound
        # shows that the far field cannot set the step
        step = far_field.stable_time_step_bound()
        if not limits or FAR_FIELD_MARGIN * step / subcycle < min(limits.values()):
            step = far_field.stable_time_step()
        limits["far field"] = FAR_FIELD_MARGIN * step / subcycle
    limits = {name: float(dt) for name, dt in limits.items() if math.isfinite(dt)}
    if not limits:  # a rigid far field sets no step
        raise ParameterError("a simulation needs grains or a far field that sets a step")
    return limits


def critical_time_step(law, particles, far_field=None, subcycle: int = 1,
                       block=None) -> tuple[float, str]:
    """The smallest of :func:`time_step_limits` [s], and which component it is."""
    limits = time_step_limits(law, particles, block, far_field, subcycle)
    reason = min(limits, key=limits.get)
    return limits[reason], reason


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
