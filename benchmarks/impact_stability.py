"""Stability map of the coupled impact: the largest step, as a multiple of the coupled
estimate (rockimpact.dem.checks.time_step_limits), at which the impact stays stable, and
what fails first beyond it.

    python benchmarks/impact_stability.py --json [--ratios 1 1.5 ...] [--cases reference ...]

Each case is the demo scene (stratum cached) at a fall height, an inclination and a far
field; stage iii runs at the scene's own step, then the impact runs at ratio x the coupled
critical step (``allow_supercritical``), for increasing ratios until one blows up. A run is
stable when it ends without an error and its coupled ledger closes within 5 % of the
block's kinetic energy at impact. A failure is reported as the error says it (step,
component, quantity); no result file is written.

Prints one JSON object: {"cases": [{"case", "limits", "component", "rows": [...],
"largest_stable_ratio", "first_failure"}]}.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

RATIOS = (0.25, 1.0, 1.1, 1.25, 1.5, 1.75, 2.0, 2.5, 3.0, 4.0, 6.0, 8.0)
#: A ledger error above this fraction of the impact energy marks a run unstable [-]
ENERGY_LIMIT = 0.05
#: The stiff far field: E = 1 GPa, the top of the issue's range [Pa]
STIFF_YOUNG = 1e9
#: Blocks light enough that their contacts set the coupled step (R = 0.45 m) [kg]: at 0.56
#: and 0.3 of the grains' row
LIGHT_BLOCK = 40.0
VERY_LIGHT_BLOCK = 12.0

# name: (fall height [m], theta0 [deg], scene keys)
CASES = {
    "reference": (4.9, 0.0, {}),
    "high": (38.6, 0.0, {}),
    "inclined": (4.9, 60.0, {}),
    "high inclined": (38.6, 60.0, {}),
    "light block": (4.9, 0.0, {"block_mass": LIGHT_BLOCK}),
    "very light block": (4.9, 0.0, {"block_mass": VERY_LIGHT_BLOCK}),
    "subcycled": (4.9, 0.0, {"subcycle": "auto"}),
    "stiff far field": (4.9, 0.0, {"young": STIFF_YOUNG}),
    "stiff far field, subcycled": (4.9, 0.0, {"young": STIFF_YOUNG, "subcycle": "auto"}),
}


def _scene(case: str):
    from rockimpact.scenes import impact as im

    height, theta0, keys = CASES[case]
    keys = dict(keys, height=height, theta0=theta0)
    if keys.get("subcycle") == "auto":
        keys["subcycle"] = _subcycle_to_the_far_field(im.ImpactScene.from_dict(
            {k: v for k, v in keys.items() if k != "subcycle"}, scale="demo"))
    return im.ImpactScene.from_dict(keys, scale="demo")


def _subcycle_to_the_far_field(scene) -> int:
    """A subcycle at which the far field's row sets the coupled step, at about half the
    grains' rows (it is then the far field that breaks first, the grains' contacts on its
    interface included): the least k with far field / k <= grains / 2 on its element
    bound."""
    from rockimpact.scenes import impact as im

    limits = im.prepare(scene).sim.time_step_limits
    grains = min(v for k, v in limits.items() if k != "far field")
    return math.ceil(2.0 * limits["far field"] / grains)


def run_at(scene, ratio: float) -> dict:
    """One impact at ``ratio`` x the coupled critical step, with the estimate's rows."""
    from rockimpact import UnstableRunError
    from rockimpact.scenes import impact as im

    prepared = im.prepare(scene)
    sim = prepared.sim
    limits, component = dict(sim.time_step_limits), sim.dt_critical_component
    sim.allow_supercritical = True
    sim.dt = ratio * sim.dt_critical
    row = {"ratio": ratio, "dt": sim.dt, "dt_critical": sim.dt_critical, "limits": limits,
           "component": component}
    t0 = time.perf_counter()
    try:
        result = im.run(scene, prepared=prepared)
    except UnstableRunError as error:
        row.update({"stable": False, "failure": str(error), "step": sim.step})
    else:
        s = result.summary
        stable = abs(s.energy_error) < ENERGY_LIMIT
        row.update({"stable": stable, "energy_error": s.energy_error,
                    "a_z_peak_g": s.a_z_peak_g, "u_z_max": s.u_z_max, "e_z": s.e_z,
                    "steps": result.report["steps"]})
        if not stable:
            row["failure"] = (f"the coupled ledger misses {s.energy_error:.3g} of the impact "
                              f"energy (limit {ENERGY_LIMIT:g})")
    row["seconds"] = time.perf_counter() - t0
    return row


def stability_case(case: str, ratios) -> dict:
    scene = _scene(case)
    out = {"case": case, "height": scene.height, "theta0_deg": CASES[case][1],
           "young": scene.young, "subcycle": scene.subcycle, "rows": []}
    for ratio in ratios:
        row = run_at(scene, ratio)
        # the estimate is the same at every ratio: the case's, not the row's
        out["limits"], out["component"] = row.pop("limits"), row.pop("component")
        out["rows"].append(row)
        print(f"{case}: dt/dt_c = {ratio:g}: {'stable' if row['stable'] else row['failure']}"
              f" ({row['seconds']:.1f} s)", file=sys.stderr)
        if "step" in row:  # it blew up: larger steps only blow up sooner
            break
    failed = [r for r in out["rows"] if not r["stable"]]
    below = [r["ratio"] for r in out["rows"] if not failed or r["ratio"] < failed[0]["ratio"]]
    out["largest_stable_ratio"] = max(below) if below else None  # up to the first failure
    out["first_failure"] = failed[0]["failure"] if failed else None
    blown = [r for r in out["rows"] if "step" in r]
    out["blow_up_ratio"] = blown[0]["ratio"] if blown else None
    out["blow_up"] = blown[0]["failure"] if blown else None
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print the JSON result")
    ap.add_argument("--ratios", type=float, nargs="+", default=RATIOS,
                    help="dt / dt_critical to try, in increasing order")
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    out = {"cases": [stability_case(c, args.ratios) for c in args.cases],
           "energy_limit": ENERGY_LIMIT, "seconds": time.perf_counter() - t0}
    if args.json:
        print(json.dumps(out, indent=1))
    else:
        for c in out["cases"]:
            print(f"{c['case']:>28}: set by {c['component']}, stable to "
                  f"{c['largest_stable_ratio']} x; then {c['first_failure']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
