"""Wall-zone coupling of the DEM to the far field (Itasca's PFC-FLAC3D scheme,
reference/far_field.md 5.1).

The far field's interface faces become one DEM facet wall: each quadrilateral face is split
into two triangles whose vertices are the face's nodes. Each step:

1. the vertices drift with the far field's nodal velocities v_n+1/2 (so they sit at
   X + u_n+1, where the far field's nodes are);
2. the grains' contacts with the facets give vertex forces F_n+1: a contact's force is
   spread with the barycentric weights that interpolate the wall velocity at the contact
   (the transpose), so the power the grains receive, sum_c f_c . v_wall(c), equals
   -sum_k F_k . v_k, the power the nodes deliver, at every step (dem/kernels.py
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
from ..roles import Coupler, InterfaceLoads


def interface_triangles(mesh, boundary: str = "interface"):
    """(nodes, triangles): the sorted far-field nodes of ``boundary`` and its faces as
    triangles of local vertex indices, each quad (a, b, c, d) split as (a, b, c), (a, c, d),
    ordered so that (b - a) x (c - a) points out of the far field (into the DEM box)."""
    faces = mesh.mesh.facets[:, mesh.boundaries[boundary]].T  # cyclic around each face
    nodes = np.unique(faces)
    local = np.searchsorted(nodes, faces)
    if faces.shape[1] == 4:
        tris = np.concatenate([local[:, [0, 1, 2]], local[:, [0, 2, 3]]])
        normals = np.concatenate([mesh.facet_normals(boundary)] * 2)
    elif faces.shape[1] == 3:
        tris, normals = local, mesh.facet_normals(boundary)
    else:
        raise ParameterError(f"interface faces must have 3 or 4 nodes, got {faces.shape[1]}")
    x = mesh.mesh.p.T[nodes]
    cross = np.cross(x[tris[:, 1]] - x[tris[:, 0]], x[tris[:, 2]] - x[tris[:, 0]])
    flip = np.einsum("kd,kd->k", cross, normals) < 0
    tris[flip] = tris[flip][:, [0, 2, 1]]
    return nodes, tris


class WallZoneCoupler(Coupler):
    """Couples a :class:`~rockimpact.farfield.solver.ElasticFE` (or ``ElasticFD``) far field
    to the grains through a facet wall on its ``boundary`` faces.

    Parameters
    ----------
    far_field : ElasticFE or ElasticFD
    boundary : str
        The far field's boundary that faces the grains.
    subcycle : int
        DEM steps per far-field step [-] (1: one shared clock).

    Attributes
    ----------
    wall : FacetWall
        The interface as the grains see it (pass it to ``Simulation(facet_walls=...)``; the
        simulation adds it itself when given the coupler).
    nodes : (k,) int array
        The far-field nodes under the wall's vertices.
    work_sent : float
        Work of the grains on the far field [J]: sum over far-field steps of
        dt F . vbar at the interface nodes (the far field's own measure of it).
    """

    def __init__(self, far_field, boundary: str = "interface", subcycle: int = 1):
        if int(subcycle) != subcycle or subcycle < 1:
            raise ParameterError(f"subcycle must be a whole number >= 1, got {subcycle!r} [-]")
        self.far_field, self.subcycle = far_field, int(subcycle)
        self.nodes, triangles = interface_triangles(far_field.mesh, boundary)
        x = far_field.mesh.mesh.p.T[self.nodes] + far_field.node_displacement()[self.nodes]
        self.wall = FacetWall(x, triangles,
                              vertex_velocity=far_field.node_velocity()[self.nodes].copy())
        self._dofs = far_field.dofs_of(self.nodes)
        self._force_sum = np.zeros_like(self.wall.vertices)
        self._count = 0
        self.work_sent = 0.0

    @property
    def walls(self) -> list:
        return [self.wall]

    def send(self, sim) -> InterfaceLoads | None:
        """The vertex forces of this step as nodal loads (their mean over the subcycle), or
        None while a subcycle is under way."""
        self._force_sum += self.wall.vertex_force
        self._count += 1
        if self._count < self.subcycle:
            return None
        forces = self._force_sum / self._count
        self._force_sum[...] = 0.0
        self._count = 0
        return InterfaceLoads(self.nodes, forces)

    def receive(self, sim) -> None:
        """The vertices take the far field's nodal velocities."""
        self.wall.vertex_velocity[...] = self.far_field.node_velocity()[self.nodes]

    def advance(self, sim, dt: float) -> None:
        """Send the grains' forces, advance the far field (every ``subcycle`` steps, by
        ``subcycle`` dt), take its velocities back."""
        loads = self.send(sim)
        if loads is None:
            return
        ff = self.far_field
        v_old = ff.v[self._dofs].copy()
        ff.advance(self.subcycle * dt, loads)
        vbar = 0.5 * (v_old + ff.v[self._dofs])
        self.work_sent += self.subcycle * dt * float(np.sum(loads.forces.ravel() * vbar))
        self.receive(sim)
