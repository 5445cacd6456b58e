"""The DEM engine: contact laws, walls, the rigid block, the neighbour search, the
integrator and the grains' energy ledger.

The kernels live in :mod:`rockimpact.dem.kernels` (Numba) and their NumPy twins in
:mod:`rockimpact.dem.reference`; the object layer here configures and calls them.
"""

from .block import launch_velocity, sphere_block
from .interactions import ContactForces
from .integrator import VelocityVerlet
from .laws import HertzMindlin, LinearCoulomb, damping_ratio, restitution_from_damping
from .ledger import EnergyBudget, GrainLedger
from .neighbours import CellGrid, NeighbourList
from .walls import FacetWall, Plane, box_planes

__all__ = ["CellGrid", "ContactForces", "EnergyBudget", "FacetWall", "GrainLedger",
           "HertzMindlin", "LinearCoulomb", "NeighbourList", "Plane", "VelocityVerlet",
           "box_planes", "damping_ratio", "launch_velocity", "restitution_from_damping",
           "sphere_block"]
