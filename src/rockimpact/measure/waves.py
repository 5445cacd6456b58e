"""P-wave speed of a DEM specimen by time of flight, and the stiffness that gives a target
speed (the source paper calibrates K_n/D50 on the measured 250-300 m/s).

The specimen stands on a triangulated floor. The floor pushes up with a small half-sine
velocity pulse (amplitude ``amplitude`` [m/s], duration ``duration`` [s]); the mean vertical
velocity of the grains in two thin horizontal slabs is recorded, and the speed is the slabs'
distance over the time between their velocity peaks (each located to a fraction of a step
by a parabola). With linear contacts the small-strain wave speed scales as sqrt(k_n), so
the K_n/D50 of a target speed follows from one measurement; a second (rarely a third)
corrects for the pulse's dispersion.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..dem.walls import FacetWall
from ..errors import ParameterError, check_positive
from ..simulation import Simulation
from ..triggers import At


@dataclass
class WaveSpeed:
    """A time-of-flight measurement.

    Attributes: speed [m/s], arrival times at the two slabs [s], slab heights [m],
    peak slab velocities [m/s].
    """

    speed: float
    arrivals: tuple
    heights: tuple
    peaks: tuple


def _peak_time(t, v):
    k = int(np.argmax(v))
    if 0 < k < len(v) - 1:
        y0, y1, y2 = v[k - 1:k + 2]
        den = y0 - 2 * y1 + y2
        if den != 0:
            return t[k] + 0.5 * (y0 - y2) / den * (t[k + 1] - t[k])
    return t[k]


def signal_speed_bound(law, particles) -> float:
    """An upper bound of the speed of a wave in the grains [m/s]: d_min / t_c, t_c the law's
    critical step of the lightest grain (:func:`~rockimpact.dem.checks.time_step_limits`).
    Under the linear law every grain chain carries long waves at d sqrt(k_n / m) whatever
    the grains' size (k_n grows as d, m as d^3), sqrt(2) times below the bound (t_c is set
    by the wall contact, twice as stiff): 357 m/s under the paper's law (K_n/D = 90 MPa),
    whose strata carry P waves at 190-200 m/s (docs/strata.rst). Under Hertz-Mindlin, t_c
    is the Rayleigh time, and the bound 0.6 of the solid's shear-wave speed."""
    from ..dem.checks import time_step_limits

    t_c = time_step_limits(law, particles)["lightest grain"]
    return 2.0 * float(particles.radius.min()) / t_c


def p_wave_speed(particles, law, planes, heights=(0.5, 1.5), slab: float = 0.1,
                 amplitude: float = 0.05, duration: float = 2e-3, settle: float = 0.02,
                 settle_restitution: float | None = None, backend: str = "numba") -> WaveSpeed:
    """Time of flight of a floor pulse through a settled specimen.

    ``planes`` are the specimen's walls; the floor among them (normal +z through z = 0) is
    replaced by a triangulated floor that moves. ``heights`` [m] are the centres of the two
    sensor slabs of thickness ``slab`` [m]. ``settle`` [s] lets the specimen relax under
    ``law`` first (with dashpots of restitution ``settle_restitution`` if given, removed
    before the pulse), so that its contacts carry the weight at this stiffness.
    """
    check_positive("amplitude", amplitude, "m/s")
    check_positive("duration", duration, "s")
    floor = [p for p in planes if np.allclose(p.normal, (0, 0, 1)) and abs(p.point[2]) < 1e-12]
    if len(floor) != 1:
        raise ParameterError("the specimen needs one floor plane (normal +z at z = 0)")
    others = [p for p in planes if p is not floor[0]]
    lo, hi = particles.position.min(axis=0), particles.position.max(axis=0)
    margin = 2.0 * float(particles.radius.max())
    wall = FacetWall.rectangle((lo[0] - margin, lo[1] - margin, 0.0), (hi[0] - lo[0] + 2 * margin, 0, 0),
                               (0, hi[1] - lo[1] + 2 * margin, 0))
    settle_law = law if settle_restitution is None else law.replace(restitution=settle_restitution)
    sim = Simulation(particles, settle_law, planes=others, facet_walls=[wall], backend=backend,
                     max_initial_overlap=0.2)
    if settle > 0:
        sim.run(until=At(seconds=sim.time + settle))
    sim.law = law
    z = sim.particles.position[:, 2]
    if not (0 < heights[0] < heights[1] < z.max()):
        raise ParameterError(f"sensor heights {heights} m must lie inside the specimen "
                             f"(0, {z.max():.3g}) m")
    for h in heights:
        if not np.any(np.abs(z - h) < 0.5 * slab):
            raise ParameterError(f"the sensor slab at {h:g} m ({slab:g} m thick) holds no grain")
    t0 = sim.time
    travel = heights[1] / 50.0  # generous: slower than any granular P wave of interest
    # the pulse cannot reach the upper slab sooner than this after the lower one: what
    # moves it before is noise (the packing's own settling), not the pulse
    earliest = (heights[1] - heights[0]) / signal_speed_bound(law, sim.particles)
    record = np.zeros((int(math.ceil((duration + travel) / sim.dt)) + 2, 3))
    n = 0
    while sim.time - t0 < duration + travel and n < len(record):
        tau = sim.time - t0
        wall.vertex_velocity[:, 2] = amplitude * math.sin(math.pi * tau / duration) ** 2 if tau < duration else 0.0
        sim.run(until=At(step=sim.step + 1))
        p = sim.particles
        zc = p.position[:, 2]
        s1 = np.abs(zc - heights[0]) < 0.5 * slab
        s2 = np.abs(zc - heights[1]) < 0.5 * slab
        record[n] = (sim.time - t0, np.mean(p.velocity[s1, 2]), np.mean(p.velocity[s2, 2]))
        n += 1
        if tau > duration and pulse_passed(*record[:n].T, earliest, amplitude):
            break
    a1, a2, peaks = arrivals(*record[:n].T, earliest)
    return WaveSpeed((heights[1] - heights[0]) / (a2 - a1), (a1, a2), tuple(heights), peaks)


def _window(times, lower, earliest: float) -> int:
    """The first sample at which the pulse may have reached the upper slab: ``earliest``
    [s] after the lower slab's peak."""
    return int(np.searchsorted(times, times[int(np.argmax(lower))] + earliest))


def pulse_passed(times, lower, upper, earliest: float, amplitude: float) -> bool:
    """Whether the record (mean velocities ``lower`` and ``upper`` of the slabs [m/s] at
    ``times`` [s]) holds the pulse's passage of both slabs: a peak of the lower slab above
    a fifth of the floor's ``amplitude`` [m/s] (clear of the noise), and after it, from
    ``earliest`` [s] on, a peak of the upper slab above a fifth of it, which its velocity
    rose to inside that window and has since fallen below half of."""
    peak1 = lower.max()
    if not peak1 > 0.2 * amplitude:
        return False
    v2 = upper[_window(times, lower, earliest):]
    if v2.size < 3:
        return False
    k2 = int(np.argmax(v2))
    return 0 < k2 and v2[k2] > 0.2 * peak1 and v2[-1] < 0.5 * v2[k2]


def arrivals(times, lower, upper, earliest: float):
    """The pulse's arrival times at the two slabs [s], and its peak velocities there [m/s],
    from their mean velocities ``lower`` and ``upper`` [m/s] at ``times`` [s]: the lower
    slab's peak, then the upper slab's from ``earliest`` [s] after it on (what the upper
    slab does before is not the pulse), each located to a fraction of a step by a
    parabola. Raises a :class:`ParameterError` if the upper slab has no peak in that window
    (its velocity falls from the window's start on, or still rises at the record's end)."""
    a1 = _peak_time(times, lower)
    window = _window(times, lower, earliest)
    t2, v2 = times[window:], upper[window:]
    if v2.size < 3 or int(np.argmax(v2)) in (0, v2.size - 1):
        raise ParameterError(
            f"no pulse arrival was detected at the upper slab: no peak from "
            f"{times[int(np.argmax(lower))] + earliest:.4g} s (the fastest wave the grains "
            f"carry) to the record's end at {times[-1]:.4g} s")
    return a1, _peak_time(t2, v2), (float(lower.max()), float(v2.max()))


def calibrate_stiffness(particles, law, planes, target_speed: float, tolerance: float = 0.01,
                        max_runs: int = 4, **kwargs):
    """The K_n/D of ``law`` that gives ``target_speed`` [m/s] within ``tolerance``: scale
    k_n by (target / measured)^2 (exact for a non-dispersive medium) and measure again until
    the speed is reached (the pulse's dispersion changes a little with the stiffness).

    Returns (calibrated law, its WaveSpeed, the WaveSpeed at the original law).
    """
    check_positive("target_speed", target_speed, "m/s")
    if law.kn_over_d is None:
        raise ParameterError("calibration needs a size-scaled law (kn_over_d [Pa])")
    first = measured = p_wave_speed(particles.copy(), law, planes, **kwargs)
    current = law
    for _ in range(max_runs - 1):
        current = current.replace(kn_over_d=current.kn_over_d * (target_speed / measured.speed) ** 2)
        measured = p_wave_speed(particles.copy(), current, planes, **kwargs)
        if abs(measured.speed - target_speed) <= tolerance * target_speed:
            return current, measured, first
    raise ParameterError(f"no K_n/D reached {target_speed:g} m/s within {tolerance:.0%} in "
                         f"{max_runs} measurements; last: {measured.speed:.4g} m/s at "
                         f"K_n/D = {current.kn_over_d:.4g} Pa")
