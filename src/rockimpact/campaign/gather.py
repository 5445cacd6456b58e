"""A campaign's results gathered from its run files: the table of every run
(``DIR/campaign.csv`` and ``DIR/campaign.h5``), the ensemble statistics of every point over
its packings (``DIR/ensemble.csv``, and in ``campaign.h5``) and the figures of the sweep
(``DIR/figures/``). Nothing is computed but from the files on disk, so ``--report`` rebuilds
all of it.

Ensemble statistics: :func:`rockimpact.campaign.statistics.interval`; the time histories:
:mod:`rockimpact.campaign.histories`; the velocity field: :mod:`rockimpact.campaign.field`.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..io.atomic import written_whole
from ..summary import ImpactSummary
from . import tasks
from .field import field_table
from .histories import histories, probe_table
from .spec import Campaign, run_key
from .statistics import interval

#: What made a run, read from its file into the table: an ensemble should not mix them.
MADE_BY = ("git_commit", "rockimpact_version", "threads", "cpu")
#: The outputs whose ensemble statistics are reported.
OUTPUTS = ("a_z_peak_g", "u_z_max", "t_az_peak", "e_z", "e_x", "rot_energy_ratio",
           "a_x_peak_g")
#: What the outputs are called on the figures.
LABELS = {"a_z_peak_g": "a_z,peak [g]", "u_z_max": "u_z,max [m]", "t_az_peak": "t(a_z,peak) [s]",
          "e_z": "e_z [-]", "e_x": "e_x [-]", "rot_energy_ratio": "E_rot,max / E_in [-]",
          "a_x_peak_g": "a_x,peak [g]"}


@dataclass
class Gathered:
    """The campaign's results as read from disk.

    Attributes
    ----------
    rows : list of dict
        One per finished run: key, model, the swept keys (a BIMPAM run, which serves every
        point of its launch, only the launch's), seed, what made it (:data:`MADE_BY`), every
        summary value.
    ensemble : list of dict
        One per point: its swept keys, n (packings found), ``made_by`` (the commits,
        versions, threads and CPUs of its runs: more than one is a mixed ensemble), and for
        each output the packings where it is defined (``<output>_n``), its mean, std and
        ci95 (half-width), with BIMPAM's value beside (``bimpam_<output>``).
    missing : list of str
        Keys of the campaign's runs that have no file yet.
    units : dict
        The unit of every column.
    """

    rows: list
    ensemble: list
    missing: list
    units: dict


def gather(campaign: Campaign, folder) -> Gathered:
    """Read every finished run of ``campaign`` in ``folder``."""
    from ..io.results import read_summary

    rows, missing, units = {}, [], {}
    axes = campaign.ensemble_axes()
    for run in campaign.runs():
        path = tasks.run_path(folder, run.key)
        if not path.exists():
            missing.append(run.key)
            continue
        summary, summary_units, made = read_summary(path, MADE_BY)
        units.update(summary_units)
        row = {"key": run.key, "model": run.model}
        row.update({a: run.point.get(a, "") for a in axes})  # BIMPAM: the launch's only
        row["seed"] = "" if run.seed is None else run.seed
        row.update(made)
        row.update(summary)
        rows[run.key] = row
    units.update(_axis_units(axes))
    return Gathered(list(rows.values()), _ensemble(campaign, rows), missing, units)


def _ensemble(campaign: Campaign, rows: dict) -> list:
    """One row per point: the statistics of its DEM-FE packings, BIMPAM's values beside."""
    out = []
    for runs in campaign.ensembles():
        first = runs[0]
        row = {a: first.point.get(a, "") for a in campaign.ensemble_axes()}
        found = [rows[r.key] for r in runs if r.model == "dem-fe" and r.key in rows]
        row["n"] = len(found)
        row["made_by"] = "; ".join(sorted({", ".join(str(r.get(k, "")) for k in MADE_BY)
                                           for r in found}))
        for name in OUTPUTS:
            if "dem-fe" in campaign.models:
                n, mean, std, ci = interval([_number(r.get(name)) for r in found])
                row.update({f"{name}_n": n, f"{name}_mean": mean, f"{name}_std": std,
                            f"{name}_ci95": ci})
            bimpam = rows.get(run_key("bimpam", first.scene), {})
            row[f"bimpam_{name}"] = _number(bimpam.get(name))
        out.append(row)
    return out


def write(gathered: Gathered, campaign: Campaign, folder) -> dict:
    """campaign.csv, ensemble.csv, histories.csv and probes.csv (six significant digits),
    field.csv where the runs record the velocity field, campaign.h5 and the figures; returns
    their paths."""
    folder = Path(folder)
    paths = {"table": _write_csv(gathered.rows, folder / "campaign.csv"),
             "ensemble": _write_csv(gathered.ensemble, folder / "ensemble.csv"),
             "histories": _write_csv(histories(campaign, folder), folder / "histories.csv",
                                     digits=6),
             "probes": _write_csv(probe_table(campaign, folder), folder / "probes.csv",
                                  digits=6)}
    field = field_table(campaign, folder)
    if field:
        paths["field"] = _write_csv(field, folder / "field.csv", digits=6)
    paths["h5"] = _write_h5(gathered, campaign, folder / "campaign.h5")
    paths["figures"] = [str(p) for p in figures(gathered, campaign, folder / "figures")]
    return paths


def report(campaign: Campaign, folder) -> tuple[Gathered, dict]:
    """Gather ``folder``'s runs and write the campaign's tables and figures."""
    gathered = gather(campaign, folder)
    return gathered, write(gathered, campaign, folder)


# ---------------------------------------------------------------- files
def _columns(rows: list) -> list:
    """Every column of ``rows``: the run's or point's identity first (as the rows give it),
    then the summary's fields in their order, then the rest as first seen."""
    seen = list(dict.fromkeys(k for row in rows for k in row))
    head = next((seen[: seen.index(k) + 1] for k in _LAST_OF_HEAD if k in seen), [])
    lead = [k for k in ImpactSummary.UNITS if k in seen and k not in head]
    return head + lead + [k for k in seen if k not in head and k not in lead]


#: The column that ends a row's identity: "seed" in the table of runs, "n" in the ensemble.
_LAST_OF_HEAD = ("seed", "n")


def _write_csv(rows: list, path: Path, digits: int | None = None) -> str:
    columns = _columns(rows)
    with written_whole(path) as tmp, open(tmp, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns, restval="")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _cell(row.get(k, ""), digits) for k in columns})
    return str(path)


def _write_h5(gathered: Gathered, campaign: Campaign, path: Path) -> str:
    import h5py

    with written_whole(path) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["campaign_file"] = campaign.source
        f.attrs["axes"] = json.dumps(list(campaign.ensemble_axes()))
        f.attrs["missing"] = json.dumps(gathered.missing)
        for name, rows in (("runs", gathered.rows), ("ensemble", gathered.ensemble)):
            group = f.create_group(name)
            for column in _columns(rows):
                values = [row.get(column, "") for row in rows]
                if all(isinstance(v, (int, float, np.number)) and not isinstance(v, bool)
                       for v in values):
                    ds = group.create_dataset(column, data=np.asarray(values, dtype=float))
                else:
                    ds = group.create_dataset(column, data=[str(_cell(v)) for v in values],
                                              dtype=h5py.string_dtype())
                ds.attrs["unit"] = _unit(column, gathered.units)
    return str(path)


def _unit(column: str, units: dict) -> str:
    for suffix in ("_mean", "_std", "_ci95"):
        if column.endswith(suffix):
            column = column[: -len(suffix)]
    return units.get(column.removeprefix("bimpam_"), "")


def _axis_units(axes) -> dict:
    from ..scenes.impact import UNITS

    return {a: "deg" if a == "theta0" else UNITS.get(a, "") for a in axes}


def _cell(value, digits: int | None = None):
    if isinstance(value, float):
        return repr(value) if digits is None else f"{value:.{digits}g}"
    if isinstance(value, (bool, np.bool_)):
        return int(value)
    return value


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _number(value) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


# ---------------------------------------------------------------- figures
def figures(gathered: Gathered, campaign: Campaign, folder: Path) -> list:
    """One figure per numeric swept key with at least two values: every output against it,
    the DEM-FE mean with its 95 % band and its packings (dots; a line per combination of
    the other keys) and BIMPAM beside (dashed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    axes = campaign.ensemble_axes()
    made = []
    for axis in axes:
        rows = [r for r in gathered.ensemble if _is_number(r[axis])]
        if len({r[axis] for r in rows}) < 2:
            continue
        folder.mkdir(parents=True, exist_ok=True)
        columns = math.ceil(len(OUTPUTS) / 2)
        fig, panels = plt.subplots(2, columns, figsize=(4 * columns, 6.5),
                                   constrained_layout=True)
        for spare in panels.flat[len(OUTPUTS):]:
            spare.set_visible(False)
        others = [a for a in axes if a != axis]
        series = {}
        for r in rows:
            series.setdefault(tuple(r[a] for a in others), []).append(r)
        for (label, group), colour in zip(series.items(), plt.cm.tab10.colors * 10):
            group = sorted(group, key=lambda r: r[axis])
            x = np.array([r[axis] for r in group], dtype=float)
            name = ", ".join(f"{a} = {v}" for a, v in zip(others, label))
            packings = [r for r in gathered.rows if r["model"] == "dem-fe"
                        and _is_number(r[axis]) and all(r[a] == v for a, v in zip(others, label))]
            for panel, out in zip(panels.flat, OUTPUTS):
                _draw(panel, x, group, out, colour, name, campaign)
                panel.plot([r[axis] for r in packings], [_number(r.get(out)) for r in packings],
                           ".", color=colour, alpha=0.5, markersize=4)
        unit = gathered.units.get(axis, "")
        for panel, out in zip(panels.flat, OUTPUTS):
            if not any(math.isfinite(_number(r.get(f"{out}_mean", r.get(f"bimpam_{out}"))))
                       for r in rows):
                panel.text(0.5, 0.5, "undefined at these points\n(e.g. e_x without a "
                           "horizontal launch)", ha="center", va="center",
                           transform=panel.transAxes, fontsize=8)
            panel.set_xlabel(f"{axis} [{unit}]" if unit else axis)
            panel.set_ylabel(LABELS[out])
            panel.grid(alpha=0.3)
        panels.flat[0].legend(fontsize=7)
        n = sorted({r["n"] for r in rows})
        fig.suptitle(f"{Path(campaign.source).name or 'campaign'}: DEM-FE mean and 95 % band "
                     f"over {'/'.join(map(str, n))} packing(s) (dots), BIMPAM dashed")
        path = folder / f"{axis}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        made.append(path)
    return made


def _draw(panel, x, group, out, colour, name, campaign) -> None:
    tag = f" ({name})" if name else ""
    if "dem-fe" in campaign.models:
        mean = np.array([r[f"{out}_mean"] for r in group], dtype=float)
        half = np.array([r[f"{out}_ci95"] for r in group], dtype=float)
        panel.plot(x, mean, "o-", color=colour, label="DEM-FE" + tag)
        ok = np.isfinite(half)
        if ok.any():
            panel.fill_between(x[ok], (mean - half)[ok], (mean + half)[ok], color=colour,
                               alpha=0.2, linewidth=0)
    if "bimpam" in campaign.models:
        panel.plot(x, [r[f"bimpam_{out}"] for r in group], "s--", color=colour, alpha=0.8,
                   markersize=4, label="BIMPAM" + tag)
