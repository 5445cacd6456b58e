"""Recorders that sample snapshots into tidy tables (one column per quantity, SI units).

The block table (:data:`~rockimpact.tables.BLOCK_COLUMNS`) has the columns BIMPAM's results
use too, so a DEM run and the macroelement compare by joining tables.
"""

from __future__ import annotations

import numpy as np

from ..coupling.energy import CoupledEnergy
from ..roles import Recorder
from ..tables import BLOCK_COLUMNS, BLOCK_UNITS, Table
from ..triggers import Every, Trigger
from .field import SectionGrid, section_velocity
from .sphere import measure_spheres

#: Energy table [J]: time [s], kinetic (translational), rotational, elastic (contacts),
#: gravity potential, friction and damping dissipation, work of moving walls, the energy
#: breakage took (:mod:`rockimpact.dem.crushing`), and the ledger's error (drift of the
#: balance since the start).
ENERGY_COLUMNS = ("t", "kinetic", "rotational", "elastic", "potential", "friction", "damping",
                  "wall_work", "breakage", "error")


class BlockRecorder(Recorder):
    """The block's kinematics and the soil's action on it (:data:`BLOCK_COLUMNS`).

    Parameters
    ----------
    trigger : Trigger
        When to sample (default: every step).
    """

    def __init__(self, trigger: Trigger | None = None):
        self.trigger = trigger or Every()
        self.table = Table(BLOCK_COLUMNS, BLOCK_UNITS)

    def record(self, snapshot) -> None:
        b = snapshot.block
        if b is None:
            raise ValueError("BlockRecorder needs a simulation with a block")
        a = b.force / b.mass
        self.table.append(snapshot.time, b.position[0], b.position[2], b.velocity[0],
                          b.velocity[2], a[0], a[2], b.rotation[1], b.angular_velocity[1],
                          b.force[2], b.force[0], b.torque[1])


class EnergyRecorder(Recorder):
    """The energy ledger (:data:`ENERGY_COLUMNS`) on a trigger (default every 10 steps)."""

    def __init__(self, trigger: Trigger | None = None):
        self.trigger = trigger or Every(steps=10)
        self.table = Table(ENERGY_COLUMNS, {c: ("s" if c == "t" else "J") for c in ENERGY_COLUMNS})

    def record(self, snapshot) -> None:
        e = snapshot.energy()
        self.table.append(snapshot.time, e.kinetic, e.rotational, e.elastic, e.potential,
                          e.friction, e.damping, e.wall_work, e.breakage, e.error)


class ProbeRecorder(Recorder):
    """Measurement spheres (:func:`~rockimpact.measure.sphere.measure_sphere`) at fixed
    ``centers`` [m] of ``radius`` [m]: columns t and, for probe k, ``sigma_z_k`` [Pa]
    (compression negative), ``k_k`` = sigma_x / sigma_z [-], ``coordination_k`` [-] and
    ``porosity_k`` [-]."""

    def __init__(self, centers, radius: float, trigger: Trigger | None = None):
        self.trigger = trigger or Every(steps=20)
        self.centers = np.asarray(centers, dtype=float).reshape(-1, 3)
        self.radius = float(radius)
        columns = ["t"]
        units = {"t": "s"}
        for k in range(len(self.centers)):
            for name, unit in (("sigma_z", "Pa"), ("k", "-"), ("coordination", "-"),
                               ("porosity", "-")):
                columns.append(f"{name}_{k}")
                units[f"{name}_{k}"] = unit
        self.table = Table(tuple(columns), units)

    def record(self, snapshot) -> None:
        row = [snapshot.time]
        for m in measure_spheres(snapshot.particles, snapshot.contacts, self.centers,
                                 self.radius):
            sz = m.stress[2, 2]
            row += [sz, m.stress[0, 0] / sz if sz else float("nan"), m.coordination, m.porosity]
        self.table.append(*row)


class CoupledEnergyRecorder(Recorder):
    """The coupled ledger of grains, block and far field
    (:class:`~rockimpact.coupling.energy.CoupledEnergy`, plus ``total``) [J]."""

    def __init__(self, trigger: Trigger | None = None):
        self.trigger = trigger or Every(steps=20)
        names = ("t",) + tuple(CoupledEnergy.__dataclass_fields__) + ("total",)
        self.table = Table(names, {c: ("s" if c == "t" else "J") for c in names})

    def record(self, snapshot) -> None:
        e = snapshot.coupled_energy().as_dict()
        self.table.append(snapshot.time, *(e[c] for c in self.table.columns[1:]))


class VelocityFieldRecorder(Recorder):
    """The grains' velocity field in the section y = 0 (:func:`~rockimpact.measure.field.
    section_velocity` on ``grid``, a :class:`~rockimpact.measure.field.SectionGrid`): one
    row per cell and sample, columns t [s], x, z (the cell's centre) [m], vx, vz [m/s] (NaN
    in an empty cell) and n (its grains) [-]; sampled on ``trigger`` (e.g.
    ``Every(seconds=0.005)``)."""

    COLUMNS = ("t", "x", "z", "vx", "vz", "n")

    def __init__(self, grid: SectionGrid, trigger: Trigger):
        self.grid, self.trigger = grid, trigger
        self.table = Table(self.COLUMNS, {"t": "s", "x": "m", "z": "m", "vx": "m/s",
                                          "vz": "m/s", "n": "-"})

    def record(self, snapshot) -> None:
        p = snapshot.particles
        cells = section_velocity(self.grid, p.position, p.velocity, p.mass)
        for row in zip(*(cells[c] for c in self.COLUMNS[1:])):
            self.table.append(snapshot.time, *row)
