"""
After the block leaves: the stratum's free flight
=================================================

The demo-scale coupled impact (12,750 grains, H = 4.9 m), run on for 60 ms after the block
has left the soil. The measurement spheres then record the stress and the coordination
number falling almost to zero, as the paper reports for its high-energy impacts (Sect. 5.2,
Fig. 9b). The grains show why: the contacts, linear springs with no dashpots, give back the
strain energy the impact stored in them, and the upper stratum is thrown up and flies. Its
mean vertical velocity then falls at about g, as in free flight, and under gravity alone a
contact's overlap is a few micrometres, a thousandth of the heave. Contact dashpots
(``restitution = 0.5``) do not prevent it.
"""

import os

import numpy as np

from rockimpact.scenes import impact
from rockimpact.triggers import At

SMOKE = bool(os.environ.get("ROCKIMPACT_SMOKE"))
if SMOKE:  # a 1 m box of the paper's grains and a 60 kg block, so the gallery builds fast
    scene = impact.ImpactScene(height=1.0, block_radius=0.2, block_mass=60.0, dem_width=1.0,
                               dem_depth=0.5, thickness=0.5, equilibrium_time=0.01,
                               max_time=0.03)
    after, chunk = 0.01, 0.002
else:
    scene = impact.ImpactScene.from_dict({}, scale="demo")
    after, chunk = 0.06, 0.0025

prepared = impact.prepare(scene)
sim, grains = prepared.sim, prepared.sim.particles
# the upper layer away from the block, by permanent id (rows are re-sorted in space)
by_id = np.argsort(grains.ids)
z_start = grains.position[by_id, 2].copy()
aside = (z_start > -0.3 * scene.dem_depth) & (
    np.hypot(*grains.position[by_id, :2].T) > 0.4 * scene.dem_width)


def upper_layer():
    """Mean heave [m] and vertical velocity [m/s] of the upper layer aside the block."""
    rows = np.argsort(grains.ids)[aside]
    return (float(np.mean(grains.position[rows, 2] - z_start[aside])),
            float(np.mean(grains.velocity[rows, 2])))


result = impact.run(scene, prepared=prepared)
t_leave = sim.time
times, heave, velocity = [], [], []
while sim.time < t_leave + after:
    h, v = upper_layer()
    times.append(sim.time), heave.append(h), velocity.append(v)
    sim.run(until=At(seconds=sim.time + chunk))
slope = np.polyfit(times, velocity, 1)[0]
print(f"block left at {t_leave * 1e3:.1f} ms; the upper layer aside rose {max(heave) * 1e3:.1f} "
      f"mm, its vertical velocity changing at {slope:.1f} m/s2 (free flight: -9.81)")

if __name__ == "__main__" or os.environ.get("SPHINX_GALLERY"):
    import matplotlib.pyplot as plt

    probes = result.tables["probes"]
    fig, ax = plt.subplots(1, 3, figsize=(11, 3.4))
    tp = probes["t"] * 1e3
    ax[0].plot(tp, -probes["sigma_z_0"] / 1e3)
    ax[0].set(xlabel="t [ms]", ylabel=r"$-\sigma_z$ under the block [kPa]", yscale="symlog")
    ax[1].plot(tp, probes["coordination_0"])
    ax[1].set(xlabel="t [ms]", ylabel="coordination under the block")
    ax[2].plot(np.array(times) * 1e3, np.array(heave) * 1e3, label="heave [mm]")
    ax[2].plot(np.array(times) * 1e3, np.array(velocity) * 1e3 / 50, label="v_z / 50 [mm/s]")
    ax[2].set(xlabel="t [ms]", title="upper layer aside the block")
    ax[2].legend()
    for a in ax:
        a.axvline(t_leave * 1e3, color="0.6", ls=":")
    fig.tight_layout()
    plt.show()
