"""The time histories of a campaign's points: for each point, the block's a_z, v_z, u_z,
a_x, v_x and u_x on a common time grid, their mean over the packings with the 95 % interval
(:func:`rockimpact.campaign.statistics.interval`, instant by instant, over the packings whose
impact lasts that long) and BIMPAM's beside (``DIR/histories.csv``); and the measurement
spheres' sigma_z, k = sigma_x/sigma_z and coordination the same way (``DIR/probes.csv``).

Times count from the launch (the block touching the surface); displacements from the
block's centre at the launch (u_z positive into the soil); accelerations are the soil's
action over the mass, in g. A DEM-FE block table starts one step after the launch, so its
launch state is taken one step back along its first velocity.
"""

from __future__ import annotations

import math

import numpy as np

from .. import constants
from . import tasks
from .spec import Campaign, run_key
from .statistics import interval

#: Grid step of the histories [s].
STEP = 2.5e-4
#: The histories and their units.
UNITS = {"a_z_g": "g", "v_z": "m/s", "u_z": "m", "a_x_g": "g", "v_x": "m/s", "u_x": "m"}


def block_histories(table: dict, dem: bool) -> tuple[np.ndarray, dict]:
    """(t [s] from the launch, {name: values}) of a block table (columns as
    :data:`rockimpact.tables.BLOCK_COLUMNS`); ``dem``: a DEM-FE table (it starts one step
    after the launch), else BIMPAM's (it starts at it)."""
    t, z, x = table["t"], table["z"], table["x"]
    if dem:
        launch = launch_time(table)
        dt, t = t[0] - launch, t - launch
        z0, x0 = z[0] - dt * table["vz"][0], x[0] - dt * table["vx"][0]
    else:
        t, z0, x0 = t - t[0], z[0], x[0]
    g = constants.GRAVITY
    return t, {"a_z_g": table["az"] / g, "v_z": table["vz"], "u_z": z0 - z,
               "a_x_g": table["ax"] / g, "v_x": table["vx"], "u_x": x - x0}


#: Grid step of the measurement spheres' histories [s] (they sample every 20 steps).
PROBE_STEP = 1e-3
#: The spheres' quantities gathered, and their units (``<name>_<sphere>`` in the tables).
PROBE_UNITS = {"sigma_z": "Pa", "k": "-", "coordination": "-"}


def probe_histories(block: dict, probes: dict) -> tuple[np.ndarray, dict]:
    """(t [s] from the launch, {``<name>_<sphere>``: values}) of a DEM-FE run's probe table
    (:class:`~rockimpact.measure.recorders.ProbeRecorder`), timed from the launch its block
    table gives."""
    names = [c for c in probes if c.rpartition("_")[0] in PROBE_UNITS]
    return probes["t"] - launch_time(block), {c: probes[c] for c in names}


def launch_time(block: dict) -> float:
    """When a DEM-FE run's block was launched [s]: one step before its table's first row."""
    t = block["t"]
    return t[0] - (t[1] - t[0] if len(t) > 1 else 0.0)


def histories(campaign: Campaign, folder, step: float = STEP) -> list[dict]:
    """One row per point and instant: the point's swept keys, t [s], and for each history
    its packings (``<name>_n``), mean and 95 % half-width, and BIMPAM's value."""
    from ..io.results import read_table

    rows = []
    for runs in campaign.ensembles():
        first = runs[0]
        curves = [block_histories(read_table(path, "block"), True)
                  for path in dem_fe_files(folder, runs)]
        bimpam_path = tasks.run_path(folder, run_key("bimpam", first.scene))
        bimpam = (block_histories(read_table(bimpam_path, "block"), False)
                  if "bimpam" in campaign.models and bimpam_path.exists() else None)
        ends = [c[0][-1] for c in curves] + ([bimpam[0][-1]] if bimpam else [])
        if not ends:
            continue
        grid = np.arange(0.0, max(ends) + 0.5 * step, step)
        on_grid = {name: [_resampled(grid, t, v[name]) for t, v in curves] for name in UNITS}
        beside = {name: (_resampled(grid, bimpam[0], bimpam[1][name]) if bimpam
                         else np.full(grid.size, math.nan)) for name in UNITS}
        for k, instant in enumerate(grid):
            row = {a: first.point.get(a, "") for a in campaign.ensemble_axes()}
            row["t"] = float(instant)
            for name in UNITS:
                n, mean, _, half = interval([c[k] for c in on_grid[name]])
                row.update({f"{name}_n": n, f"{name}_mean": mean, f"{name}_ci95": half,
                            f"bimpam_{name}": float(beside[name][k])})
            rows.append(row)
    return rows


def probe_table(campaign: Campaign, folder, step: float = PROBE_STEP) -> list[dict]:
    """One row per point and instant: the point's swept keys, t [s], and for each sphere's
    quantity (``sigma_z_0``, ``k_0``, ``coordination_0``, ...; the spheres of
    :func:`rockimpact.scenes.impact.probe_centres`, the coordination sphere last) its
    packings, mean and 95 % half-width."""
    from ..io.results import read_table

    rows = []
    for runs in campaign.ensembles():
        curves = [probe_histories(read_table(path, "block"), read_table(path, "probes"))
                  for path in dem_fe_files(folder, runs)]
        curves = [c for c in curves if len(c[0])]
        if not curves:
            continue
        grid = np.arange(0.0, max(t[-1] for t, _ in curves) + 0.5 * step, step)
        names = list(curves[0][1])
        on_grid = {name: [_resampled(grid, t, v[name]) for t, v in curves] for name in names}
        for k, instant in enumerate(grid):
            row = {a: runs[0].point.get(a, "") for a in campaign.ensemble_axes()}
            row["t"] = float(instant)
            for name in names:
                n, mean, _, half = interval([c[k] for c in on_grid[name]])
                row.update({f"{name}_n": n, f"{name}_mean": mean, f"{name}_ci95": half})
            rows.append(row)
    return rows


def dem_fe_files(folder, runs) -> list:
    """The files of the finished DEM-FE runs among ``runs``."""
    paths = [tasks.run_path(folder, r.key) for r in runs if r.model == "dem-fe"]
    return [p for p in paths if p.exists()]


def _resampled(grid, t, values) -> np.ndarray:
    """``values`` at the instants ``grid``, linear between samples, NaN outside them (a
    DEM-FE table starts one step after the launch: its t = 0 is not sampled). A point
    sample every 0.25 ms of a signal sampled every step: a rough history's peak is missed
    by up to its roughness (the summary's peaks are the tables')."""
    return np.interp(grid, t, values, left=math.nan, right=math.nan)
