"""Where the coupled impact's time goes, against the raw DEM's speed, in one process.

    python benchmarks/impact.py --json [--scale demo|paper] [--farfield fe] [--raw-steps N]
                                      [--fast-skin F]

Runs the coupled impact (stratum from the cache, pluviated the first time) and then the
standard 25k bed for ``--raw-steps`` steps, and prints one JSON line: the impact's steps,
seconds and time per phase (``phase_seconds``, also per step in ms), its
``coupled_psteps_per_s`` (grains x steps / seconds), the bed's ``raw_psteps_per_s``, their
``ratio``, stage iii's steps and seconds (computed, not read from a kept state), a_z,peak
and u_z,max (so a faster run shows it computes the same impact). Per listed pair too: the
impact's and the bed's pair-steps (the pairs in the Verlet list, summed over the steps),
their listed pairs per grain, and ``pair_ratio``, the coupled pair-steps/s over the bed's:
the pair kernel's cost is per listed pair, and a pluviated stratum lists more pairs a
grain than the bed. ``--fast-skin`` sets the scene key ``fast_skin`` (the fast grains' own
Verlet skins; 1: one skin for all), to time it against the default on the same code.
"""

from __future__ import annotations

import argparse

import dem_throughput
import numpy as np


def run(scale: str = "demo", farfield: str = "fe", raw_steps: int = 2000,
        fast_skin: float | None = None) -> dict:
    from rockimpact.scenes import impact as im

    keys = {"farfield": farfield}
    if fast_skin is not None:
        keys["fast_skin"] = fast_skin
    scene = im.ImpactScene.from_dict(keys, scale=scale)
    prepared = im.prepare(scene, reuse_equilibrium=False)  # stage iii timed, not read
    stages = prepared.stages
    lists = _list_lengths(prepared.sim)
    result = im.run(scene, prepared=prepared)
    r, s = result.report, result.summary
    steps = max(r["steps"], 1)
    pair_steps = lists.pair_steps(prepared.sim.step - r["steps"], prepared.sim.step)
    raw = dem_throughput.run("25k", raw_steps)
    raw_pair_steps = raw["n_pairs"] * raw["steps"]  # a quasi-static bed: one list throughout
    return {
        "scale": scale, "farfield": farfield, "fast_skin": r["fast_skin"],
        "n_grains": r["n_grains"],
        "steps": r["steps"], "seconds": r["seconds"], "rebuilds": r["rebuilds"],
        "phase_seconds": r["phase_seconds"],
        "phase_ms_per_step": {k: 1e3 * v / steps for k, v in r["phase_seconds"].items()},
        "coupled_psteps_per_s": r["psteps_per_s"],
        "raw_psteps_per_s": raw["particle_steps_per_s"],
        "ratio": r["psteps_per_s"] / raw["particle_steps_per_s"],
        "pairs_per_grain": pair_steps / (steps * r["n_grains"]),
        "raw_pairs_per_grain": raw["n_pairs"] / raw["n_particles"],
        "coupled_pair_steps_per_s": pair_steps / r["seconds"],
        "raw_pair_steps_per_s": raw_pair_steps / raw["seconds"],
        "pair_ratio": (pair_steps / r["seconds"]) / (raw_pair_steps / raw["seconds"]),
        "stage_iii_steps": stages["equilibrium_steps"],
        "stage_iii_seconds": stages["equilibrium_seconds"],
        "a_z_peak_g": s.a_z_peak_g, "u_z_max": s.u_z_max, "e_z": s.e_z,
        "threads": raw["threads"], "threading_layer": raw["threading_layer"],
    }


class _ListLengths:
    """The Verlet list's length from each rebuild of ``sim`` on (the list changes only
    there): ``steps`` [k] is the first step that uses ``pairs`` [k]."""

    def __init__(self, sim):
        self.sim, self.steps, self.pairs = sim, [sim.step + 1], [sim.contacts.n_pairs]

    def after_rebuild(self) -> None:
        self.steps.append(self.sim.step + 1)  # the rebuild is the start of the next step
        self.pairs.append(self.sim.contacts.n_pairs)

    def pair_steps(self, first: int, last: int) -> int:
        """The listed pairs summed over steps first + 1 ... last."""
        steps = np.arange(first + 1, last + 1)
        at = np.searchsorted(np.array(self.steps), steps, side="right") - 1
        return int(np.sum(np.array(self.pairs)[at]))


def _list_lengths(sim) -> _ListLengths:
    """Follow the lengths of ``sim``'s Verlet list from now on."""
    lengths, rebuild = _ListLengths(sim), sim.neighbours.rebuild

    def rebuild_and_count(*args, **kwargs):
        rebuild(*args, **kwargs)
        lengths.after_rebuild()

    sim.neighbours.rebuild = rebuild_and_count
    return lengths


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scale", choices=["demo", "paper"], default="demo")
    ap.add_argument("--farfield", default="fe")
    ap.add_argument("--raw-steps", type=int, default=2000)
    ap.add_argument("--fast-skin", type=float, default=None,
                    help="the scene key fast_skin [-] (default: the scene's, 2)")
    ap.add_argument("--json", action="store_true", help="print one JSON line")
    args = ap.parse_args(argv)
    dem_throughput.print_result(run(args.scale, args.farfield, args.raw_steps, args.fast_skin),
                                args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
