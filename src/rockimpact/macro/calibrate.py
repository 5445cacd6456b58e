"""Fit BIMPAM parameters to a measured or computed impact history (seed paper Sect. 3.2:
gamma_v, c_v, Delta1 and Delta2 fitted on the H = 4.9 m vertical test)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from ..errors import ParameterError
from .bimpam import BIMPAM
from .parameters import BIMPAMParameters, G, Launch

#: The parameters the seed paper calibrated.
PAPER_FIT = ("gamma_v", "c_v", "Delta1", "Delta2")


@dataclass
class CalibrationResult:
    """A fit and its error.

    Attributes
    ----------
    parameters : BIMPAMParameters
        The fitted set (the others as given).
    rms_az : float
        Root-mean-square misfit of a_z [m/s2] over the target times.
    relative_error : float
        rms_az over the target's largest absolute a_z [-].
    rms_uz : float or None
        Misfit of u_z [m] when a target u_z was given.
    success : bool
        What scipy.optimize.least_squares reports.
    evaluations : int
        Model runs.
    message : str
        The optimiser's message.
    """

    parameters: BIMPAMParameters
    rms_az: float
    relative_error: float
    rms_uz: float | None
    success: bool
    evaluations: int
    message: str


def _history(model: BIMPAM, launch: Launch, t: np.ndarray):
    table = model.solve(launch).table
    ts = table["t"]
    az = np.interp(t, ts, table["az"], right=0.0)
    uz = np.interp(t, ts, -table["z"], right=-table["z"][-1])
    return az, uz


def calibrate(t, a_z, launch: Launch, model: BIMPAM | None = None, fit=PAPER_FIT, u_z=None,
              u_z_weight: float = 1.0, max_evaluations: int = 200) -> CalibrationResult:
    """Fit the parameters named in ``fit`` so that the model's a_z(t) [m/s2] (and, if
    given, the penetration u_z(t) [m], weighted by ``u_z_weight`` relative to a_z's peak
    over u_z's peak) matches the target at times ``t`` [s] for ``launch``.

    The parameters are fitted in log space (all of them are positive scales); the model's
    other parameters, block and options come from ``model`` (default: Table 4).
    """
    model = model or BIMPAM()
    t, a_z = np.asarray(t, float), np.asarray(a_z, float)
    if t.shape != a_z.shape or t.ndim != 1 or t.size < 4 or not np.isfinite(a_z).all():
        raise ParameterError("t [s] and a_z [m/s2] must be finite 1-D arrays of one length (>= 4)")
    names = tuple(fit)
    base = model.parameters
    for name in names:
        if not hasattr(base, name):
            raise ParameterError(f"unknown BIMPAM parameter {name!r}")
        if getattr(base, name) <= 0:
            raise ParameterError(f"cannot fit {name} = {getattr(base, name):g} in log space")
    a_scale = max(np.abs(a_z).max(), G)
    uz_target = None if u_z is None else np.asarray(u_z, float)
    if uz_target is not None and uz_target.shape != t.shape:
        raise ParameterError("u_z [m] must have the shape of t")
    u_scale = None if uz_target is None else max(np.abs(uz_target).max(), 1e-6)
    runs = [0]

    def params_of(x):
        return base.replace(**{n: float(np.exp(v)) for n, v in zip(names, x)})

    def residual(x):
        runs[0] += 1
        trial = BIMPAM(model.block, params_of(x), model.options, model.dt, model.t_max)
        az, uz = _history(trial, launch, t)
        r = (az - a_z) / a_scale
        if uz_target is not None:
            r = np.concatenate([r, u_z_weight * (uz - uz_target) / u_scale])
        return r

    x0 = np.log([getattr(base, n) for n in names])
    sol = least_squares(residual, x0, x_scale=1.0, diff_step=1e-3, max_nfev=max_evaluations)
    best = params_of(sol.x)
    az, uz = _history(BIMPAM(model.block, best, model.options, model.dt, model.t_max), launch, t)
    rms = float(np.sqrt(np.mean((az - a_z) ** 2)))
    rms_u = None if uz_target is None else float(np.sqrt(np.mean((uz - uz_target) ** 2)))
    return CalibrationResult(best, rms, rms / float(np.abs(a_z).max()), rms_u, bool(sol.success),
                             runs[0], str(sol.message))
