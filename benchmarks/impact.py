"""Where the coupled impact's time goes, against the raw DEM's speed, in one process.

    python benchmarks/impact.py --json [--scale demo|paper] [--farfield fe] [--raw-steps N]

Runs the coupled impact (stratum from the cache, pluviated the first time) and then the
standard 25k bed for ``--raw-steps`` steps, and prints one JSON line: the impact's steps,
seconds and time per phase (``phase_seconds``, also per step in ms), its
``coupled_psteps_per_s`` (grains x steps / seconds), the bed's ``raw_psteps_per_s``, their
``ratio``, stage iii's steps and seconds (computed, not read from a kept state), a_z,peak
and u_z,max (so a faster run shows it computes the same impact).
"""

from __future__ import annotations

import argparse

import dem_throughput


def run(scale: str = "demo", farfield: str = "fe", raw_steps: int = 2000) -> dict:
    from rockimpact.scenes import impact as im

    scene = im.ImpactScene.from_dict({"farfield": farfield}, scale=scale)
    prepared = im.prepare(scene, reuse_equilibrium=False)  # stage iii timed, not read
    stages = prepared.stages
    result = im.run(scene, prepared=prepared)
    r, s = result.report, result.summary
    steps = max(r["steps"], 1)
    raw = dem_throughput.run("25k", raw_steps)
    return {
        "scale": scale, "farfield": farfield, "n_grains": r["n_grains"],
        "steps": r["steps"], "seconds": r["seconds"], "rebuilds": r["rebuilds"],
        "phase_seconds": r["phase_seconds"],
        "phase_ms_per_step": {k: 1e3 * v / steps for k, v in r["phase_seconds"].items()},
        "coupled_psteps_per_s": r["psteps_per_s"],
        "raw_psteps_per_s": raw["particle_steps_per_s"],
        "ratio": r["psteps_per_s"] / raw["particle_steps_per_s"],
        "stage_iii_steps": stages["equilibrium_steps"],
        "stage_iii_seconds": stages["equilibrium_seconds"],
        "a_z_peak_g": s.a_z_peak_g, "u_z_max": s.u_z_max, "e_z": s.e_z,
        "threads": raw["threads"], "threading_layer": raw["threading_layer"],
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scale", choices=["demo", "paper"], default="demo")
    ap.add_argument("--farfield", default="fe")
    ap.add_argument("--raw-steps", type=int, default=2000)
    ap.add_argument("--json", action="store_true", help="print one JSON line")
    args = ap.parse_args(argv)
    dem_throughput.print_result(run(args.scale, args.farfield, args.raw_steps), args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
