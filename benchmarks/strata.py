"""Stratum generation benchmark: pluviation wall time against grain count (issue 3).

    python benchmarks/strata.py --json [--paper]

Pluviates the paper's grains (D50 = 0.09 m, Cu = 1.5, mu0 = 0, fall 0.2 m, K_n/D = 90 MPa)
into boxes of growing size and prints {"rows": [{"size", "n_grains", "seconds", "steps",
"settling_time", "particle_steps_per_s", "e", "k0", "coordination"}], "threads"}.
``--paper`` adds the paper's 4 m x 4 m x 4 m stratum (about 100k grains).
Targets (issue 3): 10k grains in under a minute, the paper's stratum in under 15 minutes.
"""

from __future__ import annotations

import argparse
import json
import sys

SIZES = [(1.0, 1.0, 0.8), (1.5, 1.5, 1.0), (2.0, 2.0, 1.3)]
PAPER = (4.0, 4.0, 4.0)


def generation_row(size, seed: int = 1, progress: bool = False) -> dict:
    from rockimpact.generate import PSD, Pluviation

    _, report = Pluviation(PSD(0.09, 1.5), size).generate(seed, progress=progress)
    return {"size": list(size), "n_grains": report.n_grains, "seconds": report.seconds,
            "steps": report.steps, "settling_time": report.settling_time,
            "particle_steps_per_s": report.n_grains * report.steps / report.seconds,
            "e": report.void_ratio, "k0": report.k0, "coordination": report.coordination}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--paper", action="store_true", help="add the 4 m cube (about 15 min)")
    args = ap.parse_args(argv)
    import numba

    sizes = SIZES + ([PAPER] if args.paper else [])
    rows = []
    for size in sizes:
        rows.append(generation_row(size, progress=args.paper and size == PAPER))
        if not args.json:
            r = rows[-1]
            print(f"{r['n_grains']:>7} grains {r['seconds']:8.1f} s  e = {r['e']:.3f}", file=sys.stderr)
    out = {"rows": rows, "threads": numba.get_num_threads()}
    print(json.dumps(out, indent=1) if args.json else "")
    return 0


if __name__ == "__main__":
    sys.exit(main())
