"""The cost of crushable grains (issue 18): the criterion on a bed where nothing breaks, and
a crushable impact against the same impact unbreakable, each pair in one process, timed in
alternation.

    python benchmarks/crushing.py --json [--repeats N] [--threads T]

1. The standard 25k-grain bed (benchmarks/dem_throughput.py's scene) under a Hertz-Mindlin
   law, with and without :class:`~rockimpact.dem.crushing.Breakage` of infinite strength
   (the criterion runs every step, nothing breaks): particle-steps/s of each and their
   ratio, the criterion's share of the step.
2. The small crushable impact of ``tests/test_crushing.py`` (about 1,000 Hertzian grains,
   G = 1 GPa, a 60 kg block from 4 m), crushable and unbreakable on the same packing
   (stratum cached): run time, steps, particle-steps/s, breaks, a_z,peak and u_z,max.

Prints {"bed": {...}, "impact": {...}, "threads"}.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

BED_STEPS, BED_WARMUP = 1000, 100
#: The small crushable scene (tests/helpers.py's, from 4 m straight down)
IMPACT = {"height": 4.0, "theta0": 0.0, "block_radius": 0.2, "block_mass": 60.0,
          "dem_width": 1.0, "dem_depth": 0.5, "thickness": 0.5, "element_size": 0.5,
          "equilibrium_time": 0.01, "max_time": 0.03, "contact": "hertz",
          "grain_shear_modulus": 1e9, "crushable": 1, "sigma_lim0": 0.4e9,
          "strength_d0": 0.09, "comminution_limit": 0.04}


def bed_run(crushable: bool) -> dict:
    """The 25k bed under Hertz-Mindlin (G = 10 GPa), with or without the criterion."""
    from rockimpact import At, Simulation
    from rockimpact.dem.crushing import Breakage, GrainStrength
    from rockimpact.dem.laws import HertzMindlin
    from rockimpact.scenes.bed import load_bed

    particles, planes = load_bed("25k", rotation=True)
    law = HertzMindlin(young=25e9, poisson=0.25, friction=0.3)
    ops = [Breakage(GrainStrength(math.inf, 0.09), 0.01)] if crushable else []
    sim = Simulation(particles, law, planes=planes, safety=0.2, skin=0.009, operations=ops,
                     max_initial_overlap=0.2)
    sim.run(until=At(step=BED_WARMUP))
    t0, op0 = time.perf_counter(), sim.phase_seconds["operations"]
    sim.run(until=At(step=BED_WARMUP + BED_STEPS))
    seconds = time.perf_counter() - t0
    return {"seconds": seconds, "particle_steps_per_s": len(sim.particles) * BED_STEPS / seconds,
            "criterion_share": (sim.phase_seconds["operations"] - op0) / seconds}


def impact_run(crushable: int) -> dict:
    from rockimpact.scenes import impact as im

    t0 = time.perf_counter()
    run = im.run(im.ImpactScene.from_dict({**IMPACT, "crushable": crushable}))
    out = {"seconds": time.perf_counter() - t0, "impact_seconds": run.report["seconds"],
           "steps": run.report["steps"], "psteps_per_s": run.report["psteps_per_s"],
           "a_z_peak_g": run.summary.a_z_peak_g, "u_z_max": run.summary.u_z_max,
           "n_grains": run.report["n_grains"], "dt": run.report["dt"]}
    if "breakage" in run.report:
        out["breaks"] = run.report["breakage"]["breaks"]
    return out


def main(argv=None) -> int:
    import numba

    from rockimpact.parallel import threading_report

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--repeats", type=int, default=2, help="alternations of each pair")
    ap.add_argument("--threads", type=int, default=None)
    args = ap.parse_args(argv)
    if args.threads:
        numba.set_num_threads(args.threads)
    impact_run(0)  # pluviates (or reads) the stratum and compiles, untimed
    bed = {"with": [], "without": []}
    impact = {"crushable": [], "unbreakable": []}
    for _ in range(args.repeats):
        bed["without"].append(bed_run(False))
        bed["with"].append(bed_run(True))
        impact["unbreakable"].append(impact_run(0))
        impact["crushable"].append(impact_run(1))
    ratio = [w["particle_steps_per_s"] / o["particle_steps_per_s"]
             for w, o in zip(bed["with"], bed["without"])]
    out = {"bed": {**bed, "ratio_with_over_without": ratio},
           "impact": impact, **threading_report()}
    print(json.dumps(out, indent=1) if args.json else out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
