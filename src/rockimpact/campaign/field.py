"""The velocity field of a campaign's points (``DIR/field.csv``): where the runs record it
(scene key ``field_every``, :class:`~rockimpact.measure.recorders.VelocityFieldRecorder`),
each cell's velocity in the section y = 0 at each instant, over the packings."""

from __future__ import annotations

import numpy as np

from .histories import dem_fe_files, launch_time
from .spec import Campaign
from .statistics import interval


def field_table(campaign: Campaign, folder) -> list[dict]:
    """One row per point, instant and cell: the point's swept keys, t [s] from the launch
    (the nominal instant, a multiple of the scene's ``field_every``; the sample is the first
    step at or after it), the cell's centre x, z [m], and vx, vz [m/s] over the packings
    (``<name>_n``: the packings whose cell holds grains then, mean and 95 % half-width) with
    the cell's mean grain count ``grains``, and the block's centre then, ``block_x`` and
    ``block_z`` [m] (the packings' mean)."""
    rows = []
    for runs in campaign.ensembles():
        every = runs[0].scene.field_every
        if not every:
            continue
        samples, blocks = {}, {}  # (instant, x, z) -> [(vx, vz, n)]; instant -> [(x, z)]
        for path in dem_fe_files(folder, runs):
            cells, block = field_samples(path, every)
            for key, value in cells.items():
                samples.setdefault(key, []).append(value)
            for k, centre in block.items():
                blocks.setdefault(k, []).append(centre)
        for (k, x, z), values in sorted(samples.items()):
            row = {a: runs[0].point.get(a, "") for a in campaign.ensemble_axes()}
            row.update({"t": k * every, "x": x, "z": z})
            for i, name in enumerate(("vx", "vz")):
                n, mean, _, half = interval([v[i] for v in values])
                row.update({f"{name}_n": n, f"{name}_mean": mean, f"{name}_ci95": half})
            row["grains"] = float(np.mean([v[2] for v in values]))
            row["block_x"], row["block_z"] = (float(c) for c in np.mean(blocks[k], axis=0))
            rows.append(row)
    return rows


def field_samples(path, every: float) -> tuple[dict, dict]:
    """One run's field: {(instant, x, z): (vx, vz, n)} and the block's centre at each
    sample {instant: (x, z)} [m], instants counted in ``every`` [s] from the launch.
    A run whose samples share an instant (its step longer than half of ``every``) is
    refused, naming its file."""
    from ..io.results import read_table

    field, block = read_table(path, "field"), read_table(path, "block")
    instants = np.round((field["t"] - launch_time(block)) / every).astype(int)
    times = dict(zip(instants.tolist(), field["t"]))
    if len(times) != np.unique(field["t"]).size:
        raise ValueError(f"{path}: two of its velocity-field samples fall on one instant of "
                         f"{every:g} s")
    cells = {(int(k), float(x), float(z)): (vx, vz, n) for k, x, z, vx, vz, n in zip(
        instants, field["x"], field["z"], field["vx"], field["vz"], field["n"])}
    centres = {k: (np.interp(t, block["t"], block["x"]), np.interp(t, block["t"], block["z"]))
               for k, t in times.items()}
    return cells, centres
