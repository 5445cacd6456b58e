"""NumPy twins of :mod:`rockimpact.dem.kernels`: same module names, same function names and
signatures, the readable specification (vectorised over contacts). ``Simulation(backend=
"numpy")`` runs on them; the tests check the compiled kernels against them.
"""

from __future__ import annotations

from functools import partial

from ..kernels import ContactKernels, law_functions
from . import forces
from .facets import closest_on_triangle, facet_geometry, hand_over
from .motion import drift, fixed_power, grain_energies, predict_velocity
from .search import (
    build_pairs, carry_pair_history, cell_sort, facet_candidates, transpose_pairs,
)

__all__ = ["build_pairs", "carry_pair_history", "cell_sort", "closest_on_triangle", "drift",
           "facet_candidates", "facet_geometry", "fixed_power", "for_law", "grain_energies",
           "hand_over", "predict_velocity", "transpose_pairs"]


def for_law(law) -> ContactKernels:
    """The NumPy force kernels with ``law``'s NumPy twins bound."""
    f = law_functions(type(law), ("force_reference", "energy_reference"))
    force = {"law_force": f["force_reference"]}
    return ContactKernels(type(law), f["energy_reference"], {
        "pair_forces": partial(forces.pair_forces, **force),
        "gather_kick": partial(forces.gather_kick, **force),
        "block_forces": partial(forces.block_forces, **force),
        "facet_forces": partial(forces.facet_forces, **force),
        "pair_elastic_energy": partial(forces.pair_elastic_energy,
                                       law_energy=f["energy_reference"]),
        "facet_elastic_energy": partial(forces.facet_elastic_energy,
                                        law_energy=f["energy_reference"])})
