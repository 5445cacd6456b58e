"""The coupled energy ledger of grains, block and far field.

    total = [grain + block kinetic, rotational, contact elastic, potential, friction,
             contact damping, breakage]  +  [far-field kinetic, strain, radiated (dashpots)
             - work of its static loads (gravity, initial stress, reactions)]

Each part is the discrete ledger of its integrator (dem/ledger.py, the far field's own).
The two meet at the interface, where the work of the wall on the grains (``interface_dem``)
and the work of the grains on the far field (``interface_far_field``, the coupler's
``work_sent``) cancel when power sent equals power received; ``total`` then stays at its
initial value, and its drift is the energy error of the coupled run.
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
    breakage: float = 0.0

    @property
    def total(self) -> float:
        return (self.kinetic + self.rotational + self.contact_elastic + self.potential
                + self.friction + self.contact_damping + self.breakage + self.far_field_kinetic
                + self.far_field_strain + self.radiated - self.far_field_static_work)

    def as_dict(self) -> dict:
        return {**asdict(self), "total": self.total}

    @classmethod
    def of(cls, dem, far=None, work_sent: float = 0.0) -> "CoupledEnergy":
        """The ledger from the grains' :class:`~rockimpact.dem.ledger.EnergyBudget`, the far
        field's :class:`~rockimpact.roles.FarFieldEnergy` (None: no far field) and the work
        the grains sent to it [J]."""
        if far is None:
            parts = (0.0, 0.0, 0.0, 0.0)
            work_sent = 0.0
        else:
            parts = (far.kinetic, far.strain, far.dashpot, far.external_work - work_sent)
        return cls(dem.kinetic, dem.rotational, dem.elastic, dem.potential, dem.friction,
                   dem.damping, *parts, interface_dem=dem.wall_work,
                   interface_far_field=work_sent, breakage=dem.breakage)
