"""BIMPAM benchmark: seconds per impact (one solve with its history) and impacts per second
(batch, summaries only), and run time against error for the time step.

    python benchmarks/bimpam.py --json [--batch 10000]

Prints {"single": {theta0_deg: seconds per impact}, "single_mean_seconds",
"mean_ms_per_impact", "batch_impacts", "batch_seconds", "impacts_per_second", "threads",
"rows": [{"dt", "seconds", "a_z_peak_g", "error"}]}: the error of a_z,peak at theta0 =
20 deg against dt = 1.25e-6 s.
Targets (issue 14): <= 1 ms per impact at every theta0; 10^4 impacts in <= 5 s on this
machine.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--batch", type=int, default=10_000)
    args = ap.parse_args()

    import numba

    from rockimpact.macro import BIMPAM, Launch

    model = BIMPAM()
    model.solve(Launch(height=4.9, theta0=0.3))          # compile
    model.solve_many([9.8, 9.8], [0.0, 0.3])
    single = {}
    for deg in (0, 20, 40, 60):
        launch = Launch(height=4.9, theta0=math.radians(deg))
        runs = []
        for _ in range(5):
            t0 = time.perf_counter()
            model.solve(launch)
            runs.append(time.perf_counter() - t0)
        single[deg] = min(runs)
    rng = np.random.default_rng(0)
    heights = rng.uniform(2.0, 40.0, args.batch)
    thetas = np.radians(rng.uniform(0.0, 60.0, args.batch))
    t0 = time.perf_counter()
    out = model.solve_many(np.sqrt(2 * 9.81 * heights), thetas)
    batch = time.perf_counter() - t0
    assert np.isfinite(out["a_z_peak_g"]).all()

    launch = Launch(height=4.9, theta0=math.radians(20))
    exact = BIMPAM(dt=1.25e-6).solve(launch).summary.a_z_peak_g
    rows = []
    for dt in (4e-5, 2e-5, 1e-5, 5e-6, 2.5e-6):
        m = BIMPAM(dt=dt)
        m.solve(launch)
        t0 = time.perf_counter()
        a = m.solve(launch).summary.a_z_peak_g
        rows.append({"dt": dt, "seconds": time.perf_counter() - t0, "a_z_peak_g": a,
                     "error": abs(a - exact) / exact})
    mean = float(np.mean(list(single.values())))
    result = {"single": single, "single_mean_seconds": mean, "mean_ms_per_impact": 1e3 * mean,
              "batch_impacts": args.batch, "batch_seconds": batch,
              "impacts_per_second": args.batch / batch, "threads": numba.get_num_threads(),
              "rows": rows}
    if args.json:
        print(json.dumps(result))
    else:
        for k, v in result.items():
            print(f"{k:>20}: {v}")


if __name__ == "__main__":
    main()
