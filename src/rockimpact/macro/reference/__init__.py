"""The NumPy reference of BIMPAM: the macroelement written a second time, from the equations
of docs/notes/bimpam.md, as a readable specification of its own (not the compiled kernels
with their decorators off).

* :mod:`.constitutive`: the soil. Footprint, springs and dashpots, bearing capacity, the
  Nova-Montrasio overstress and flow direction (its slopes by complex-step
  differentiation), the Perzyna rate, and the implicit update of one increment with its
  fall-backs (sub-increments, frozen directions, Mohr-Coulomb sliding).
* :mod:`.kernels`: the block. Velocity Verlet in the stratum's frame, the time-step rule,
  peaks, energy ledger and end of the impact; ``integrate`` and ``integrate_many`` with
  the signatures of :mod:`rockimpact.macro.kernels`, which ``BIMPAM(backend="numpy")``
  calls.

Only the layout of the shared vectors (the ``P_*``, ``C_*``, ``H_*``, ``S_*`` indices, the
status and end codes and the numerical limits) is imported from the compiled modules. The
tests run the same checks on both and compare their histories and summaries.
"""

from . import constitutive, kernels

__all__ = ["constitutive", "kernels"]
