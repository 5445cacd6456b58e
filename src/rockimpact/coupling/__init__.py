"""The DEM-far-field interface: wall facets on the far field's faces, the transfer of
forces and velocities, the coupled energy ledger."""

from .energy import CoupledEnergy
from .wallzone import WallZoneCoupler

__all__ = ["CoupledEnergy", "WallZoneCoupler"]
