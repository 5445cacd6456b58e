"""Walls: infinite planes and triangle-facet walls whose vertices can move.

Both are rigid partners of the grains' contact law ("rigid" kernel parameters). A facet
wall's vertex velocities are prescribed each step by whoever drives it (an operation, or
the far-field coupler); the forces the grains exert on it are returned per vertex
(``vertex_force``), distributed with the barycentric weights of the contact point.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError


@dataclass
class Plane:
    """An infinite, fixed plane through ``point`` [m] with unit ``normal`` pointing into the
    grains' side (both read-only: a plane is changed by assigning ``Simulation.planes``)."""

    point: np.ndarray
    normal: np.ndarray

    def __post_init__(self):
        self.point = np.array(self.point, dtype=np.float64).reshape(3)
        n = np.asarray(self.normal, dtype=np.float64).reshape(3)
        length = np.linalg.norm(n)
        if not length > 0:
            raise ParameterError(f"plane normal must be non-zero, got {n}")
        self.normal = n / length
        # fixed: the grains far from it look at it again only at a rebuild
        # (ContactState.plane_near), so it cannot be moved in place
        self.point.flags.writeable = False
        self.normal.flags.writeable = False


def box_planes(lo, hi, top: bool = False) -> list[Plane]:
    """The floor and four side walls of the box [lo, hi] [m] (and the lid if ``top``)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    planes = [Plane(lo, (0, 0, 1)), Plane(lo, (1, 0, 0)), Plane(hi, (-1, 0, 0)),
              Plane(lo, (0, 1, 0)), Plane(hi, (0, -1, 0))]
    if top:
        planes.append(Plane(hi, (0, 0, -1)))
    return planes


@dataclass
class FacetWall:
    """A wall of triangles.

    Attributes
    ----------
    vertices : (nv, 3) float array
        Vertex positions [m]; moved each step with ``vertex_velocity``.
    triangles : (nt, 3) int array
        Vertex indices of each triangle.
    vertex_velocity : (nv, 3) float array
        Prescribed vertex velocities [m/s].
    vertex_force : (nv, 3) float array
        Force the grains exerted on each vertex in the last step [N].
    power : float
        Power of the wall on the grains in the last step [W]: sum over contacts of
        F . v_wall, which equals -sum_k vertex_force_k . vertex_velocity_k.
    work : float
        Work done by the wall on the grains since the start [J]: each step, the mean of
        the vertex forces at its start and end times the vertices' displacement (the
        trapezoidal rule by which velocity Verlet integrates the grains' kinetic energy).

    Whoever drives the wall (an operation, the far-field coupler) sets
    ``vertex_velocity`` only; the simulation moves the vertices.
    """

    vertices: np.ndarray
    triangles: np.ndarray
    vertex_velocity: np.ndarray | None = None
    vertex_force: np.ndarray = field(init=False)
    power: float = field(init=False, default=0.0)
    work: float = field(init=False, default=0.0)

    def __post_init__(self):
        self.vertices = np.ascontiguousarray(self.vertices, dtype=np.float64)
        self.triangles = np.ascontiguousarray(self.triangles, dtype=np.int64)
        nv = self.vertices.shape[0]
        if self.triangles.size and (self.triangles.min() < 0 or self.triangles.max() >= nv):
            raise ParameterError("facet triangles index vertices outside 0..nv-1")
        if self.vertex_velocity is None:
            self.vertex_velocity = np.zeros_like(self.vertices)
        self.vertex_velocity = np.ascontiguousarray(self.vertex_velocity, dtype=np.float64)
        if self.vertex_velocity.shape != self.vertices.shape:
            raise ParameterError(f"vertex_velocity must have shape {self.vertices.shape}, "
                                 f"got {self.vertex_velocity.shape}")
        if self.triangles.size:
            v = self.vertices[self.triangles]
            area = 0.5 * np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1)
            scale = np.ptp(self.vertices, axis=0).max()
            if not (area > 1e-12 * scale**2).all():
                t = int(np.argmin(area))
                raise ParameterError(f"facet triangle {t} has zero area ({area[t]:g} m2)")
        self.vertex_force = np.zeros_like(self.vertices)
        self._previous_force = np.zeros_like(self.vertices)
        self._reference = self.vertices.copy()

    @classmethod
    def rectangle(cls, origin, edge_u, edge_v, nu: int = 1, nv: int = 1) -> "FacetWall":
        """A flat rectangle origin + s edge_u + t edge_v (s, t in [0, 1]) [m], split into
        nu x nv quads of two triangles each. Its grain side is edge_u x edge_v."""
        o, eu, ev = (np.asarray(a, float) for a in (origin, edge_u, edge_v))
        s, t = np.meshgrid(np.linspace(0, 1, nu + 1), np.linspace(0, 1, nv + 1), indexing="ij")
        verts = o + s.reshape(-1, 1) * eu + t.reshape(-1, 1) * ev
        tris = []
        for i in range(nu):
            for j in range(nv):
                a, b = i * (nv + 1) + j, (i + 1) * (nv + 1) + j
                tris += [(a, b, b + 1), (a, b + 1, a + 1)]
        return cls(verts, np.array(tris))

    def advance(self, dt: float) -> float:
        """Move the vertices by dt [s]; returns their largest displacement since the last
        neighbour rebuild [m]."""
        self.vertices += dt * self.vertex_velocity
        if self.vertices.shape[0] == 0:
            return 0.0
        return float(np.sqrt(np.max(np.sum((self.vertices - self._reference) ** 2, axis=1))))

    def book_work(self, power: float, dt: float) -> float:
        """Book this step: the contacts' ``power`` [W] and the trapezoidal work of the vertex
        forces over the drift of ``dt`` [s]; returns the work of the step [J]."""
        step_work = -0.5 * dt * float(np.sum((self._previous_force + self.vertex_force)
                                             * self.vertex_velocity))
        self._previous_force[...] = self.vertex_force
        self.power = power
        self.work += step_work
        return step_work

    def mark_rebuilt(self) -> None:
        self._reference[...] = self.vertices
