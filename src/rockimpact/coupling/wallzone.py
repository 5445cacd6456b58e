"""Wall-zone coupling of the DEM to the far field (Itasca's PFC-FLAC3D scheme,
docs/notes/far_field.md 5.1).

The far field's interface faces become one DEM facet wall: each quadrilateral face is split
into two triangles whose vertices are the face's nodes. Each step:

1. the vertices drift with the far field's nodal velocities v_n+1/2 (so they sit at
   X + u_n+1, where the far field's nodes are);
2. the grains' contacts with the facets give vertex forces F_n+1: a contact's force is
   spread with the barycentric weights that interpolate the wall velocity at the contact
   (the transpose), so the power the grains receive, sum_c f_c . v_wall(c), equals
   -sum_k F_k . v_k, the power the nodes deliver, at every step (dem/kernels/forces.py
   ``facet_forces``);
3. the far field advances under F_n+1 (central differences: v_n+3/2, u_n+2);
4. the vertex velocities become v_n+3/2.

One clock by default. With ``subcycle = k`` the far field advances every k DEM steps by
k dt under the mean vertex force of those steps (nodal-partition subcycling, for a far field
whose stable step is many DEM steps); the vertices then move at the far field's velocity
between its steps, and the interface works agree to O(dt) instead of to round-off.
"""

from __future__ import annotations

import numpy as np

from ..dem.walls import FacetWall
from ..errors import ParameterError
from ..roles import Coupler, FarField, NodalLoads


class WallZoneCoupler(Coupler):
    """Couples a far field (any :class:`~rockimpact.roles.FarField`) to the grains through a
    facet wall on its ``boundary`` faces.

    Parameters
    ----------
    far_field : FarField
    boundary : str
        The far field's boundary that faces the grains.
    subcycle : int
        DEM steps per far-field step [-] (1: one shared clock).

    Attributes
    ----------
    wall : FacetWall
        The interface as the grains see it (the simulation adds it to its facet walls).
    nodes : (k,) int array
        The far-field nodes under the wall's vertices.
    """

    def __init__(self, far_field: FarField, boundary: str = "interface", subcycle: int = 1):
        if isinstance(subcycle, bool) or int(subcycle) != subcycle or subcycle < 1:
            raise ParameterError(f"subcycle must be a whole number >= 1, got {subcycle!r} [-]")
        self.far_field, self.subcycle = far_field, int(subcycle)
        surface = far_field.interface(boundary)
        self.nodes = surface.nodes
        self.wall = FacetWall(surface.positions, surface.triangles,
                              vertex_velocity=far_field.node_velocity()[self.nodes].copy())
        self._force_sum = np.zeros_like(self.wall.vertices)
        self._count = 0
        self._work_sent = 0.0

    @property
    def walls(self) -> list[FacetWall]:
        return [self.wall]

    @property
    def work_sent(self) -> float:
        """Work of the grains on the far field [J]: over the far field's steps, its own
        measure dt F . vbar at the interface nodes."""
        return self._work_sent

    def send(self) -> NodalLoads | None:
        """The vertex forces of this step as nodal loads (their mean over the subcycle), or
        None while a subcycle is under way."""
        self._force_sum += self.wall.vertex_force
        self._count += 1
        if self._count < self.subcycle:
            return None
        forces = self._force_sum / self._count
        self._force_sum[...] = 0.0
        self._count = 0
        return NodalLoads(self.nodes, forces)

    def receive(self) -> None:
        """The vertices take the far field's nodal velocities."""
        self.wall.vertex_velocity[...] = self.far_field.node_velocity()[self.nodes]

    def advance(self, dt: float) -> None:
        """Send the grains' forces, advance the far field (every ``subcycle`` steps, by
        ``subcycle`` dt), take its velocities back."""
        loads = self.send()
        if loads is None:
            return
        self._work_sent += self.far_field.advance(self.subcycle * dt, loads)
        self.receive()
