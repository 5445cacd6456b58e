"""DEM throughput on the standard settled bed (the scene LAMMPS, LIGGGHTS and YADE were
timed on; docs/performance.rst, "The benchmark bed").

    python benchmarks/dem_throughput.py --json [--bed 100k] [--steps N] [--threads T]

Prints {"n_particles", "steps", "seconds", "particle_steps_per_s", "threads",
"threading_layer", "kinetic_energy", ...}. Peers on a 2-vCPU machine: LAMMPS
gran/hooke/history 7.1e6 p-steps/s on 1 rank, 13.1e6 on 2; kinetic energy after 2,200 steps
0.79-0.82 J in every code.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from rockimpact.scenes.bed import BENCHMARK_LAW, load_bed


def run(bed: str = "25k", steps: int | None = None, warmup: int = 200, backend: str = "numba",
        threads: int | None = None) -> dict:
    import numba

    from rockimpact import Simulation
    from rockimpact.parallel import threading_report

    if threads:
        numba.set_num_threads(threads)
    steps = steps or (2000 if bed == "25k" else 500)
    particles, planes = load_bed(bed, rotation=True)
    sim = Simulation(particles, BENCHMARK_LAW, planes=planes, dt=2e-5, skin=0.009,
                     backend=backend, max_initial_overlap=0.2)
    sim.run(until=_steps(sim, warmup))
    rebuilds0 = sim.neighbours.rebuilds
    t0 = time.perf_counter()
    sim.run(until=_steps(sim, steps))
    seconds = time.perf_counter() - t0
    p = sim.particles
    out = {
        "bed": bed,
        "n_particles": len(p),
        "steps": steps,
        "seconds": seconds,
        "particle_steps_per_s": len(p) * steps / seconds,
        "kinetic_energy": 0.5 * float(np.sum(p.mass * np.sum(p.velocity**2, axis=1))),
        "n_pairs": sim.contacts.n_pairs,
        "rebuilds_timed": sim.neighbours.rebuilds - rebuilds0,
        "backend": backend,
    }
    out.update(threading_report())
    return out


def _steps(sim, n):
    from rockimpact import At

    return At(step=sim.step + n)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bed", choices=["25k", "100k"], default="25k")
    ap.add_argument("--steps", type=int, default=None)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--backend", choices=["numba", "numpy"], default="numba")
    ap.add_argument("--json", action="store_true", help="print one JSON line")
    args = ap.parse_args(argv)
    print_result(run(args.bed, args.steps, backend=args.backend, threads=args.threads),
                 args.json)
    return 0


def print_result(result: dict, as_json: bool) -> None:
    """One JSON line, or one ``key: value`` line per entry."""
    if as_json:
        print(json.dumps(result))
    else:
        for k, v in result.items():
            print(f"{k:>22}: {v}")


if __name__ == "__main__":
    sys.exit(main())
