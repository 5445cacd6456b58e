"""BIMPAM: the upscaled visco-plastic macroelement of a block impacting a granular stratum
(di Prisco & Vecchiotti 2006; rotation by Dattola et al. 2021; as used in the seed paper,
Sect. 2.3, 3.2, Table 4). The equations are reconstructed in ``docs/notes/bimpam.md``; every
uncertain choice is an option of :class:`~rockimpact.macro.parameters.BIMPAMOptions`.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, fields

import numpy as np

from ..errors import ConvergenceError, NonFiniteError, ParameterError
from ..roles import Macroelement
from ..summary import ImpactSummary
from ..tables import BLOCK_COLUMNS, BLOCK_UNITS, Table
from . import kernels as K
from .parameters import G, BIMPAMOptions, BIMPAMParameters, Launch, MacroBlock, parameter_vector

#: The history table: the block recorder's columns (global frame: x horizontal along the
#: launch, z up; ax, az the soil's action over the mass; V, H the vertical and horizontal
#: force of the soil on the block; M its torque about the centre, +y), then the
#: macroelement's own variables: normalised forces xi = V/V_M, h = H/(mu V_M),
#: m = M/(psi B V_M), the overstress F, the generalized forces in the stratum's frame
#: (normal V_n, tangential H_t opposing down-slope motion, moment M_f about the footprint),
#: the penetration u_v, the footprint slip s, the hardening variable lambda and the
#: footprint radius a.
COLUMNS = BLOCK_COLUMNS + ("xi", "h", "m", "overstress", "V_n", "H_t", "M_f", "u_v", "slip",
                           "hardening", "footprint_radius", "sliding")
UNITS = {**BLOCK_UNITS, "xi": "-", "h": "-", "m": "-", "overstress": "-", "V_n": "N", "H_t": "N",
         "M_f": "N m", "u_v": "m", "slip": "m", "hardening": "m", "footprint_radius": "m", "sliding": "-"}
#: Ledger residual [-] above which a run is flagged as untrustworthy (LedgerWarning).
LEDGER_TOLERANCE = 1e-2


class LedgerWarning(RuntimeWarning):
    """The energy ledger of an impact does not close: the run is not to be trusted."""


def warn_ledger(errors, what: str) -> None:
    """Warn when any ledger residual exceeds :data:`LEDGER_TOLERANCE`."""
    errors = np.atleast_1d(errors)
    bad = np.flatnonzero(~(errors <= LEDGER_TOLERANCE))
    if bad.size:
        warnings.warn(f"{bad.size} impact(s) of {what} leave an energy-ledger residual up to "
                      f"{np.nanmax(errors[bad]):.2g} of E_kin,in (first: #{bad[0]}); the "
                      "integration is not converged for these options: reduce dt",
                      LedgerWarning, stacklevel=3)


#: The kernel's history columns (``kernels.H_*``) in the order of :data:`COLUMNS`.
_ORDER = [K.H_T, K.H_X, K.H_Z, K.H_VX, K.H_VZ, K.H_AX, K.H_AZ, K.H_ROT, K.H_SPIN, K.H_FZ,
          K.H_FX, K.H_TY, K.H_XI, K.H_HN, K.H_MN, K.H_F, K.H_V, K.H_H, K.H_M, K.H_UV, K.H_S,
          K.H_LAM, K.H_A, K.H_SL]
assert len(_ORDER) == len(COLUMNS) == K.N_H

_END = {K.END_SEPARATION: "separation", K.END_REST: "rest", K.END_TIME_LIMIT: "time_limit"}


@dataclass
class ImpactResult:
    """One impact: its time history (:data:`COLUMNS`), summary and energy ledger.

    Attributes
    ----------
    table : Table
        One row per step.
    summary : BIMPAMSummary
        The shared :class:`~rockimpact.summary.ImpactSummary` fields (energy_error: the
        largest ledger residual over the energy at launch, m V0^2 / 2 + J omega0^2 / 2) and
        the macroelement's own.
    ledger : dict
        Energies at the end [J]: e_kin_in (the launch's, spin included), kinetic, rotational,
        gravity_work,
        viscoplastic, radiation, slip (Mohr-Coulomb and toppling), elastic (net work
        stored in the hypoelastic springs).
    """

    table: Table
    summary: BIMPAMSummary
    ledger: dict
    launch: Launch = field(repr=False)


@dataclass(frozen=True)
class BIMPAMSummary(ImpactSummary):
    """BIMPAM's :class:`~rockimpact.summary.ImpactSummary`, and what only the macroelement
    reports: the final spin [rad/s], the restitution in the stratum's frame e_n, e_t [-]
    (None without that launch component), the peak normal force V_peak [N] and its time
    [s], the largest penetration u_v [m], how the impact ended ("separation", "rest",
    "time_limit"), the steps, the updates with a frozen flow direction or sliding, and the
    largest step dt [s]."""

    spin_final: float
    e_n: float | None
    e_t: float | None
    V_peak: float
    t_V_peak: float
    u_v_max: float
    ended: str
    steps: int
    frozen_direction_updates: int
    sliding_updates: int
    dt: float


def summary_from_vector(s: np.ndarray, launch_vec: np.ndarray, mass: float,
                        dt: float) -> BIMPAMSummary:
    """The summary of one kernel summary vector (``kernels.S_*``) of steps up to ``dt``."""
    v0, theta0, _, slope = launch_vec
    w_n0, w_t0 = -v0 * math.cos(theta0), v0 * math.sin(theta0)
    vx0 = w_t0 * math.cos(slope) + w_n0 * math.sin(slope)
    vz0 = -w_t0 * math.sin(slope) + w_n0 * math.cos(slope)

    def ratio(final, initial):
        return float(abs(final / initial)) if abs(initial) > 1e-12 * v0 else None

    return BIMPAMSummary(
        a_z_peak_g=float(s[K.S_AZ_PEAK] / G), t_az_peak=float(s[K.S_T_AZ]),
        a_x_peak_g=float(s[K.S_AX_PEAK] / G), t_ax_peak=float(s[K.S_T_AX]),
        u_z_max=float(s[K.S_UZ_MAX]), u_x_final=float(s[K.S_UX_END]),
        v_x_final=float(s[K.S_VX_END]), v_z_final=float(s[K.S_VZ_END]),
        e_z=ratio(s[K.S_VZ_END], vz0), e_x=ratio(s[K.S_VX_END], vx0),
        rot_energy_ratio=float(s[K.S_EROT_MAX] / (0.5 * mass * v0 * v0)),
        contact_duration=float(s[K.S_T_END]), e_kin_in=float(s[K.S_E_IN]),
        energy_error=float(s[K.S_ERR_MAX]),
        spin_final=float(s[K.S_SPIN_END]),
        e_n=ratio(s[K.S_VN_END], w_n0), e_t=ratio(s[K.S_VT_END], w_t0),
        V_peak=float(s[K.S_V_PEAK]), t_V_peak=float(s[K.S_T_VPEAK]),
        u_v_max=float(s[K.S_UV_MAX]), ended=_END[int(s[K.S_END])], steps=int(s[K.S_STEPS]),
        frozen_direction_updates=int(s[K.S_FROZEN]), sliding_updates=int(s[K.S_SLIDES]),
        dt=float(dt))


def ledger_from_vector(s: np.ndarray) -> dict:
    """The energy ledger [J] of one kernel summary vector (see :class:`ImpactResult`)."""
    return {"e_kin_in": s[K.S_E_IN], "kinetic": s[K.S_E_KIN], "rotational": s[K.S_E_ROT],
            "gravity_work": s[K.S_W_GRAV], "viscoplastic": s[K.S_W_VP],
            "radiation": s[K.S_W_RAD], "slip": s[K.S_W_SLIP], "elastic": s[K.S_E_EL]}


def check_status(s: np.ndarray, what: str) -> None:
    """Raise for a failed kernel run, naming the step and the state."""
    status = int(s[K.S_STATUS])
    if status == K.OK:
        return
    where = (f"at step {int(s[K.S_FAIL_STEP])} (t = {s[K.S_FAIL_T]:.6g} s, "
             f"u_v = {s[K.S_FAIL_UV]:.6g} m, V = {s[K.S_FAIL_V]:.6g} N, "
             f"dt = {s[K.S_FAIL_DT]:.3g} s) of {what}")
    if status == K.NEWTON_FAILED:
        raise ConvergenceError("the implicit viscoplastic update did not converge even with "
                               f"64 sub-increments {where}")
    if status == K.NON_FINITE:
        raise NonFiniteError(f"BIMPAM produced a non-finite force or energy {where}")
    raise RuntimeError(f"BIMPAM kernel status {status} {where}")


def _backend(name: str):
    if name == "numba":
        return K
    if name == "numpy":
        from . import reference

        return reference.kernels
    raise ParameterError(f"backend must be 'numba' or 'numpy', got {name!r}")


class BIMPAM(Macroelement):
    """The macroelement for one block on a stratum.

    Parameters
    ----------
    block : MacroBlock
        The block (default: the seed's sphere, R = 0.45 m, m = 850 kg).
    parameters : BIMPAMParameters
        The 18 constitutive parameters (default: Table 4).
    options : BIMPAMOptions
        The reconstruction's open choices (default: the spec's).
    dt : float
        Largest time step [s] (4e-5: peaks within 0.1 %, e_z within 3 % of the converged
        values; see docs/bimpam.rst); the step also obeys dt <= 0.05 2 pi / omega_max.
    t_max : float
        Time limit of an impact [s] (1).
    backend : str
        "numba" (compiled) or "numpy" (:mod:`rockimpact.macro.reference`, the model written
        a second time from the spec with NumPy; slow, for tests).
    """

    def __init__(self, block: MacroBlock | None = None, parameters: BIMPAMParameters | None = None,
                 options: BIMPAMOptions | None = None, dt: float = 4e-5, t_max: float = 1.0,
                 backend: str = "numba"):
        self.block = block or MacroBlock()
        self.parameters = parameters or BIMPAMParameters()
        self.options = options or BIMPAMOptions()
        if not (math.isfinite(dt) and 0.0 < dt <= 1e-3):
            raise ParameterError(f"dt must lie in (0, 1e-3], got {dt:g} [s]")
        if not (math.isfinite(t_max) and t_max > 0.0):
            raise ParameterError(f"t_max must be positive, got {t_max:g} [s]")
        self.dt, self.t_max = float(dt), float(t_max)
        self._kernels = _backend(backend)

    def _p(self, parameters: BIMPAMParameters | None = None) -> np.ndarray:
        return parameter_vector(parameters or self.parameters, self.options, self.block.radius)

    def solve(self, launch: Launch) -> ImpactResult:
        """The impact of the block launched as ``launch``: time history and summary."""
        p, blk, lau = self._p(), self.block.vector(), launch.vector()
        ctl = np.array([self.dt, self.t_max])
        summ = np.zeros(K.N_S)
        rows = int(min(self.t_max, 0.2) / self.dt) + 2
        while True:
            hist = np.empty((rows, K.N_H))  # the kernel writes the rows it records
            self._kernels.integrate(p, blk, lau, ctl, hist, summ)
            if int(summ[K.S_STATUS]) != K.HISTORY_FULL:
                break
            rows *= 2
        check_status(summ, f"the impact {launch}")
        table = Table.from_array(COLUMNS, hist[: int(summ[K.S_ROWS]), _ORDER], UNITS)
        summary = summary_from_vector(summ, lau, self.block.mass, self.dt)
        warn_ledger(summary.energy_error, f"the launch {launch}")
        return ImpactResult(table, summary, ledger_from_vector(summ), launch)

    def solve_many(self, speed, theta0=0.0, spin=0.0, slope=0.0, parameters=None) -> dict:
        """Summaries of many impacts at once (in parallel), as arrays.

        ``speed`` V0 [m/s], ``theta0`` [rad], ``spin`` [rad/s] and ``slope`` [rad]
        broadcast against each other; ``parameters`` is None (this model's) or one
        :class:`BIMPAMParameters` per impact. Returns {summary key: (n,) array} (e_x etc.
        are NaN where undefined, i.e. for a zero initial component).
        """
        v, th, om, sl = np.broadcast_arrays(*(np.atleast_1d(np.asarray(x, float))
                                              for x in (speed, theta0, spin, slope)))
        n = v.size
        lau = np.stack([v.ravel(), th.ravel(), om.ravel(), sl.ravel()], axis=1)
        for i in np.flatnonzero(~(np.isfinite(lau).all(axis=1) & (lau[:, 0] > 0)
                                  & (np.abs(lau[:, 1]) < math.pi / 2)
                                  & ((lau[:, 1] >= 0) | (lau[:, 3] == 0))
                                  & (lau[:, 3] >= 0) & (lau[:, 3] < math.pi / 2)))[:1]:
            raise ParameterError(f"impact {i}: speed {lau[i, 0]:g} m/s, theta0 {lau[i, 1]:g} rad, "
                                 f"slope {lau[i, 3]:g} rad outside V0 > 0, |theta0| < pi/2, "
                                 "0 <= slope < pi/2 (theta0 < 0, up-slope, only on a level stratum)")
        if parameters is None:
            P = np.tile(self._p(), (n, 1))
        else:
            if len(parameters) != n:
                raise ParameterError(f"{len(parameters)} parameter sets for {n} impacts")
            P = np.stack([self._p(q) for q in parameters])
        BLK = np.tile(self.block.vector(), (n, 1))
        summ = np.zeros((n, K.N_S))
        self._kernels.integrate_many(P, BLK, lau, np.array([self.dt, self.t_max]), summ)
        for i in range(n):
            if int(summ[i, K.S_STATUS]) != K.OK:
                check_status(summ[i], f"impact {i} of the batch (V0 = {lau[i, 0]:g} m/s, "
                             f"theta0 = {lau[i, 1]:g} rad)")
        rows = [summary_from_vector(summ[i], lau[i], self.block.mass, self.dt)
                for i in range(n)]
        # fields read one by one: dataclasses.asdict, a deep copy, cost 0.1 ms a row
        out = {}
        for f in fields(BIMPAMSummary):
            values = [getattr(r, f.name) for r in rows]
            out[f.name] = np.array(values if f.name == "ended" else
                                   [np.nan if v is None else v for v in values])
        warn_ledger(out["energy_error"], "the batch")
        return {k: a.reshape(v.shape) for k, a in out.items()}
