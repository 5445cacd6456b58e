"""A far field that does not move: the grains meet fixed walls where an elastic far field's
interface would be. Nothing is radiated and nothing is stored, so comparing it with the
elastic backends shows what the far field changes; it is coupled like them, so that
swapping backends changes the far field only."""

from __future__ import annotations

import math

import numpy as np

from ..roles import FarField, FarFieldEnergy, InterfaceSurface, NodalLoads
from .mesh import FarFieldMesh


class RigidFarField(FarField):
    """Fixed walls on the interface faces of ``mesh``.

    Parameters
    ----------
    mesh : FarFieldMesh
        The mesh whose ``interface`` boundary the grains meet.
    """

    def __init__(self, mesh: FarFieldMesh):
        self._surface_mesh = mesh  # no fields live on it: ``mesh`` stays None (no output)
        self._rest = np.zeros((mesh.n_nodes, 3))
        self._rest.flags.writeable = False

    def stable_time_step(self) -> float:
        return math.inf

    def interface(self, boundary: str = "interface") -> InterfaceSurface:
        return self._surface_mesh.interface_surface(boundary)

    def node_velocity(self) -> np.ndarray:
        return self._rest

    def node_displacement(self) -> np.ndarray:
        return self._rest

    def advance(self, dt: float, loads: NodalLoads) -> float:
        """Nothing moves, so the loads do no work."""
        return 0.0

    def energy(self) -> FarFieldEnergy:
        return FarFieldEnergy(0.0, 0.0, 0.0, 0.0)
