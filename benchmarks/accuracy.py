"""Run time against error of the coupled impact, one factor at a time, at demo scale (the
accuracy map of issue 16, in part: the paper-scale reference is not run here).

    python benchmarks/accuracy.py --json [--out DIR] [--report] [--figure PATH]

Runs the campaign ``benchmarks/accuracy_demo.toml`` into DIR (rockimpact.campaign: the runs
already on disk are kept), or with ``--report`` only reads them, and reports each point:

- every output's mean and 95 % interval over its packings;
- its error against the reference point (the demo's defaults): the mean of the relative
  differences, packing by packing (the points share their packings), with its 95 %
  interval, and whether it lies inside the reference's packing scatter (its 95 % interval
  of the mean, relative);
- its cost: the wall seconds of stage iii and the impact per run (the strata are cached
  and shared), and its particle-steps;
- BIMPAM's prediction against the reference's mean.

The time step's errors are also given against the finest step (safety 0.05), with their
observed order p from successive halvings, e(2h) / e(h) = 2^p. The figure: the larger of
the |errors| of a_z,peak and u_z,max against the run time, a marker per point.

Prints one JSON object: {"reference", "points": [...], "bimpam", "time_step_order"}.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

SPEC = Path(__file__).with_name("accuracy_demo.toml")
OUTPUTS = ("a_z_peak_g", "u_z_max", "t_az_peak", "e_z")
#: The reference point: the demo scene's defaults
REFERENCE = {"safety": 0.25, "farfield": "fe", "subcycle": 1, "element_size": 0.5, "d50": 0.09}
#: The finest time step, against which the others' errors are also given [-]
FINEST_SAFETY = 0.05


def _label(point: dict) -> str:
    changed = {k: v for k, v in point.items() if REFERENCE.get(k) != v}
    return ", ".join(f"{k} = {v}" for k, v in changed.items()) or "reference"


def _points(rows) -> dict:
    """{label: (point, {seed: row})} of the DEM-FE runs."""
    out = {}
    for row in rows:
        if row["model"] != "dem-fe":
            continue
        point = {k: row[k] for k in REFERENCE}
        entry = out.setdefault(_label(point), (point, {}))
        entry[1][row["seed"]] = row
    return out


def _relative_errors(runs: dict, base: dict, output: str) -> list:
    """Relative differences of ``output``, packing by packing, against ``base``'s runs."""
    return [runs[s][output] / base[s][output] - 1.0 for s in sorted(runs)
            if s in base and _finite(runs[s].get(output)) and _finite(base[s].get(output))
            and base[s][output] != 0]


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)


def _cost(runs: dict) -> dict:
    seconds = [r["seconds"] + r["stages.equilibrium_seconds"] for r in runs.values()]
    psteps = [r["n_grains"] * (r["steps"] + r["stages.equilibrium_steps"])
              for r in runs.values()]
    return {"seconds_per_run": sum(seconds) / len(seconds),
            "particle_steps_per_run": sum(psteps) / len(psteps)}


def point_report(label, point, runs, reference_runs) -> dict:
    from rockimpact.campaign import interval

    row = {"point": label, **point, "n": len(runs), **_cost(runs)}
    for output in OUTPUTS:
        n, mean, std, ci = interval([r.get(output) for r in runs.values()])
        _, ref_mean, _, ref_ci = interval([r.get(output) for r in reference_runs.values()])
        _, err, _, err_ci = interval(_relative_errors(runs, reference_runs, output))
        row[output] = {"mean": mean, "ci95": ci, "error": err, "error_ci95": err_ci,
                       "inside_scatter": bool(abs(err) <= abs(ref_ci / ref_mean))
                       if label != "reference" else True}
    return row


def time_step_order(points: dict) -> dict:
    """Errors of each safety against the finest, and the observed order between halvings."""
    steps = sorted((p["safety"], runs) for p, runs in points.values()
                   if all(p[k] == REFERENCE[k] for k in REFERENCE if k != "safety"))
    finest = dict(steps)[FINEST_SAFETY]
    out = {}
    for output in OUTPUTS:
        errors = {}
        for safety, runs in steps:
            if safety != FINEST_SAFETY:
                e = _relative_errors(runs, finest, output)
                errors[safety] = sum(abs(x) for x in e) / len(e)  # mean |error| per packing
        pairs = [(h, 2 * h) for h in errors if 2 * h in errors]
        out[output] = {"mean_abs_error": errors,
                       "order": {f"{h:g}->{2 * h:g}": math.log2(errors[2 * h] / errors[h])
                                 for h, _ in pairs if errors[h] > 0}}
    return out


def bimpam_against(rows, reference: dict) -> dict:
    bimpam = next(r for r in rows if r["model"] == "bimpam")
    return {o: {"value": bimpam[o], "error": bimpam[o] / reference[o]["mean"] - 1.0}
            for o in OUTPUTS if _finite(bimpam.get(o))}


def pareto_figure(report: dict, path: Path) -> None:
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
    ax.set_xlabel("stage iii + impact per run [s] (demo scale, 2 workers on 2 cores)")
    ax.set_ylabel("|error| against the reference [%]")
    ax.set_title("Demo scale, 5 packings (dashed: the reference's packing scatter)")
    ax.legend(loc="upper right")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print the JSON result")
    ap.add_argument("--out", type=Path, default=Path("results/accuracy_demo"),
                    help="the campaign's folder")
    ap.add_argument("--report", action="store_true", help="only read the runs on disk")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--figure", type=Path, default=None, help="write the Pareto figure here")
    args = ap.parse_args(argv)
    from rockimpact.campaign import Campaign, execute, gather

    campaign = Campaign.from_toml(SPEC)
    if not args.report:
        execute(campaign, args.out, workers=args.workers, progress=False)
    gathered = gather(campaign, args.out)
    if gathered.missing:
        print(f"{len(gathered.missing)} runs missing in {args.out}", file=sys.stderr)
    points = _points(gathered.rows)
    reference_runs = points["reference"][1]
    report = {"points": [point_report(label, point, runs, reference_runs)
                         for label, (point, runs) in points.items()]}
    reference = next(p for p in report["points"] if p["point"] == "reference")
    report.update({"reference": reference, "bimpam": bimpam_against(gathered.rows, reference),
                   "time_step_order": time_step_order(points)})
    if args.figure:
        pareto_figure(report, args.figure)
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
