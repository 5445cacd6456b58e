"""The coupled energy ledger of grains, block and far field.

    total = [grain + block kinetic, rotational, contact elastic, potential, friction,
             contact damping]  +  [far-field kinetic, strain, radiated (dashpots)
             - work of its static loads (gravity, initial stress, reactions)]

Each part is the discrete ledger of its integrator (simulation.py, farfield/solver.py). The
two meet at the interface, where the work of the wall on the grains (``interface_dem``) and
the work of the grains on the far field (``interface_far_field``) cancel when power sent
equals power received; ``total`` then stays at its initial value, and its drift is the
energy error of the coupled run.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass


@dataclass
class CoupledEnergy:
    """The coupled ledger [J] (see the module docstring)."""

    kinetic: float
    rotational: float
    contact_elastic: float
    potential: float
    friction: float
    contact_damping: float
    far_field_kinetic: float
    far_field_strain: float
    radiated: float
    far_field_static_work: float
    interface_dem: float
    interface_far_field: float

    @property
    def total(self) -> float:
        return (self.kinetic + self.rotational + self.contact_elastic + self.potential
                + self.friction + self.contact_damping + self.far_field_kinetic
                + self.far_field_strain + self.radiated - self.far_field_static_work)

    def as_dict(self) -> dict:
        return {**asdict(self), "total": self.total}


def coupled_energy(sim) -> CoupledEnergy:
    """The ledger of ``sim`` now; a simulation without a far field has zero far-field parts."""
    dem = sim.energy()
    ff, coupler = sim.farfield, sim.coupler
    if ff is None:
        far = (0.0, 0.0, 0.0, 0.0)
        sent = 0.0
    else:
        e = ff.energy()
        sent = getattr(coupler, "work_sent", 0.0)
        far = (e.kinetic, e.strain, e.dashpot, e.external_work - sent)
    return CoupledEnergy(dem.kinetic, dem.rotational, dem.elastic, dem.potential, dem.friction,
                         dem.damping, *far, interface_dem=dem.wall_work, interface_far_field=sent)
