"""
After the block leaves: the stratum's free flight
=================================================

The coupled impact, run on after the block has left the soil. The measurement spheres then
record the stress and the coordination number falling almost to zero. The grains show why:
the contacts, linear springs with no dashpots, give back the strain energy the impact stored
in them, the upper stratum is thrown up, and its mean vertical velocity then falls at about
g, as in free flight. Under gravity alone a contact's overlap is a few micrometres, far less
than the layer's rise.

The gallery runs a small scene (a 1 m box, a 60 kg block from 1 m, 10 ms past the rebound)
so that it builds fast; ``python plot_03_stratum_rebound.py`` runs the demo scale (12,750
grains, H = 4.9 m, 60 ms past the rebound), whose output docs/impact.rst quotes.
``--restitution 0.5`` adds contact dashpots, ``--farfield rigid`` fixed walls.
"""

import argparse
import os

import numpy as np

from rockimpact.farfield import far_field_names
from rockimpact.scenes import impact
from rockimpact.triggers import At

SMOKE = bool(os.environ.get("ROCKIMPACT_SMOKE"))
parser = argparse.ArgumentParser(description="the stratum after the block leaves")
parser.add_argument("--restitution", type=float, default=1.0)
parser.add_argument("--farfield", default="fe", choices=far_field_names())
args = parser.parse_args([] if SMOKE else None)  # under pytest/sphinx: the defaults
options = {"restitution": args.restitution, "farfield": args.farfield}
if SMOKE:
    scene = impact.ImpactScene(height=1.0, block_radius=0.2, block_mass=60.0, dem_width=1.0,
                               dem_depth=0.5, thickness=0.5, equilibrium_time=0.01,
                               max_time=0.03, **options)
    after, chunk = 0.01, 0.001
else:
    scene = impact.ImpactScene.from_dict(options, scale="demo")
    after, chunk = 0.06, 0.0025

prepared = impact.prepare(scene)
sim, grains = prepared.sim, prepared.sim.particles
surface = sim.block.position[2] - scene.block_radius  # the block rests on the stratum


def mean_overlap(among):
    """Mean overlap [m] of the grain-grain contacts whose grains are both ``among`` (a mask
    over rows), from the simulation's contact list."""
    i, j = sim.contacts.pair_rows(), sim.contacts.partners
    x, r = grains.position, grains.radius
    overlap = (r[i] + r[j] - np.linalg.norm(x[j] - x[i], axis=1))[among[i] & among[j]]
    return float(np.mean(overlap[overlap > 0]))


# the upper layer away from the block, by permanent id (rows are re-sorted in space)
by_id = np.argsort(grains.ids)
z_start = grains.position[by_id, 2]
upper = z_start > surface - 0.3 * scene.dem_depth
aside = upper & (np.hypot(*grains.position[by_id, :2].T) > 0.4 * scene.dem_width)
rows_upper = np.zeros(len(grains), bool)
rows_upper[by_id[upper]] = True
overlap_upper = mean_overlap(rows_upper)

result = impact.run(scene, prepared=prepared)
block = result.tables["block"]
t_contact, t_leave = block["t"][0], sim.time
left = sim.block.velocity[2] > 0 and not np.any(sim.block.force)
z_leave = grains.position[np.argsort(grains.ids)[aside], 2]


def upper_layer():
    """Rise since the block left [m], mean vertical velocity [m/s] of the upper layer aside
    the block, and the grains' kinetic energy [J]."""
    rows = np.argsort(grains.ids)[aside]
    kinetic = 0.5 * float(np.sum(grains.mass * np.sum(grains.velocity**2, axis=1)))
    return (float(np.mean(grains.position[rows, 2] - z_leave)),
            float(np.mean(grains.velocity[rows, 2])), kinetic)


times, rise, velocity, kinetic = [], [], [], []
while sim.time < t_leave + after:
    for series, value in zip((times, rise, velocity, kinetic), (sim.time, *upper_layer())):
        series.append(value)
    sim.run(until=At(seconds=sim.time + chunk))
times, rise, velocity = np.array(times), np.array(rise), np.array(velocity)
falling = slice(0, max(int(np.argmin(velocity)), 2) + 1)  # until the layer lands
deceleration = -np.polyfit(times[falling], velocity[falling], 1)[0]
probes = result.tables["probes"]
last = len(impact.probe_centres(scene, surface)) - 1  # the coordination probe
coordination = probes[f"coordination_{last}"]
ms = 1e3
print(f"block {'left' if left else 'still touching'} at {(t_leave - t_contact) * ms:.1f} ms "
      f"after first contact (restitution {scene.restitution:g}, far field {scene.farfield})")
print(f"upper layer aside the block: {velocity[0]:+.3f} m/s as the block leaves, rises "
      f"{rise.max() * ms:.2f} mm more, decelerating at {deceleration:.1f} m/s2 (g = 9.81) "
      f"until {(times[falling][-1] - t_contact) * ms:.0f} ms")
print(f"mean overlap under gravity in the upper layer before the impact: "
      f"{overlap_upper * 1e6:.1f} um; grains' kinetic energy {kinetic[0]:.0f} J as the block "
      f"leaves, {kinetic[-1]:.0f} J at the end")
print(f"coordination at z/R = -1.78: {coordination[0]:.2f} before, {np.min(coordination):.2f} "
      f"at least, {coordination[-1]:.2f} at the end ({(probes['t'][-1] - t_contact) * ms:.0f} ms)")

if __name__ == "__main__" or os.environ.get("SPHINX_GALLERY"):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(11, 3.4))
    tp = (probes["t"] - t_contact) * ms
    ax[0].plot(tp, -probes["sigma_z_0"] / 1e3)
    ax[0].set(xlabel="t after first contact [ms]", ylabel=r"$-\sigma_z$ at z/R = -1.33 [kPa]",
              yscale="symlog")
    ax[1].plot(tp, coordination)
    ax[1].set(xlabel="t after first contact [ms]", ylabel="coordination at z/R = -1.78")
    tl = (times - t_contact) * ms
    ax[2].plot(tl, rise * ms, label="rise since the block left [mm]")
    ax[2].plot(tl, velocity * ms / 50, label="$v_z$ / 50 [mm/s]")
    ax[2].set(xlabel="t after first contact [ms]", title="upper layer aside the block")
    ax[2].legend(fontsize=8)
    for a in ax:
        a.axvline((t_leave - t_contact) * ms, color="0.6", ls=":")
    fig.tight_layout()
    plt.show()
