"""BIMPAM as an impact law for trajectory codes: incoming velocity in, outgoing velocity,
spin, peak force, penetration and duration out."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError, check_positive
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


#: The columns of :func:`impact_law_table`, with their units (a CSV header reads
#: "name [unit]"): what trajectory codes (RAMMS::ROCKFALL, Rockyfor3D, PlatRock) take as a
#: restitution model, normal and tangential to the stratum.
LAW_COLUMNS = (("speed_in", "m/s"), ("theta_in", "deg"), ("v_n_in", "m/s"), ("v_t_in", "m/s"),
               ("v_n_out", "m/s"), ("v_t_out", "m/s"), ("r_n", "-"), ("r_t", "-"),
               ("r_speed", "-"), ("spin_out", "rad/s"), ("peak_force", "N"),
               ("penetration", "m"), ("duration", "s"), ("ended", ""))


def impact_law_table(speeds, thetas_deg, slope: float = 0.0, spin_in: float = 0.0,
                     model: BIMPAM | None = None) -> list[dict]:
    """The impact law over incoming ``speeds`` [m/s] and inclinations ``thetas_deg`` from the
    stratum's normal [deg] (towards down-slope), on a stratum inclined by ``slope`` [rad]:
    one row per pair with the columns of :data:`LAW_COLUMNS`. n and t are the outward normal
    and the down-slope tangent; r_n = -v_n,out / v_n,in, r_t = v_t,out / v_t,in (undefined,
    NaN, for a normal impact), r_speed = ``|v_out| / |v_in|``."""
    speeds = np.asarray(speeds, dtype=float).ravel()
    thetas = np.asarray(thetas_deg, dtype=float).ravel()
    check_positive("speeds", speeds, "m/s")
    if not (np.isfinite(thetas).all() and ((thetas >= 0) & (thetas < 90)).all()):
        raise ParameterError(f"inclinations must lie in [0, 90) [deg], got {thetas.tolist()}")
    speed, theta = (a.ravel() for a in np.meshgrid(speeds, np.radians(thetas), indexing="ij"))
    n_in, t_in = -speed * np.cos(theta), speed * np.sin(theta)  # in the stratum's frame
    ca, sa = math.cos(slope), math.sin(slope)
    # global (x, z) of a velocity with normal part n and down-slope part t
    velocity = np.stack([t_in * ca + n_in * sa, -t_in * sa + n_in * ca], axis=1)
    out = impact_law(velocity, spin_in, slope, model)
    vx, vz = out.velocity_out[:, 0], out.velocity_out[:, 1]
    n_out, t_out = vx * sa + vz * ca, vx * ca - vz * sa
    with np.errstate(divide="ignore", invalid="ignore"):
        r_t = np.where(t_in != 0, t_out / t_in, np.nan)
    rows = []
    for k in range(len(speed)):
        rows.append({"speed_in": speed[k], "theta_in": math.degrees(theta[k]),
                     "v_n_in": n_in[k], "v_t_in": t_in[k], "v_n_out": n_out[k],
                     "v_t_out": t_out[k], "r_n": -n_out[k] / n_in[k], "r_t": r_t[k],
                     "r_speed": math.hypot(n_out[k], t_out[k]) / speed[k],
                     "spin_out": out.spin_out[k], "peak_force": out.peak_force[k],
                     "penetration": out.penetration[k], "duration": out.duration[k],
                     "ended": str(out.ended[k])})
    return rows


def write_law_csv(rows: list[dict], path):
    """Write :func:`impact_law_table` rows as CSV, the header naming each column's unit."""
    import csv
    from pathlib import Path

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow([f"{name} [{unit}]" if unit else name for name, unit in LAW_COLUMNS])
        for r in rows:
            w.writerow([r[name] if isinstance(r[name], str) else f"{float(r[name]):.6g}"
                        for name, _ in LAW_COLUMNS])
    return path
