"""Restitution of damped collisions at the default time step, against the value the
dashpot is set from (reference/validation.md, V3).

    python benchmarks/restitution.py --json [--backend numba|numpy] [--safety 0.1]

Head-on collisions of D50 grains (r = 0.045 m, 2690 kg/m3), grain on grain and grain on a
fixed plane, for e = 0.2 ... 0.9 and three laws: linear with a constant k_n = 8.1e6 N/m
(22 steps per grain-grain contact at safety 0.1 of the undamped critical step), linear
with K_n/D = 90 MPa (31 steps) and Hertz-Mindlin (E = 70 MPa, nu = 0.25, at 5 m/s, about
20 steps). Each row: the measured rebound over e, the time step and the number of steps the
contact lasted, the run time. Uses the public API only, so the same script measures an
older commit.

Prints one JSON object: {"commit", "backend", "safety", "rows": [...]}.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

import numpy as np

RESTITUTIONS = (0.2, 0.3, 0.5, 0.7, 0.9)
RADIUS, DENSITY, GAP = 0.045, 2690.0, 3e-3  # [m], [kg/m3], [m]


def laws():
    from rockimpact import HertzMindlin, LinearCoulomb
    return {"linear k_n": (lambda e: LinearCoulomb(kn=8.1e6, restitution=e), 1.0),
            "linear K_n/D": (lambda e: LinearCoulomb(kn_over_d=90e6, restitution=e), 1.0),
            "Hertz-Mindlin": (lambda e: HertzMindlin(young=70e6, poisson=0.25,
                                                     restitution=e), 5.0)}


def collision(law, partner: str, speed: float, backend: str, safety: float) -> dict:
    """One collision from GAP apart at ``speed`` [m/s]: the rebound speed over ``speed``."""
    from rockimpact import At, ParticleState, Plane, Simulation
    if partner == "grain":
        x = RADIUS + 0.5 * GAP
        p = ParticleState.spheres([[-x, 0, 0], [x, 0, 0]], RADIUS, DENSITY,
                                  velocity=[[0.5 * speed, 0, 0], [-0.5 * speed, 0, 0]])
        sim = Simulation(p, law, gravity=(0, 0, 0), safety=safety, backend=backend)
    else:
        p = ParticleState.spheres([[0, 0, RADIUS + GAP]], RADIUS, DENSITY,
                                  velocity=[[0, 0, -speed]])
        sim = Simulation(p, law, planes=[Plane((0, 0, 0), (0, 0, 1))], gravity=(0, 0, 0),
                         safety=safety, backend=backend)

    def state():
        q = sim.particles
        order = np.argsort(q.ids)
        if partner == "grain":
            x, v = q.position[order, 0], q.velocity[order, 0]
            return x[1] - x[0] - 2 * RADIUS, v[1] - v[0]
        return q.position[0, 2] - RADIUS, q.velocity[0, 2]

    start, in_contact = time.perf_counter(), 0
    while True:
        sim.run(until=At(step=sim.step + 1))
        gap, separating = state()
        in_contact += gap < 0
        if separating > 0 and gap > GAP:
            break
    return {"rebound": separating / speed, "dt": sim.dt, "dt_critical": sim.dt_critical,
            "contact_steps": int(in_contact), "seconds": time.perf_counter() - start}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print the JSON object (default)")
    ap.add_argument("--backend", default="numba", choices=("numba", "numpy"))
    ap.add_argument("--safety", type=float, default=0.1,
                    help="fraction of the critical step [-] (the default 0.1)")
    args = ap.parse_args(argv)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    rows = []
    for name, (make, speed) in laws().items():
        for partner in ("grain", "wall"):
            for e in RESTITUTIONS:
                r = collision(make(e), partner, speed, args.backend, args.safety)
                rows.append({"law": name, "partner": partner, "restitution": e,
                             "measured_over_set": r["rebound"] / e, **r})
                print(f"{name:14s} {partner:5s} e={e:.1f}: {r['rebound']:.4f} "
                      f"({100 * (r['rebound'] / e - 1):+.2f} %), {r['contact_steps']} steps",
                      file=sys.stderr)
    print(json.dumps({"commit": commit, "backend": args.backend, "safety": args.safety,
                      "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
