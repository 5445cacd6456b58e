"""BIMPAM as an impact law for trajectory codes: incoming velocity in, outgoing velocity,
spin, peak force, penetration and duration out."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from .bimpam import BIMPAM


@dataclass
class ImpactOutcome:
    """What a trajectory code needs from one impact (arrays for many impacts).

    Attributes
    ----------
    velocity_out : (2,) or (n, 2) array
        Velocity (v_x, v_z) at separation [m/s] (zero when the block came to rest).
    spin_out : float or (n,) array
        Spin about +y at separation [rad/s].
    peak_force : float or (n,) array
        Largest normal force of the soil on the block [N].
    penetration : float or (n,) array
        Largest vertical penetration of the block's centre u_z,max [m].
    duration : float or (n,) array
        Contact duration [s].
    ended : str or (n,) array
        "separation", "rest" or "time_limit".
    """

    velocity_out: np.ndarray
    spin_out: np.ndarray
    peak_force: np.ndarray
    penetration: np.ndarray
    duration: np.ndarray
    ended: np.ndarray


def impact_law(velocity_in, spin_in=0.0, slope: float = 0.0,
               model: BIMPAM | None = None) -> ImpactOutcome:
    """The outcome of the block arriving with ``velocity_in`` = (v_x, v_z) [m/s] (global
    frame, z up; shape (2,) or (n, 2)) and ``spin_in`` [rad/s] on a stratum inclined by
    ``slope`` [rad] (descending towards +x). ``model`` holds block, parameters and
    options (default: the seed paper's block and Table 4). Blocks moving towards -x are
    solved as mirror images on a horizontal stratum."""
    model = model or BIMPAM()
    v = np.asarray(velocity_in, dtype=float)
    single = v.ndim == 1
    v = np.atleast_2d(v)
    if v.shape[1] != 2 or not np.isfinite(v).all():
        raise ParameterError(f"velocity_in must be finite (v_x, v_z) pairs [m/s], got shape {v.shape}")
    ca, sa = math.cos(slope), math.sin(slope)
    w_n = v[:, 0] * sa + v[:, 1] * ca          # along the outward normal
    w_t = v[:, 0] * ca - v[:, 1] * sa          # down-slope
    w_t[np.abs(w_t) < 1e-12 * np.hypot(w_n, w_t)] = 0.0  # rounding of a normal impact
    if (w_n >= 0).any():
        i = int(np.flatnonzero(w_n >= 0)[0])
        raise ParameterError(f"impact {i}: the block must move into the stratum, got a normal "
                             f"velocity of {w_n[i]:g} m/s (outward positive)")
    mirror = (w_t < 0) & (slope == 0.0)
    if (w_t < 0).any() and slope != 0.0:
        raise ParameterError("on a slope the block must move down-slope (+x); mirror the "
                             "scene for up-slope impacts")
    speed = np.hypot(w_n, w_t)
    theta0 = np.arctan2(np.abs(w_t), -w_n)
    spin = np.where(mirror, -1.0, 1.0) * np.broadcast_to(np.asarray(spin_in, float), speed.shape)
    out = model.solve_many(speed, theta0, spin, slope)
    sign = np.where(mirror, -1.0, 1.0)
    vel = np.stack([sign * out["v_x_final"], out["v_z_final"]], axis=1)
    res = ImpactOutcome(vel, sign * out["spin_final"], out["V_peak"], out["u_z_max"],
                        out["contact_duration"], out["ended"])
    if single:
        res = ImpactOutcome(vel[0], float(res.spin_out[0]), float(res.peak_force[0]),
                            float(res.penetration[0]), float(res.duration[0]), str(res.ended[0]))
    return res
