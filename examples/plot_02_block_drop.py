"""
A block dropped into a settled bed
==================================

The demo scene: the paper's block (R = 0.45 m, m = 850 kg) falls H = 4.9 m (V0 = 9.8 m/s)
onto the shipped bed of 25,200 grains (D50 = 0.09 m, Cu = 1.5) with the paper's contact
law, inside a rigid box. The deceleration peaks after about 15 ms; the penetration then
stalls and creeps on, as the paper describes for its DEM model (Sect. 5.2). The docs build
runs the first 30 ms without settling the bed (``ROCKIMPACT_SMOKE``); ``python
examples/plot_02_block_drop.py`` settles it for 20 ms and runs 150 ms.
"""

import os

from rockimpact.scenes import drop

SMOKE = bool(os.environ.get("ROCKIMPACT_SMOKE"))
scene = drop.DropScene(settle_time=0.0 if SMOKE else 0.02, max_time=0.03 if SMOKE else 0.15)
result = drop.run(scene)
block, energy, summary = result.block, result.energy, result.summary
print(f"a_z,peak = {summary.a_z_peak_g:.1f} g, u_z,max = {summary.u_z_max * 1e3:.0f} mm, "
      f"ledger error {summary.energy_error:.1e} of E_kin,in")

if __name__ == "__main__" or os.environ.get("SPHINX_GALLERY"):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(9, 3.5))
    t = (block["t"] - block["t"][0]) * 1e3
    ax[0].plot(t, block["az"] / 9.81)
    ax[0].set(xlabel="t [ms]", ylabel="$a_z$ [g]")
    et = (energy["t"] - energy["t"][0]) * 1e3
    ax[1].stackplot(et, energy["kinetic"] - energy["kinetic"].min(), energy["elastic"],
                    energy["friction"], labels=["kinetic (above min)", "elastic", "friction"])
    ax[1].set(xlabel="t [ms]", ylabel="energy [J]")
    ax[1].legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    plt.show()
