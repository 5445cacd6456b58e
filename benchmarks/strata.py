"""Stratum generation benchmark: pluviation wall time, and the stratum it makes, against grain
count; the seed-to-seed spread of the stratum (issues 3 and 14).

    python benchmarks/strata.py --json [--paper] [--spread N] [--reference] [--soft S]

Pluviates the paper's grains (D50 = 0.09 m, Cu = 1.5, mu0 = 0, fall 0.2 m, K_n/D = 90 MPa)
into boxes of growing size and prints {"rows": [{"size", "n_grains", "seconds", "steps",
"settling_time", "particle_steps_per_s", "e", "k0", "coordination", "p_wave_speed"}],
"threads"}. ``--paper`` adds the paper's 4 m x 4 m x 4 m stratum (141k grains).
``--spread N`` adds "spread": the demo box (2 x 2 x 1.5 m) for seeds 1..N by the default
procedure and by the reference one (:data:`REFERENCE`, the procedure of 2026-12-12), one
row each, and per procedure the mean, standard deviation and range of e, K0, coordination
and P-wave speed. ``--reference`` times the reference procedure in the rows too. ``--soft S``
adds the soft rain (``rain_stiffness`` = S) to the rows and, as a third procedure "soft", to
the spread.
The P-wave speed is measured as stage ii of the impact measures it (slabs at 25 % and 70 %
of the depth, the paper's law without dashpots).
Targets (issue 14): 11k grains in <= 20 s, the paper's stratum in <= 8 minutes (goal 5),
the stratum's e, K0, coordination and P-wave speed within the reference's seed spread.
"""

from __future__ import annotations

import argparse
import json
import sys

SIZES = [(1.0, 1.0, 0.8), (1.5, 1.5, 1.0), (2.0, 2.0, 1.3)]
DEMO = (2.0, 2.0, 1.5)
PAPER = (4.0, 4.0, 4.0)
D50, CU = 0.09, 1.5  #: the paper's grains [m], [-]
#: The pluviation of 2026-12-12 (Pluviation's options that changed since, at their old values:
#: a time step of 0.35 of the critical one, the Simulation's skin of 0.1 mean diameters).
REFERENCE = {"safety": 0.35, "skin_ratio": 0.1}
STATISTICS = ("e", "k0", "coordination", "p_wave_speed")


def p_wave_speed(packing, size) -> float:
    """The stratum's P-wave speed [m/s], measured as the impact's stage ii measures it."""
    from rockimpact import constants
    from rockimpact.dem.laws import LinearCoulomb
    from rockimpact.scenes.impact.stages import stratum_p_wave_speed

    width, _, depth = size
    law = LinearCoulomb(kn_over_d=constants.KN_OVER_D50, kt_ratio=constants.KT_RATIO,
                        friction=constants.FRICTION)
    return stratum_p_wave_speed(packing, law, width, depth, D50)


def generation_row(size, seed: int = 1, progress: bool = False, options=None) -> dict:
    from rockimpact.generate import PSD, Pluviation

    packing, report = Pluviation(PSD(D50, CU), size, **(options or {})).generate(
        seed, progress=progress)
    return {"size": list(size), "seed": seed, "options": options or {},
            "n_grains": report.n_grains, "seconds": report.seconds,
            "steps": report.steps, "settling_time": report.settling_time,
            "particle_steps_per_s": report.n_grains * report.steps / report.seconds,
            "e": report.void_ratio, "k0": report.k0, "coordination": report.coordination,
            "p_wave_speed": p_wave_speed(packing, size)}


def spread(rows) -> dict:
    """Mean, standard deviation (n - 1; NaN for one row) and range of :data:`STATISTICS`
    over ``rows``."""
    import numpy as np

    out = {}
    for key in STATISTICS:
        v = np.array([r[key] for r in rows])
        out[key] = {"mean": float(v.mean()),
                    "std": float(v.std(ddof=1)) if v.size > 1 else float("nan"),
                    "min": float(v.min()), "max": float(v.max())}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--paper", action="store_true", help="add the 4 m cube (minutes)")
    ap.add_argument("--spread", type=int, default=0, metavar="N",
                    help="seeds 1..N of the demo box, by each procedure")
    ap.add_argument("--reference", action="store_true",
                    help="time the reference procedure in the rows too")
    ap.add_argument("--soft", type=float, default=None, metavar="S",
                    help="add the soft rain of rain_stiffness S")
    args = ap.parse_args(argv)
    import numba

    soft = {} if args.soft is None else {"soft": {"rain_stiffness": args.soft}}
    procedures = {"default": {}, **({"reference": REFERENCE} if args.reference else {}), **soft}
    rows = []
    for size in SIZES + ([PAPER] if args.paper else []):
        for options in procedures.values():
            rows.append(generation_row(size, progress=size == PAPER, options=options))
            _say(rows[-1])
    out = {"rows": rows, "threads": numba.get_num_threads()}
    if args.spread:
        seeds = {}
        for name, options in {"default": {}, "reference": REFERENCE, **soft}.items():
            seeds[name] = []
            for seed in range(1, args.spread + 1):
                seeds[name].append(generation_row(DEMO, seed, options=options))
                _say(seeds[name][-1])
        out["spread"] = {"size": list(DEMO), "rows": seeds,
                         "statistics": {k: spread(v) for k, v in seeds.items()}}
    print(json.dumps(out, indent=1) if args.json else "")
    return 0


def _say(r) -> None:
    """One line per stratum on stderr (progress; the JSON goes to stdout)."""
    print(f"{r['n_grains']:>7} grains seed {r['seed']} {r['options'] or ''} "
          f"{r['seconds']:8.1f} s  e = {r['e']:.3f}  K0 = {r['k0']:.2f}  "
          f"Z = {r['coordination']:.2f}  vp = {r['p_wave_speed']:.0f} m/s", file=sys.stderr,
          flush=True)


if __name__ == "__main__":
    sys.exit(main())
