"""
A contact law of your own, in one class
=======================================

A contact law is one class (:class:`rockimpact.roles.ContactLaw`): its pair force written
once for the scalar contact and compiled by Numba, its NumPy twin vectorised over contacts,
the elastic energy it stores (so that the energy ledger closes) and its parameters. The
engine compiles its force kernels for the new class with the law inlined; nothing else
changes.

Here: the linear law with a cohesive term, a constant pull ``F_c`` while two grains overlap
(a crude model of the bonds of a cemented or moist sand)::

    f_n = k_n delta - F_c,   elastic energy k_n delta^2 / 2 - F_c delta

Two equal grains meeting head-on at v_0 then obey m* delta'' = -k_n delta + F_c: an
oscillation about delta_e = F_c / k_n, entered and left at delta = 0 with speed v_0. With
omega = sqrt(k_n / m*) and phi = atan(delta_e omega / v_0) the contact lasts
t_c = (pi + 2 phi) / omega (pi / omega without cohesion) and the overlap peaks at
delta_e + sqrt(delta_e^2 + (v_0 / omega)^2). The collision below runs on both backends
and meets both numbers. The grains leave a little faster than they came (0.3 %): a force
that jumps on where a contact starts, as this pull does, is integrated with an energy error
of the order of the step.
"""

import math
import os
from dataclasses import dataclass

import numba
import numpy as np

from rockimpact import At, ParticleState, Simulation
from rockimpact.dem.laws.slider import spring_dashpot_slider, spring_dashpot_slider_reference
from rockimpact.jit import DEM_OPTIONS
from rockimpact.roles import ContactLaw

# the law's parameter vector P: normal stiffness [N/m], k_t/k_n [-], mu [-], F_c [N]
KN, KT_RATIO, MU, COHESION = range(4)


@numba.njit(inline="always", **DEM_OPTIONS)
def cohesive_force(delta, nx, ny, nz, vx, vy, vz, un, sx, sy, sz, r_eff, m_eff, P, dt):
    kn = P[KN]
    return spring_dashpot_slider(kn * delta - P[COHESION], delta, un, P[KT_RATIO] * kn,
                                 0.0, 0.0, 0.0, P[MU], nx, ny, nz, vx, vy, vz, sx, sy, sz, dt,
                                 False)


@numba.njit(inline="always", **DEM_OPTIONS)
def cohesive_energy(delta, sx, sy, sz, r_eff, P):
    if delta <= 0.0:
        return 0.0
    kn = P[KN]
    return 0.5 * kn * delta * delta - P[COHESION] * delta + 0.5 * P[KT_RATIO] * kn * (
        sx * sx + sy * sy + sz * sz)


def cohesive_force_reference(delta, n, v, un, s, r_eff, m_eff, P, dt):
    kn = np.full_like(delta, P[KN])
    zero = np.zeros_like(delta)
    return spring_dashpot_slider_reference(kn * delta - P[COHESION], delta, un,
                                           P[KT_RATIO] * kn, zero, 0.0, zero, P[MU], n, v, s,
                                           dt, False)


def cohesive_energy_reference(delta, s, r_eff, P):
    d = np.maximum(delta, 0.0)
    e = (0.5 * P[KN] * d**2 - P[COHESION] * d
         + 0.5 * P[KT_RATIO] * P[KN] * np.einsum("ij,ij->i", s, s))
    return float(np.sum(np.where(delta > 0, e, 0.0)))


@dataclass(frozen=True)
class CohesiveLinear(ContactLaw):
    """Linear spring, Coulomb slider, and a constant cohesive pull while in contact.

    Parameters: kn [N/m], kt_ratio [-], friction [-], cohesion F_c [N].
    """

    kn: float
    cohesion: float
    kt_ratio: float = 0.25
    friction: float = 0.35

    force = staticmethod(cohesive_force)
    force_reference = staticmethod(cohesive_force_reference)
    energy = staticmethod(cohesive_energy)
    energy_reference = staticmethod(cohesive_energy_reference)

    def kernel_parameters(self, partner: str = "grain") -> np.ndarray:
        return np.array([self.kn, self.kt_ratio, self.friction, self.cohesion])

    def critical_time_step(self, radius_min: float, mass_min: float) -> float:
        return math.sqrt(mass_min / self.kn)

    def needs_effective_radius(self) -> bool:  # neither is read: the kernels skip them
        return False

    def needs_effective_mass(self) -> bool:
        return False

    def has_dashpots(self) -> bool:  # no end-of-step velocities to predict
        return False


# two D50 grains meeting at 1 m/s, the cohesion a third of the peak spring force
r, V0, KN_VALUE = 0.045, 1.0, 8.1e6
law = CohesiveLinear(kn=KN_VALUE, cohesion=700.0)
m_eff = 0.5 * 4.0 / 3.0 * math.pi * r**3 * 2690.0
omega = math.sqrt(KN_VALUE / m_eff)
delta_e = law.cohesion / KN_VALUE
DURATION = (math.pi + 2.0 * math.atan(delta_e * omega / V0)) / omega
DURATION_WITHOUT_COHESION = math.pi / omega
OVERLAP = delta_e + math.sqrt(delta_e**2 + (V0 / omega) ** 2)


def collide(backend):
    """(contact duration [s], peak overlap [m], exit speed [m/s]) of the collision; the
    contact's ends are interpolated between steps."""
    gap = 1e-5
    grains = ParticleState.spheres([[-r - gap / 2, 0, 0], [r + gap / 2, 0, 0]], r, 2690.0,
                                   velocity=[[V0 / 2, 0, 0], [-V0 / 2, 0, 0]])
    sim = Simulation(grains, law, gravity=(0, 0, 0), safety=0.02, backend=backend)
    times, overlaps = [], []
    while sim.time < 1.3 * DURATION + gap / V0:
        sim.run(until=At(step=sim.step + 1))
        x = sim.particles.position[np.argsort(sim.particles.ids)]
        times.append(sim.time)
        overlaps.append(2 * r - np.linalg.norm(x[1] - x[0]))
    t, d = np.array(times), np.array(overlaps)
    on = np.flatnonzero(d > 0)
    a, b = on[0], on[-1]
    t_in = t[a - 1] + (t[a] - t[a - 1]) * -d[a - 1] / (d[a] - d[a - 1])
    t_out = t[b] + (t[b + 1] - t[b]) * d[b] / (d[b] - d[b + 1])
    v = sim.particles.velocity
    return t_out - t_in, float(d.max()), float(np.linalg.norm(v[1] - v[0]))


results = {backend: collide(backend) for backend in ("numba", "numpy")}
for backend, (duration, overlap, exit_speed) in results.items():
    print(f"{backend:>5}: contact {duration * 1e3:.4f} ms (analytic {DURATION * 1e3:.4f}), "
          f"peak overlap {overlap * 1e6:.2f} um (analytic {OVERLAP * 1e6:.2f}), "
          f"exit speed {exit_speed:.5f} m/s")

if __name__ == "__main__" or os.environ.get("SPHINX_GALLERY"):
    import matplotlib.pyplot as plt

    cohesions = np.linspace(0.0, 1500.0, 7)
    ratio = [(math.pi + 2 * math.atan(c / KN_VALUE * omega / V0)) / math.pi for c in cohesions]
    plt.plot(cohesions, ratio, label="analytic")
    plt.plot([law.cohesion], [results["numba"][0] / DURATION_WITHOUT_COHESION], "o",
             label="rockimpact (Numba)")
    plt.xlabel("cohesion $F_c$ [N]")
    plt.ylabel("contact duration / $\\pi\\sqrt{m^*/k_n}$")
    plt.legend()
    plt.show()
