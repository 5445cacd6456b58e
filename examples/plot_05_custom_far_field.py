"""
A far-field backend of your own, in one class
=============================================

A far field is one class (:class:`rockimpact.roles.FarField`): the surface it shows the
grains, its nodes' velocities and displacements, one step under the grains' loads (and the
work they did), its energy and its stable step. Registered by name, the coupled impact
uses it in place of ``fe`` or ``fd``; the coupler and the recorders use only that contract.

Here: a lumped foundation under the DEM box. The box's floor is one rigid plate of mass M on
a spring k and a dashpot c (its side walls stay fixed), integrated like the elastic far
field (central differences, the dashpot semi-implicit)::

    M u'' + c u' + k u = F        (F: the grains' vertical load on the floor)

with k = M_p b^2 / L of the column of depth L under the box (M_p the P-wave modulus), the
radiation dashpot c = rho c_p b^2 of a plate (Lysmer's), and a third of the column's mass.
The plate's own weight rests on the spring's preload, so the grains' load alone moves it.
The impact below runs on it; the spring is found to carry the settled stratum, the dashpot
takes energy from the impact, and the coupled ledger closes.
"""

import math
import os

import numpy as np

from rockimpact.farfield import FarFieldBackend, register_far_field
from rockimpact.roles import FarField, FarFieldEnergy, InterfaceSurface, NodalLoads, Recorder
from rockimpact.scenes import impact
from rockimpact.triggers import Every

SMOKE = bool(os.environ.get("ROCKIMPACT_SMOKE"))


class SpringFoundation(FarField):
    """The DEM box's floor as a plate of ``mass`` [kg] on a spring ``stiffness`` [N/m] and a
    dashpot ``damping`` [N s/m]; the side walls fixed. Nodes are those of ``mesh``'s
    interface (a :class:`~rockimpact.farfield.FarFieldMesh`)."""

    def __init__(self, mesh, stiffness: float, damping: float, mass: float):
        self.mesh, self.k, self.c, self.m = mesh, stiffness, damping, mass
        nodes, _ = mesh.interface_triangles()
        z = mesh.mesh.p[2, nodes]
        self.floor = nodes[np.abs(z - z.min()) < 1e-9]  # the plate's nodes
        self.u = self.v = 0.0  # the plate's displacement [m] and velocity [m/s], up
        self.load = 0.0  # the grains' vertical load on it in the last step [N]
        self._u_nodes = np.zeros((mesh.n_nodes, 3))
        self._v_nodes = np.zeros((mesh.n_nodes, 3))
        self._kinetic = self._strain = self._dashpot = self._work = 0.0

    def stable_time_step(self) -> float:
        return 2.0 / math.sqrt(self.k / self.m)

    def interface(self, boundary="interface") -> InterfaceSurface:
        nodes, triangles = self.mesh.interface_triangles(boundary)
        return InterfaceSurface(nodes, triangles, self.mesh.mesh.p.T[nodes] + self._u_nodes[nodes])

    def node_velocity(self) -> np.ndarray:
        return self._v_nodes

    def node_displacement(self) -> np.ndarray:
        return self._u_nodes

    def advance(self, dt: float, loads: NodalLoads) -> float:
        on_plate = np.isin(loads.node_ids, self.floor)
        force = self.load = float(loads.forces[on_plate, 2].sum())
        half = 0.5 * dt * self.c
        v = ((self.m - half) * self.v + dt * (force - self.k * self.u)) / (self.m + half)
        vbar = 0.5 * (self.v + v)
        u_old, self.u, self.v = self.u, self.u + dt * v, v
        # the discrete ledger of central differences (as the elastic far field's)
        self._kinetic = 0.5 * self.m * v * v
        self._strain = 0.5 * self.k * u_old * self.u
        self._dashpot += dt * self.c * vbar * vbar
        self._work += dt * force * vbar
        self._u_nodes[self.floor, 2] = self.u
        self._v_nodes[self.floor, 2] = self.v
        return dt * force * vbar  # the side walls do not move: their loads do no work

    def energy(self) -> FarFieldEnergy:
        return FarFieldEnergy(self._kinetic, self._strain, self._dashpot, self._work)


def spring_foundation(mesh, material, backend="numba"):
    """The foundation of the column under the DEM box, from the far field's material."""
    depth = -float(mesh.mesh.p[2].min()) - mesh.dem_depth  # the far field's thickness L
    area = mesh.dem_width**2
    return SpringFoundation(mesh, stiffness=material.p_wave_modulus * area / depth,
                            damping=material.density * material.p_wave_speed * area,
                            mass=material.density * area * depth / 3.0)


register_far_field(FarFieldBackend(
    "spring", "the DEM box's floor on a lumped spring-dashpot foundation (an example)",
    spring_foundation, geostatic=False), replace=True)


class PlateRecorder(Recorder):
    """The plate's displacement [m], from the snapshot's far-field fields."""

    def __init__(self, floor):
        self.trigger, self.floor, self.rows = Every(), floor, []

    def record(self, snapshot):
        self.rows.append((snapshot.time, snapshot.farfield.displacement[self.floor[0], 2]))


# stage iii lasts long enough for the plate, loaded by the stratum's weight at once, to
# settle: the spring's load and the grains' push on the floor, apart by 2.1 % after 0.1 s,
# 3.3 % after 0.15 s, 2.1 % after 0.2 s, 0.9 % after 0.25 s and 0.07-0.5 % after 0.3-0.4 s
# in the smoke scene (the stratum's own slow oscillation on the plate)
if SMOKE:
    scene = impact.ImpactScene(height=1.0, block_radius=0.2, block_mass=60.0, dem_width=1.0,
                               dem_depth=0.5, thickness=0.5, equilibrium_time=0.25,
                               max_time=0.03, farfield="spring")
else:
    scene = impact.ImpactScene.from_dict({"farfield": "spring", "equilibrium_time": 0.08},
                                         scale="demo")
prepared = impact.prepare(scene)
sim = prepared.sim
plate = sim.farfield
load, spring = plate.load, plate.k * plate.u  # at the end of stage iii
settled_balance = abs(spring - load) / abs(load)
recorder = PlateRecorder(plate.floor)
sim.recorders.append(recorder)
result = impact.run(scene, prepared=prepared)
t, u = np.array(recorder.rows).T
s = result.summary
print(f"settled: the grains push the floor with {-load / 1e3:.2f} kN (the walls carry the rest "
      f"of their weight), the spring holds {-spring / 1e3:.2f} kN ({settled_balance:.1%} apart)")
print(f"impact: a_z,peak {s.a_z_peak_g:.1f} g, u_z,max {s.u_z_max * 1e3:.1f} mm, plate down "
      f"{-u.min() * 1e6:.1f} um at most; its dashpot took "
      f"{result.report['energy']['radiated']:.2f} J; ledger error {s.energy_error:.1e}")

if __name__ == "__main__" or os.environ.get("SPHINX_GALLERY"):
    import matplotlib.pyplot as plt

    block = result.tables["block"]
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.4))
    ax[0].plot((block["t"] - block["t"][0]) * 1e3, block["az"] / 9.81)
    ax[0].set(xlabel="t [ms]", ylabel="$a_z$ [g]", title="the block")
    ax[1].plot((t - block["t"][0]) * 1e3, -u * 1e6)
    ax[1].set(xlabel="t [ms]", ylabel="settlement [um]", title="the foundation plate")
    fig.tight_layout()
    plt.show()
