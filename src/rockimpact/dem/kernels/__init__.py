"""The DEM's Numba kernels, one module per job: ``search`` (cell sort, pair list, facet
candidates), ``facets`` (contact geometry of triangle walls), ``forces`` (the contact
forces, compiled per contact law) and ``motion`` (velocity Verlet's drift). Each module has
a NumPy twin of the same name in :mod:`rockimpact.dem.reference`, its readable
specification; the tests run the same checks on both.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from ...jit import specialise
from . import forces
from .facets import COPLANAR, closest_on_triangle
from .motion import drift, fixed_power
from .search import build_pairs, cell_sort, facet_candidates, transpose_pairs

__all__ = ["COPLANAR", "ContactKernels", "build_pairs", "cell_sort", "closest_on_triangle",
           "drift", "facet_candidates", "fixed_power", "for_law", "transpose_pairs"]

#: The force kernels and whether each runs its loop in parallel.
FORCE_KERNELS = {"pair_forces": True, "gather_kick": True, "block_forces": True,
                 "facet_forces": False, "pair_elastic_energy": True}


@dataclass(frozen=True)
class ContactKernels:
    """The force kernels of one contact law (signatures: :mod:`.forces`), and the law's NumPy
    energy, with which the rigid partners' few contacts are summed."""

    pair_forces: Callable
    gather_kick: Callable
    block_forces: Callable
    facet_forces: Callable
    pair_elastic_energy: Callable
    energy: Callable


def law_functions(law_class, names) -> dict:
    """The functions ``names`` of ``law_class``, or a TypeError that names what is missing
    (the :class:`~rockimpact.roles.ContactLaw` contract)."""
    missing = [n for n in names if not callable(getattr(law_class, n, None))]
    if missing:
        raise TypeError(f"contact law {law_class.__name__} does not define {missing}: a law "
                        "supplies force, force_reference, energy and energy_reference "
                        "(rockimpact.roles.ContactLaw)")
    return {n: getattr(law_class, n) for n in names}


_compiled: dict = {}


def for_law(law) -> ContactKernels:
    """The force kernels compiled for ``law``'s class (once per class and process; Numba's
    cache keeps them between processes)."""
    cls = type(law)
    if cls not in _compiled:
        f = law_functions(cls, ("force", "energy", "energy_reference"))
        tag = cls.__name__
        _compiled[cls] = ContactKernels(
            **{name: specialise(getattr(forces, name), tag, parallel=parallel,
                                law_force=f["force"], law_energy=f["energy"])
               for name, parallel in FORCE_KERNELS.items()},
            energy=f["energy_reference"])
    return _compiled[cls]
