"""
A grain crushed between platens
===============================

A sand grain upscaled 250 times, as the paper's Appendix B upscales Fontainebleau sand
(d = 0.21 mm x 250 = 52.5 mm; Hertz-Mindlin, G = 10 GPa, nu = 0.25), sits on a rigid floor
under a platen (a grain of prescribed motion) that presses down at 0.5 m/s. It breaks when
the mean Hertz pressure of its contact reaches its strength sigma_lim = 2.6 GPa
(:mod:`rockimpact.dem.crushing`; the values are the placeholders of crushing.md 6.3, not a
calibration):

    F_lim = pi^3 sigma_lim^3 (3 r / (4 E*))^2,   E* = E / (1 - nu^2)

and is replaced by the 14 inscribed fragments of the hexlet split, which keep 52 % of its
mass; the rest is the fines, booked with the energy they carry. The force against the
platen's travel follows Hertz's F = 4/3 E* sqrt(r) delta^1.5 up to F_lim, then drops.
"""

import math
import os

import numpy as np

from rockimpact import ParticleState, Simulation
from rockimpact.dem.crushing import Breakage, GrainStrength, limit_force
from rockimpact.dem.laws import HertzMindlin
from rockimpact.dem.walls import Plane
from rockimpact.roles import Recorder
from rockimpact.state import FIXED

r, speed, sigma = 0.02625, 0.5, 2.6e9
young, nu = 25e9, 0.25
law = HertzMindlin(young=young, poisson=nu, friction=0.3, restitution=0.3)
grains = ParticleState.spheres([(0, 0, r), (0, 0, 3 * r + 1e-4)], r, 2650.0, rotation=False)
grains.flags[1] |= FIXED  # the platen
grains.velocity[1] = (0, 0, -speed)
breakage = Breakage(GrainStrength(sigma, 2 * r, size_exp=0.3, variability=0.0),
                    comminution_limit=0.25 * 2 * r, capacity=100, seed=1)


class PlatenForce(Recorder):
    """The platen's travel [m] and the force the grain pushes it with [N]."""

    def __init__(self):
        self.travel, self.force = [], []

    def record(self, snap):
        platen = int(np.flatnonzero(snap.particles.flags & FIXED)[0])
        self.travel.append(3 * r + 1e-4 - snap.particles.position[platen, 2])
        self.force.append(snap.particles.force[platen, 2])


platen = PlatenForce()
sim = Simulation(grains, law, planes=[Plane((0, 0, 0), (0, 0, 1))], gravity=(0, 0, 0),
                 safety=0.1, operations=[breakage], recorders=[platen])
e_star = law.effective_moduli("rigid")[0]
F_LIM = float(limit_force(sigma, r, e_star))
DELTA_LIM = r * (3 * math.pi * sigma / (4 * e_star)) ** 2
sim.run(until=(1e-4 + 3 * DELTA_LIM * 1.3) / speed)  # the break, and after it
travel, force = np.array(platen.travel), np.array(platen.force)
PEAK = float(force.max())
report = breakage.report()
print(f"peak force {PEAK / 1e3:.2f} kN (F_lim {F_LIM / 1e3:.2f} kN), "
      f"{report['breaks']} break(s), {len(sim.particles) - 1} grains now, fines "
      f"{100 * report['fines_fraction']:.1f} % of the mass, breakage "
      f"{report['breakage_energy']:.2f} J")

if __name__ == "__main__" or os.environ.get("SPHINX_GALLERY"):
    import matplotlib.pyplot as plt

    d = np.linspace(0, DELTA_LIM, 100)
    plt.plot(travel * 1e3, force / 1e3, ".", ms=2, label="rockimpact")
    # in series: the platen's contact (R* = r/2, E*/2) takes twice the floor's overlap
    plt.plot((1e-4 + 3 * d) * 1e3, 4 / 3 * e_star * math.sqrt(r) * d**1.5 / 1e3,
             label="Hertz, floor and platen in series")
    plt.axhline(F_LIM / 1e3, color="k", ls="--", lw=0.8, label="F_lim, analytic")
    plt.xlabel("platen travel [mm]")
    plt.ylabel("force on the platen [kN]")
    plt.legend()
    plt.show()
