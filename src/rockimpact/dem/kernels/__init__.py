"""The DEM's Numba kernels, one module per job: ``search`` (cell sort, pair list, facet
candidates), ``facets`` (contact geometry of triangle walls), ``forces`` (the contact
forces, compiled per contact law) and ``motion`` (velocity Verlet's drift). Each module has
a NumPy twin of the same name in :mod:`rockimpact.dem.reference`, its readable
specification; the tests run the same checks on both.
"""

from __future__ import annotations

from typing import Callable

from numba.core.dispatcher import Dispatcher

from ...jit import specialise
from . import forces
from .facets import COPLANAR, closest_on_triangle
from .motion import drift, fixed_power, grain_energies, predict_velocity
from .search import (
    build_pairs, carry_pair_history, cell_sort, facet_candidates, transpose_pairs,
)

__all__ = ["COPLANAR", "ContactKernels", "build_pairs", "carry_pair_history", "cell_sort",
           "closest_on_triangle", "drift", "facet_candidates", "fixed_power", "for_law",
           "for_law_class",
           "grain_energies", "predict_velocity", "transpose_pairs"]

#: The force kernels and whether each runs its loop in parallel.
FORCE_KERNELS = {"pair_forces": True, "gather_kick": True, "block_forces": True,
                 "facet_forces": True, "pair_elastic_energy": True,
                 "facet_elastic_energy": False}


class ContactKernels:
    """The force kernels of one contact law (signatures: :mod:`.forces`), each compiled on
    first use, and the law's NumPy ``energy``, with which the rigid partners' few contacts
    are summed. ``kernels`` maps the names of :data:`FORCE_KERNELS` to ready functions (the
    NumPy twins), or they are compiled from the law's Numba functions when first asked for
    (and kept as attributes, so later calls find them directly)."""

    def __init__(self, law_class, energy: Callable, kernels: dict | None = None):
        self.law_class, self.energy = law_class, energy
        self.__dict__.update(kernels or {})

    def __getattr__(self, name: str):  # only for a kernel not compiled yet
        if name not in FORCE_KERNELS:
            raise AttributeError(name)
        f = law_functions(self.law_class, ("force", "energy"))
        tag = f"{self.law_class.__module__}.{self.law_class.__qualname__}"
        compiled = specialise(getattr(forces, name), tag, parallel=FORCE_KERNELS[name],
                              law_force=f["force"], law_energy=f["energy"])
        setattr(self, name, compiled)
        return compiled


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
    """The force kernels compiled for ``law``'s class (each once per class and process, when
    first called; Numba's cache keeps them between processes)."""
    return for_law_class(type(law))


def for_law_class(cls) -> ContactKernels:
    """:func:`for_law` of a law class (how a checkpoint names a law's kernels: compiled
    functions pickled by value would compile again when read)."""
    if cls not in _compiled:
        f = law_functions(cls, ("force", "energy", "energy_reference"))
        for name in ("force", "energy"):
            if not isinstance(f[name], Dispatcher):
                raise TypeError(f"contact law {cls.__name__}: {name} must be a Numba function "
                                "(numba.njit(inline='always')); its NumPy twin is "
                                f"{name}_reference")
        _compiled[cls] = ContactKernels(cls, cls.energy_reference)
    return _compiled[cls]
