"""A guard on the coupled energy ledger: it stops a run that creates energy.

An explicit scheme past its stable step stays finite for a while: its energy grows
geometrically, and a block can leave the soil 27 times faster than it came with every value
finite (measured before this guard: docs/performance.rst, Stability of the coupled impact).
The guard watches the ledger's drift, the balance minus the balance at the start. A stable
run loses a little (its integration error: the paper's campaigns lost 0.06-0.3 % of the
block's energy), and a run past its stable step gains. So the guard stops the run when the
gain passes ``limit`` of the energy given, naming the step and the store that grew most.
Losses are left to the run's reported ``energy_error``.
"""

from __future__ import annotations

from ..errors import EnergyGrowthError, check_positive
from ..roles import Recorder
from ..triggers import Every, Trigger

#: The stores the guard compares, by the name its message gives them
STORES = ("the grains' kinetic energy", "the block's kinetic energy", "the rotational energy",
          "the contacts' elastic energy", "the far field's kinetic energy",
          "the far field's strain energy")


def _stores(snapshot) -> tuple[float, ...]:
    """The stores of :data:`STORES` in ``snapshot`` [J] (the ledger counts the block's
    translation with the grains')."""
    e, b = snapshot.coupled_energy(), snapshot.block
    block = 0.0 if b is None else 0.5 * b.mass * float(b.velocity @ b.velocity)
    return (e.kinetic - block, block, e.rotational, e.contact_elastic, e.far_field_kinetic,
            e.far_field_strain)


class EnergyGuard(Recorder):
    """Raises :class:`~rockimpact.errors.EnergyGrowthError` when the coupled ledger
    (:class:`~rockimpact.coupling.energy.CoupledEnergy`) has gained more than ``limit`` x
    ``scale`` since ``start``, at its trigger and at the run's end.

    Parameters
    ----------
    start : Snapshot
        The state the drift is counted from (read at once).
    scale : float
        The energy the run is given (an impact: the block's kinetic energy) [J].
    limit : float
        The gain allowed, as a fraction of ``scale`` [-].
    trigger : Trigger
        When to look (the ledger costs a pass over the grains).
    context : str
        Appended to the message (the step against its critical one).
    """

    def __init__(self, start, scale: float, limit: float = 0.05,
                 trigger: Trigger | None = None, context: str = ""):
        check_positive("scale", scale, "J")
        check_positive("limit", limit, "-")
        self.start_total = start.coupled_energy().total
        self.start_stores = _stores(start)
        self.scale, self.limit = float(scale), float(limit)
        self.trigger = trigger or Every(steps=20)
        self.context = context
        self.tripped = False

    def record(self, snapshot) -> None:
        drift = snapshot.coupled_energy().total - self.start_total
        if drift <= self.limit * self.scale:
            return
        growth = [now - then for now, then in zip(_stores(snapshot), self.start_stores)]
        worst = max(range(len(STORES)), key=growth.__getitem__)
        self.tripped = True
        raise EnergyGrowthError(
            f"step {snapshot.step} (t = {snapshot.time:.6g} s): the coupled energy ledger "
            f"gained {drift:.4g} J = {drift / self.scale:.3g} x the {self.scale:.4g} J "
            f"given (limit {self.limit:g}); {STORES[worst]} grew most, by "
            f"{growth[worst]:.4g} J{self.context}")

    def finish(self, snapshot) -> None:
        if not self.tripped:  # once said, the run's error is that one
            self.record(snapshot)
