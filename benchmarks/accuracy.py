"""Run time against error of the coupled impact, one factor at a time, at demo scale and at the
paper's, the paper-scale reference, and the quality presets' measured error and cost (the
accuracy map of issue 16).

    python benchmarks/accuracy.py --json [--out DIR] [--report] [--figure PATH]
    python benchmarks/accuracy.py --paper-map --json [--out DIR] [--report] [--figure PATH]

Runs the campaign ``benchmarks/accuracy_demo.toml`` (or, with ``--paper-map``,
``benchmarks/accuracy_paper_map.toml``: the paper's settings that keep its stratum, over
three of its packings) into DIR (rockimpact.campaign: the runs already on disk are kept), or
with ``--report`` only reads them, and reports each point:

- every output's mean and 95 % interval over its packings;
- its error against the reference point (the demo's defaults): the mean of the relative
  differences, packing by packing (the points share their packings), with its 95 %
  interval, and whether it lies inside the reference's packing scatter (its 95 % interval
  of the mean, relative);
- its cost: the wall seconds of stage iii and the impact per run (the strata are cached
  and shared), and its particle-steps;
- BIMPAM's prediction against the reference's mean.

The time step's and the element size's errors are also given against their finest value,
with the observed order p from three successive levels, |u(4h) - u(2h)| / |u(2h) - u(h)| =
2^p. The figure: the larger of the |errors| of a_z,peak and u_z,max against the run time, a
marker per point.

Prints one JSON object: {"reference", "points": [...], "bimpam", "time_step_order",
"element_size_order"}.

    python benchmarks/accuracy.py --paper --json [--out DIR] [--figure PATH]

reads (or, without ``--report``, runs) ``benchmarks/accuracy_paper.toml`` (or the file of
``--campaign``) into DIR (results/accuracy_paper): the paper-scale reference (issue 16, item
1) at each launch (height, and theta0 where it is not 0) over its packings, every output's
mean and 95 % interval (a_x,peak and e_x too for an inclined launch), the range of the
energy ledger's residual, and the energy split over the
impact (the change of each store of the coupled ledger from the launch to the end, over the
block's kinetic energy at impact, from the first sample of the impact's ledger, at most
``sample_every`` steps after the launch; the far field's static loads' work enters the
total with a minus sign), BIMPAM beside, and every other point against it (the demo scale,
the 3 m cube, at their steps, each with its own packings: the relative difference of the
means, point / paper - 1, with Welch's 95 % interval; the paper's cube at other settings,
on the reference's own packings: the mean of the relative differences, stratum by stratum,
with Student's; one packing's relative scatter, and the cost over the paper's), and under
"presets" the numbers that ``rockimpact.scenes.impact.quality`` states for each preset. Its
figure: each point's bias against its cost, the presets ringed.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

SPEC = Path(__file__).with_name("accuracy_demo.toml")
PAPER_SPEC = Path(__file__).with_name("accuracy_paper.toml")
PAPER_MAP_SPEC = Path(__file__).with_name("accuracy_paper_map.toml")
OUTPUTS = ("a_z_peak_g", "u_z_max", "t_az_peak", "e_z")
#: The outputs the paper report adds for an inclined launch (theta0 > 0): the block's
#: tangential peak and restitution (the paper's Figs. 10-13)
INCLINED_OUTPUTS = OUTPUTS + ("a_x_peak_g", "e_x")
#: The reference point of the demo map: the demo scene's defaults
REFERENCE = {"safety": 0.25, "farfield": "fe", "subcycle": 1, "element_size": 0.5, "d50": 0.09}
#: The reference point of the paper-scale map: the paper's settings
PAPER_MAP_REFERENCE = {"safety": 0.25, "farfield": "fe", "subcycle": 1, "element_size": 0.5,
                       "thickness": 6.0}


def _label(point: dict, reference: dict) -> str:
    changed = {k: v for k, v in point.items() if reference.get(k) != v}
    return ", ".join(f"{k} = {v}" for k, v in changed.items()) or "reference"


def _points(rows, reference: dict) -> dict:
    """{label: (point, {seed: row})} of the DEM-FE runs."""
    out = {}
    for row in rows:
        if row["model"] != "dem-fe":
            continue
        point = {k: row[k] for k in reference}
        entry = out.setdefault(_label(point, reference), (point, {}))
        entry[1][row["seed"]] = row
    return out


def _relative_errors(runs: dict, base: dict, output: str) -> list:
    """Relative differences of ``output``, packing by packing, against ``base``'s runs."""
    return [runs[s][output] / base[s][output] - 1.0 for s in sorted(runs)
            if s in base and _finite(runs[s].get(output)) and _finite(base[s].get(output))
            and base[s][output] != 0]


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)


def _cost(rows) -> dict:
    """The mean cost of the runs ``rows``: stage iii and the impact's wall seconds and
    particle-steps, and the grains. A run that read its stage iii from a kept state counts
    what it took the run that computed it."""
    rows = list(rows)

    def stage_iii(r):
        return r.get("stages.equilibrium_seconds_computed", r["stages.equilibrium_seconds"])

    return {"seconds_per_run": _mean([r["seconds"] + stage_iii(r) for r in rows]),
            "particle_steps_per_run": _mean([r["n_grains"] * (r["steps"]
                                                              + r["stages.equilibrium_steps"])
                                             for r in rows]),
            "grains": _mean([r["n_grains"] for r in rows])}


def point_report(label, point, runs, reference_runs) -> dict:
    from rockimpact.campaign import interval

    row = {"point": label, **point, "n": len(runs), **_cost(runs.values())}
    for output in OUTPUTS:
        n, mean, std, ci = interval([r.get(output) for r in runs.values()])
        _, ref_mean, _, ref_ci = interval([r.get(output) for r in reference_runs.values()])
        _, err, _, err_ci = interval(_relative_errors(runs, reference_runs, output))
        row[output] = {"mean": mean, "ci95": ci, "error": err, "error_ci95": err_ci,
                       "inside_scatter": bool(abs(err) <= abs(ref_ci / ref_mean))
                       if label != "reference" else True}
    return row


def observed_order(points: dict, reference: dict, key: str) -> dict | None:
    """Errors of each value of ``key`` (the step's safety, the element size) against its
    finest (smallest) value, the other keys at the reference's, and the observed order from
    three successive levels h, 2h, 4h (the exact answer unknown): p = log2(mean |u(4h) -
    u(2h)| / mean |u(2h) - u(h)|), the differences packing by packing, relative (None with
    fewer than three values)."""
    levels = sorted((p[key], runs) for p, runs in points.values()
                    if all(p[k] == reference[k] for k in reference if k != key))
    if len(levels) < 3:
        return None
    finest_value, finest = levels[0]
    runs_of = dict(levels)
    out = {"finest": finest_value}
    for output in OUTPUTS:
        errors = {}
        for value, runs in levels[1:]:
            # mean |error| per packing
            errors[value] = _mean([abs(x) for x in _relative_errors(runs, finest, output)])
        orders = {}
        for h in runs_of:
            if 2 * h in runs_of and 4 * h in runs_of:
                fine = _mean([abs(x) for x in _relative_errors(runs_of[2 * h], runs_of[h],
                                                               output)])
                coarse = _mean([abs(x) for x in _relative_errors(runs_of[4 * h],
                                                                 runs_of[2 * h], output)])
                if fine > 0 and coarse > 0:
                    orders[f"{h:g}/{2 * h:g}/{4 * h:g}"] = math.log2(coarse / fine)
        out[output] = {"mean_abs_error": errors, "order": orders}
    return out


def bimpam_against(rows, reference: dict) -> dict | None:
    bimpam = next((r for r in rows if r["model"] == "bimpam"), None)
    if bimpam is None:
        return None
    return {o: {"value": bimpam[o], "error": bimpam[o] / reference[o]["mean"] - 1.0}
            for o in OUTPUTS if _finite(bimpam.get(o))}


def pareto_figure(report: dict, path: Path, scale: str = "demo") -> None:
    """|error| of a_z,peak and u_z,max (with their 95 % intervals) against the run time; the
    dashed lines are the reference's packing scatter (its 95 % interval of the mean)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.0, 4.4))
    ref = report["reference"]
    for output, colour, name in (("a_z_peak_g", "C0", "a_z,peak"), ("u_z_max", "C1", "u_z,max")):
        for k, p in enumerate(report["points"]):
            x, e = p["seconds_per_run"], p[output]
            ax.errorbar(x, 100 * abs(e["error"]), yerr=100 * e["error_ci95"] if k else 0,
                        fmt="*" if p["point"] == "reference" else "o", color=colour,
                        ms=10 if p["point"] == "reference" else 5, capsize=2,
                        label=name if k == 0 else None)
            if output == "a_z_peak_g":
                ax.annotate(p["point"], (x, 100 * abs(e["error"])), fontsize=7,
                            xytext=(4, 3 + 10 * (k % 4)), textcoords="offset points")
        ax.axhline(100 * ref[output]["ci95"] / ref[output]["mean"], color=colour, ls="--",
                   lw=0.8)
    ax.set_xscale("log")
    n = report["reference"]["n"]
    ax.set_xlabel(f"stage iii + impact per run [s] ({scale} scale, 2 workers on 2 cores)")
    ax.set_ylabel("|error| against the reference [%]")
    ax.set_title(f"{scale.capitalize()} scale, {n} packings (dashed: the reference's packing "
                 "scatter)")
    ax.legend(loc="upper right")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)


def presets_figure(report: dict, path: Path) -> None:
    """The bias of a_z,peak and u_z,max against the paper scale (95 % intervals: Welch's, or
    pair by pair on the paper's packings) over the particle-steps per run relative to the
    paper's, one marker per point and height; the presets ringed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    presets = {entry["point"]: name for name, entry in report["presets"].items()}
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 5.2), sharey=True)
    launches = list(report["paper_reference"])
    for ax, output, name in zip(axes, ("a_z_peak_g", "u_z_max"), ("a_z,peak", "u_z,max")):
        for k, (label, heights) in enumerate(report["against_paper"].items()):
            named = False
            for height, marker in zip(launches, "osD^v<>"):
                v = heights.get(height)
                if v is None:
                    continue
                x, e = v["cost_ratio"], v[output]
                ax.errorbar(x, 100 * e["relative_difference"], yerr=100 * e["ci95"],
                            fmt=marker, color=f"C{k}", capsize=2, ms=5,
                            label=f"{label}, {_launch_words(height)}")
                if label in presets:
                    ax.plot(x, 100 * e["relative_difference"], marker, ms=13,
                            mfc="none", mec="k")
                    if not named:  # named once: the rings show the rest
                        named = True
                        ax.annotate(presets[label], (x, 100 * e["relative_difference"]),
                                    xytext=(8, 6), textcoords="offset points", fontsize=8)
        ax.plot(1.0, 0.0, "*", ms=12, color="k")
        ax.annotate("paper", (1.0, 0.0), xytext=(-30, 5), textcoords="offset points",
                    fontsize=8)
        for level, style in ((5.0, ":"), (10.0, "--")):
            for sign in (1, -1):
                ax.axhline(sign * level, color="0.5", ls=style, lw=0.8)
        ax.set_xscale("log")
        ax.set_xlabel("particle-steps per run / the paper's")
        n = min(h["n"] for heights in report["against_paper"].values()
                for h in heights.values())
        ax.set_title(f"{name}: mean / paper - 1 ({n}+ packings each, 95 %)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("[%] (dotted ± 5 %, dashed ± 10 %)")
    handles, labels = axes[1].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=6, loc="lower center", ncol=3)  # below: no point hidden
    fig.tight_layout(rect=(0.0, 0.16, 1.0, 1.0))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)


#: The stores of the coupled ledger whose change over the impact the paper report splits
ENERGY_STORES = ("friction", "contact_damping", "radiated", "contact_elastic", "kinetic",
                 "rotational", "far_field_kinetic", "far_field_strain", "potential",
                 "far_field_static_work", "breakage")


def energy_split(path: Path, e_in: float) -> dict:
    """The change of each store of the run's coupled ledger (its ``energy`` table) from the
    launch to the end, over ``e_in``, the block's kinetic energy at impact [-]."""
    import h5py

    with h5py.File(path, "r") as f:
        table = f["energy"]
        return {k: float(table[k][-1] - table[k][0]) / e_in for k in ENERGY_STORES
                if k in table}


def welch(a: list, b: list) -> tuple[float | None, float | None]:
    """mean(a) / mean(b) - 1 and its 95 % half-width (Welch's t on the two samples, the
    delta method for the ratio) [-]; None where either sample has fewer than two values or
    neither any scatter."""
    from scipy import stats

    a, b = [x for x in a if _finite(x)], [x for x in b if _finite(x)]
    if len(a) < 2 or len(b) < 2:
        return None, None
    ma, mb = sum(a) / len(a), sum(b) / len(b)
    va = sum((x - ma) ** 2 for x in a) / (len(a) - 1) / len(a)
    vb = sum((x - mb) ** 2 for x in b) / (len(b) - 1) / len(b)
    if va + vb == 0.0 or mb == 0.0:
        return None, None
    dof = (va + vb) ** 2 / (va**2 / (len(a) - 1) + vb**2 / (len(b) - 1))
    ratio = ma / mb
    se = abs(ratio) * math.sqrt(va / ma**2 + vb / mb**2) if ma else math.sqrt(vb) / abs(mb)
    return ratio - 1.0, float(stats.t.ppf(0.975, dof)) * se


#: The paper-scale reference point: the paper's settings (its other keys as the base's)
PAPER_REFERENCE = {"scale": "paper", "dem_width": 4.0, "dem_depth": 4.0, "safety": 0.25,
                   "d50": 0.09, "element_size": 0.5, "subcycle": 1,
                   "equilibrium_time": 0.05, "thickness": 6.0}


def _paper_label(point: dict) -> str:
    """The point's settings that differ from the paper reference's, the values its own
    scale sets (the demo's box and stage iii) not counted as changes."""
    from rockimpact.scenes.impact.scene import SCALES

    own = {**PAPER_REFERENCE, **SCALES.get(point.get("scale"), {})}
    changed = {k: point[k] for k in PAPER_REFERENCE  # in PAPER_REFERENCE's order
               if k in point and own[k] != point[k]}
    return ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}"
                     for k, v in changed.items()) or "paper"


def _ledger_range(runs: list) -> list:
    """[smallest, largest] |energy-ledger residual| of the runs over the block's energy [-]
    (a step near the critical one lets it grow: the standard preset's caveat)."""
    residuals = [abs(r["energy_error"]) for r in runs if _finite(r.get("energy_error"))]
    return [min(residuals), max(residuals)] if residuals else [None, None]


def _reference_stats(runs: list, folder: Path, outputs=OUTPUTS) -> dict:
    from rockimpact.campaign import interval

    ref = {"n": len(runs), "seeds": sorted(r["seed"] for r in runs), **_cost(runs),
           "ledger_residual": _ledger_range(runs)}
    for o in outputs:
        n, mean, std, ci = interval([r.get(o) for r in runs])
        ref[o] = {"mean": mean, "std": std, "ci95": ci}
    ref["scatter"] = {o: ref[o]["std"] / ref[o]["mean"] for o in outputs}
    splits = [energy_split(folder / "runs" / f"{r['key']}.h5", r["e_kin_in"]) for r in runs]
    ref["energy_split"] = {}
    for k in splits[0]:
        _, mean, _, ci = interval([s[k] for s in splits])
        ref["energy_split"][k] = {"mean": mean, "ci95": ci}
    return ref


def _same_packings(runs: list, paper: list) -> bool:
    """Whether every run of ``runs`` has a run of ``paper`` on its own stratum (the cache key
    of the packing): the point then differs from the reference by its settings alone."""
    strata = [r.get("stratum.cache_key") for r in paper]
    mine = [r.get("stratum.cache_key") for r in runs]
    # one run a stratum on both sides (rows of older results name no stratum: Welch's)
    return (bool(runs) and None not in strata + mine and len(set(strata)) == len(strata)
            and len(set(mine)) == len(mine) and set(mine) <= set(strata))


def _paired(runs: list, paper: list, output: str) -> tuple[float | None, float | None]:
    """The mean relative difference of ``output``, stratum by stratum, and its 95 %
    half-width (Student's t) [-]: the packings' scatter cancels."""
    from rockimpact.campaign import interval

    base = {r["stratum.cache_key"]: r for r in paper}
    _, mean, _, ci = interval(_relative_errors({r["stratum.cache_key"]: r for r in runs}, base,
                                               output))
    return tuple(None if v is None or not math.isfinite(v) else v for v in (mean, ci))


def _against(runs: list, paper: list, outputs=OUTPUTS) -> dict:
    """One point against the paper reference at one height: the relative difference of each
    output's mean (``paired``: stratum by stratum where the point runs on the reference's own
    packings, else Welch's of the two means), one packing's relative scatter, and the cost
    over the paper's."""
    from rockimpact.campaign import interval

    cost, paper_cost = _cost(runs), _cost(paper)
    paired = _same_packings(runs, paper)
    out = {"n": len(runs), **cost, "ledger_residual": _ledger_range(runs), "paired": paired,
           "cost_ratio": cost["particle_steps_per_run"] / paper_cost["particle_steps_per_run"],
           "seconds_ratio": cost["seconds_per_run"] / paper_cost["seconds_per_run"]}
    for o in outputs:
        n, mean, std, _ = interval([r.get(o) for r in runs])
        difference, ci = (_paired(runs, paper, o) if paired
                          else welch([r.get(o) for r in runs], [r.get(o) for r in paper]))
        out[o] = {"mean": mean, "relative_difference": difference, "ci95": ci,
                  "scatter": std / mean if mean else None}
    return out


def _launch(row: dict, theta0: float = 0.0) -> tuple[float, float]:
    """(fall height [m], theta0 [deg]) of a run; ``theta0``: the campaign's own where its
    rows carry none (a campaign's rows hold only the keys its points and sweeps set)."""
    value = row.get("theta0")
    return row["height"], float(value) if _finite(value) else float(theta0)


def _launch_key(height: float, theta0: float) -> str:
    """The report's key of a launch: the height [m] alone at theta0 = 0 (as the reports
    before theta0 was a key), else with its inclination [deg]."""
    return f"{height:g}" if theta0 == 0.0 else f"{height:g}, theta0 = {theta0:g}"


def _launch_words(key: str) -> str:
    """A launch's report key in words: "H = 4.9 m" or "H = 4.9 m, theta0 = 60 deg"."""
    height, _, inclination = key.partition(", ")
    return f"H = {height} m" + (f", {inclination} deg" if inclination else "")


def paper_report(rows: list, folder: Path, theta0: float = 0.0) -> dict:
    """The paper-scale reference at each launch (height, theta0), every other point against
    it (on its own packings: Welch; on the paper's: pair by pair), and the quality presets'
    measured error and cost. ``theta0`` [deg]: the campaign's base value, for rows that
    carry none."""
    out = {"paper_reference": {}, "against_paper": {}, "bimpam": {}}
    by_launch = {}
    for r in rows:
        by_launch.setdefault(_launch(r, theta0), []).append(r)
    for launch, launched in sorted(by_launch.items()):
        key = _launch_key(*launch)
        points = {}
        for r in launched:
            if r["model"] == "dem-fe":
                points.setdefault(_paper_label(r), []).append(r)
        paper = points.pop("paper", [])
        if not paper:
            continue
        outputs = OUTPUTS if launch[1] == 0.0 else INCLINED_OUTPUTS
        out["paper_reference"][key] = _reference_stats(paper, folder, outputs)
        for label, runs in points.items():
            out["against_paper"].setdefault(label, {})[key] = _against(runs, paper, outputs)
        bimpam = [r for r in launched if r["model"] == "bimpam"]
        if bimpam:
            out["bimpam"][key] = {o: {"value": bimpam[0][o],
                                      "error": bimpam[0][o] / out["paper_reference"][key][o]["mean"]
                                      - 1.0}
                                  for o in outputs if _finite(bimpam[0].get(o))}
    out["presets"] = presets_report(out)
    return out


def presets_report(report: dict) -> dict:
    """The measured numbers of each quality preset (rockimpact.scenes.impact.quality): its
    point's bias and scatter of a_z,peak and u_z,max at each height, its cost over the
    paper's (particle-steps, the heights' mean), its grains."""
    from rockimpact.scenes.impact.quality import OUTPUTS as PRESET_OUTPUTS
    from rockimpact.scenes.impact.quality import QUALITIES

    out = {}
    for name, preset in QUALITIES.items():
        label = _paper_label({"scale": preset.scale, **preset.settings})
        paper = label == "paper"
        heights = report["paper_reference"] if paper else report["against_paper"].get(label)
        if not heights:
            continue
        entry = {"point": label, "bias": {}, "scatter": {},
                 "cost": 1.0 if paper else _mean([v["cost_ratio"] for v in heights.values()]),
                 "grains": _mean([v["grains"] for v in heights.values()])}
        for o in PRESET_OUTPUTS:
            entry["bias"][o] = {h: [0.0, 0.0] if paper else [v[o]["relative_difference"],
                                                             v[o]["ci95"]]
                                for h, v in heights.items()}
            entry["scatter"][o] = {h: v["scatter"][o] if paper else v[o]["scatter"]
                                   for h, v in heights.items()}
        out[name] = entry
    return out


def _mean(values: list) -> float:
    return sum(values) / len(values)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print the JSON result")
    ap.add_argument("--out", type=Path, default=None,
                    help="the campaign's folder (results/accuracy_demo, or "
                    "results/accuracy_paper with --paper)")
    ap.add_argument("--paper", action="store_true", help="the paper-scale reference and the "
                    "demo scale against it (benchmarks/accuracy_paper.toml)")
    ap.add_argument("--paper-map", action="store_true", help="the map at the paper's scale: "
                    "the settings that keep its stratum, one at a time, over three of its "
                    "packings (benchmarks/accuracy_paper_map.toml)")
    ap.add_argument("--campaign", type=Path, default=None,
                    help="with --paper: another campaign file of the reference's points "
                    "(benchmarks/accuracy_paper_reference.toml: the reference, the presets)")
    ap.add_argument("--report", action="store_true", help="only read the runs on disk")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--figure", type=Path, default=None, help="write the Pareto figure here")
    args = ap.parse_args(argv)
    if args.paper and args.paper_map:
        ap.error("give --paper or --paper-map, not both")
    from rockimpact.campaign import Campaign, execute, gather

    spec, reference_point, folder = (
        (PAPER_MAP_SPEC, PAPER_MAP_REFERENCE, "accuracy_paper_map") if args.paper_map
        else (SPEC, REFERENCE, "accuracy_demo"))
    if args.campaign and not args.paper:
        ap.error("--campaign goes with --paper")
    if args.paper:
        spec, folder = args.campaign or PAPER_SPEC, "accuracy_paper"
    out = args.out or Path("results") / folder
    campaign = Campaign.from_toml(spec)
    if not args.report:
        execute(campaign, out, workers=args.workers, progress=False)
    gathered = gather(campaign, out)
    if gathered.missing:
        print(f"{len(gathered.missing)} runs missing in {out}", file=sys.stderr)
    if args.paper:
        report = paper_report(gathered.rows, out, float(campaign.base.get("theta0", 0.0)))
        if args.figure:
            presets_figure(report, args.figure)
        print(json.dumps(report, indent=1))
        return 0
    points = _points(gathered.rows, reference_point)
    reference_runs = points["reference"][1]
    report = {"points": [point_report(label, point, runs, reference_runs)
                         for label, (point, runs) in points.items()]}
    reference = next(p for p in report["points"] if p["point"] == "reference")
    report.update({"reference": reference, "bimpam": bimpam_against(gathered.rows, reference),
                   "time_step_order": observed_order(points, reference_point, "safety"),
                   "element_size_order": observed_order(points, reference_point,
                                                        "element_size")})
    if args.figure:
        pareto_figure(report, args.figure, "paper" if args.paper_map else "demo")
    if args.json:
        print(json.dumps(report, indent=1))
    else:
        for p in report["points"]:
            print(f"{p['point']:>22}: " + ", ".join(
                f"{o} {100 * p[o]['error']:+.1f} +- {100 * p[o]['error_ci95']:.1f} %"
                for o in ("a_z_peak_g", "u_z_max")) + f", {p['seconds_per_run']:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
