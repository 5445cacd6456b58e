"""How the stratum unloads after an impact: stress, coordination and vertical velocity of
the grains on the impact's axis, the far field's motion and the coupled energy ledger, over
a fixed time after the launch (the run does not stop when the block rebounds).

    python benchmarks/unloading.py --json [--height 20] [--restitution 1] [--impedance paper]
                                          [--scale paper] [--seed 1] [--duration 0.11]

Measurement spheres of 0.25 m on the axis (depths 0.3 to 3.5 m below the surface the block
touches at the launch) and at x = 1.2 m (depths 0.6 and 2.0 m), those that fit in the DEM
box, every ``sample_every`` steps: sigma_zz [Pa], coordination [-] and the mass-weighted
vertical velocity of the grains whose centres are inside [m/s]; the far field's vertical
velocity at three nodes (the interface under the axis; the side interface, 0.5 m down; half
the far field's thickness L under the axis) [m/s]; the coupled ledger [J].

Prints one JSON object: {"scene", "commit", "seconds", "block", "probes", "nodes",
"energy", "t_end"} (and "history", every sample, with ``--history``). Each probe row holds
its geostatic sigma_zz (at the launch), its peak, the first time after the peak that its
grains move up, their largest upward speed, the time its stress falls below half the
geostatic one and its lowest coordination after the peak; times from the launch [s];
energies as changes since the launch [J] (largest, smallest, at the end).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

#: Depths of the axis probes below the surface [m], and the off-axis probes (x, depth) [m].
AXIS_DEPTHS = (0.3, 0.6, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5)
OFF_AXIS = ((1.2, 0.6), (1.2, 2.0))
PROBE_RADIUS = 0.25  # [m]


def probe_points(scene, surface: float) -> tuple[list[str], np.ndarray]:
    """The probes under ``surface`` [m] that fit in the DEM box (its top at z = 0, centred
    on the axis) [m]."""
    places = [(0.0, d) for d in AXIS_DEPTHS] + list(OFF_AXIS)
    places = [(x, d) for x, d in places if x + PROBE_RADIUS <= 0.5 * scene.dem_width
              and d + PROBE_RADIUS <= scene.dem_depth]
    names = [f"axis {d:g} m" if x == 0.0 else f"x {x:g} m, {d:g} m" for x, d in places]
    return names, np.array([(x, 0.0, surface - d) for x, d in places])


def node_points(scene) -> dict:
    """The far-field points whose nearest mesh node is watched [m]."""
    return {"interface_axis": (0.0, 0.0, -scene.dem_depth),
            "interface_side": (0.5 * scene.dem_width, 0.0, -0.5),
            "deep_axis": (0.0, 0.0, -scene.dem_depth - 0.5 * scene.thickness)}


def make_recorder(scene, far_field, surface: float):
    from rockimpact.measure.sphere import measure_spheres
    from rockimpact.roles import Recorder
    from rockimpact.triggers import Every

    names, points = probe_points(scene, surface)
    mesh_points = far_field.mesh.mesh.p.T
    nodes = {k: int(np.argmin(((mesh_points - np.array(c)) ** 2).sum(axis=1)))
             for k, c in node_points(scene).items()}
    every = scene.sample_every

    class UnloadingRecorder(Recorder):
        """Every ``every`` steps: the block, the probes, the nodes and the ledger."""

        def __init__(self):
            self.trigger = Every(steps=every)
            self.rows = []

        def record(self, s) -> None:
            p = s.particles
            row = {"t": s.time, "block_z": float(s.block.position[2]),
                   "block_vz": float(s.block.velocity[2]),
                   "energy": s.coupled_energy().as_dict(),
                   "nodes": {k: float(s.farfield.velocity[n, 2]) for k, n in nodes.items()}}
            probes = []
            for point, m in zip(points, measure_spheres(p, s.contacts, points, PROBE_RADIUS)):
                inside = ((p.position - point) ** 2).sum(axis=1) < PROBE_RADIUS**2
                mass = p.mass[inside]
                vz = float(mass @ p.velocity[inside, 2] / mass.sum()) if mass.size else 0.0
                probes.append((float(m.stress[2, 2]), float(m.coordination), vz))
            row["probes"] = probes
            self.rows.append(row)

    return names, UnloadingRecorder()


def first(mask: np.ndarray, t: np.ndarray):
    hits = np.flatnonzero(mask)
    return float(t[hits[0]]) if hits.size else None


def probe_summary(name: str, t: np.ndarray, szz: np.ndarray, coord: np.ndarray,
                  vz: np.ndarray) -> dict:
    """One probe's history reduced (compression negative in ``szz``)."""
    geostatic, peak = szz[0], int(np.argmin(szz))
    after = np.arange(t.size) > peak
    return {"probe": name, "geostatic_szz": float(geostatic), "peak_szz": float(szz[peak]),
            "t_peak": float(t[peak]), "t_moving_up": first(after & (vz > 0), t),
            "vz_up_max": float(vz.max()), "t_vz_up_max": float(t[np.argmax(vz)]),
            "vz_end": float(vz[-1]),
            "t_below_half_geostatic": first(after & (szz > 0.5 * geostatic), t),
            "coordination_min_after_peak": float(coord[after].min()) if after.any() else None}


def summarise(names, rows, t_launch: float) -> dict:
    t = np.array([r["t"] for r in rows]) - t_launch
    z = np.array([r["block_z"] for r in rows])
    vz = np.array([r["block_vz"] for r in rows])
    lowest = int(np.argmin(z))
    # the deepest point of the first contact: before the block first moves up (it may
    # come down again later, onto the grains thrown up)
    up = np.flatnonzero(vz > 0)
    first_contact = z[: max(int(up[0]), 1)] if up.size else z
    block = {"lowest_dz": float(z[lowest] - z[0]), "t_lowest": float(t[lowest]),
             "lowest_dz_before_moving_up": float(first_contact.min() - z[0]),
             "t_moving_up": first(vz > 0, t), "vz_up_max": float(vz.max()),
             "t_vz_up_max": float(t[np.argmax(vz)]), "vz_end": float(vz[-1])}
    h = np.array([r["probes"] for r in rows])  # (samples, probes, 3)
    probes = [probe_summary(name, t, h[:, k, 0], h[:, k, 1], h[:, k, 2])
              for k, name in enumerate(names)]
    nodes = {}
    for key in rows[0]["nodes"]:
        v = np.array([r["nodes"][key] for r in rows])
        down = int(np.argmin(v))
        nodes[key] = {"vz_min": float(v[down]), "t_vz_min": float(t[down]),
                      "t_moving_up": first((np.arange(t.size) > down) & (v > 0), t),
                      "vz_max": float(v.max()), "t_vz_max": float(t[np.argmax(v)])}
    energy = {}
    for key in rows[0]["energy"]:
        e = np.array([r["energy"][key] for r in rows]) - rows[0]["energy"][key]
        energy[key] = {"max": float(e.max()), "t_max": float(t[np.argmax(e)]),
                       "min": float(e.min()), "end": float(e[-1])}
    return {"block": block, "probes": probes, "nodes": nodes, "energy": energy,
            "t_end": float(t[-1])}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--height", type=float, default=20.0, help="fall height H [m]")
    ap.add_argument("--restitution", type=float, default=1.0, help="contacts' e_n [-]")
    ap.add_argument("--impedance", default="paper", help="the scene's impedance choice")
    ap.add_argument("--scale", default="paper", help="the scene's scale")
    ap.add_argument("--seed", type=int, default=1, help="the stratum's seed")
    ap.add_argument("--duration", type=float, default=0.11, help="from the launch [s]")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--history", action="store_true",
                    help="also print every sample (key 'history')")
    args = ap.parse_args()

    from rockimpact.io.results import git_commit
    from rockimpact.scenes.impact.runner import start_impact
    from rockimpact.scenes.impact.scene import ImpactScene
    from rockimpact.scenes.impact.stages import prepare
    from rockimpact.triggers import At

    scene = ImpactScene.from_dict({}, scale=args.scale, height=args.height,
                                  restitution=args.restitution, impedance=args.impedance,
                                  seed=args.seed)
    t0 = time.perf_counter()
    prepared = prepare(scene, progress=not args.json)
    sim = prepared.sim
    start = start_impact(prepared)
    names, recorder = make_recorder(scene, sim.farfield,
                                   surface=sim.block.position[2] - scene.block_radius)
    recorder.record(sim.snapshot())  # the launch: the geostatic state
    sim.recorders.append(recorder)
    sim.run(until=At(seconds=start.t_start + args.duration))
    result = {"scene": {"height": args.height, "restitution": args.restitution,
                        "impedance": args.impedance, "scale": args.scale, "seed": args.seed,
                        "n_grains": len(sim.particles)},
              "commit": git_commit(), "seconds": time.perf_counter() - t0,
              **summarise(names, recorder.rows, start.t_start)}
    if args.history:
        result["history"] = {"probes": names, "rows": recorder.rows}
    if args.json:
        print(json.dumps(result))
    else:
        json.dump(result, sys.stdout, indent=1)
        print()


if __name__ == "__main__":
    main()
