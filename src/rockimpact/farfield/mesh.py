"""The far-field mesh: an outer box around and below the DEM box, the DEM box removed.

Coordinates: z up, the free surface at z = 0, the DEM box centred on the z axis,
x, y in [-b/2, b/2], z in [-depth, 0]. The far field reaches ``thickness`` beyond the DEM
box on the four sides and below (the paper's L read as a thickness), or fills an outer box
of plan size ``outer`` (L read as the outer size). Built with scikit-fem
(``MeshHex.init_tensor`` then ``remove_elements``), read and written with meshio.

Boundaries (facet index arrays in ``FarFieldMesh.boundaries``):

- ``interface``: the faces of the removed DEM box (its bottom and four sides);
- ``top``: the free surface of the far field, z = 0 outside the DEM box;
- ``absorbing``: the outer sides and bottom, also one by one as ``absorbing_xmin``,
  ``absorbing_xmax``, ``absorbing_ymin``, ``absorbing_ymax``, ``absorbing_bottom``.

A plain box (:func:`build_box_mesh`) has the same outer faces and no interface: the far field
on its own, for footings, plate tests and analytic checks.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import skfem

from ..errors import ParameterError, check_positive
from ..roles import InterfaceSurface

ABSORBING_FACES = ("absorbing_xmin", "absorbing_xmax", "absorbing_ymin", "absorbing_ymax",
                   "absorbing_bottom")


def _check_divides(h: float, lengths) -> None:
    """Refuse an element size ``h`` [m] that does not divide each (name, length [m]) of
    ``lengths`` a whole number of times."""
    for name, length in lengths:
        n = length / h
        if not (abs(n - round(n)) < 1e-9 * max(1.0, n) and round(n) >= 1):
            raise ParameterError(f"element_size {h:g} m must divide {name} {length:g} [m]")


@dataclass
class FarFieldMesh:
    """A far-field mesh and its named boundaries.

    Attributes
    ----------
    mesh : skfem.Mesh
        Hexahedra (or tetrahedra); nodes ``mesh.p`` (3, nn) [m], elements ``mesh.t``.
    dem_width, dem_depth : float
        Size of the DEM box b x b x depth [m].
    element_size : float
        Element edge l [m].
    boundaries : dict of str to int arrays
        Facet indices of each named boundary.
    """

    mesh: skfem.Mesh
    dem_width: float
    dem_depth: float
    element_size: float
    boundaries: dict

    @property
    def n_nodes(self) -> int:
        return int(self.mesh.p.shape[1])

    @property
    def n_elements(self) -> int:
        return int(self.mesh.t.shape[1])

    def boundary_nodes(self, name: str) -> np.ndarray:
        """Sorted node indices of boundary ``name``."""
        return np.unique(self.mesh.facets[:, self.boundaries[name]])

    def facet_normals(self, name: str) -> np.ndarray:
        """Unit normals (k, 3) of the facets of ``name``, pointing out of the far field."""
        facets = self.boundaries[name]
        pts = self.mesh.p[:, self.mesh.facets[:, facets]]  # (3, nf_nodes, k)
        normal = np.cross((pts[:, 1] - pts[:, 0]).T, (pts[:, 2] - pts[:, 0]).T)
        normal /= np.linalg.norm(normal, axis=1)[:, None]
        # orient away from the adjacent element's centre
        element = self.mesh.f2t[0, facets]
        centre = self.mesh.p[:, self.mesh.t[:, element]].mean(axis=1).T
        outward = np.sign(np.einsum("kd,kd->k", normal, pts.mean(axis=1).T - centre))
        return normal * outward[:, None]

    def facet_areas(self, name: str) -> np.ndarray:
        """Areas (k,) [m2] of the facets of ``name`` (quads or triangles)."""
        pts = self.mesh.p[:, self.mesh.facets[:, self.boundaries[name]]].transpose(2, 1, 0)
        area = 0.5 * np.linalg.norm(np.cross(pts[:, 1] - pts[:, 0], pts[:, 2] - pts[:, 0]), axis=1)
        if pts.shape[1] == 4:
            area += 0.5 * np.linalg.norm(np.cross(pts[:, 2] - pts[:, 0], pts[:, 3] - pts[:, 0]), axis=1)
        return area

    def volume(self) -> float:
        """Volume of the far field [m3]."""
        lo, hi = self.mesh.p.min(axis=1), self.mesh.p.max(axis=1)
        return float(np.prod(hi - lo) - self.dem_width**2 * self.dem_depth)

    def interface_triangles(self, boundary: str = "interface"):
        """(nodes, triangles): the sorted nodes of ``boundary`` and its faces as triangles of
        local vertex indices, each quad (a, b, c, d) split as (a, b, c), (a, c, d), ordered
        so that (b - a) x (c - a) points out of the far field (into the DEM box)."""
        faces = self.mesh.facets[:, self.boundaries[boundary]].T  # cyclic around each face
        nodes = np.unique(faces)
        local = np.searchsorted(nodes, faces)
        if faces.shape[1] == 4:
            tris = np.concatenate([local[:, [0, 1, 2]], local[:, [0, 2, 3]]])
            normals = np.concatenate([self.facet_normals(boundary)] * 2)
        elif faces.shape[1] == 3:
            tris, normals = local, self.facet_normals(boundary)
        else:
            raise ParameterError(f"interface faces must have 3 or 4 nodes, got {faces.shape[1]}")
        x = self.mesh.p.T[nodes]
        cross = np.cross(x[tris[:, 1]] - x[tris[:, 0]], x[tris[:, 2]] - x[tris[:, 0]])
        flip = np.einsum("kd,kd->k", cross, normals) < 0
        tris[flip] = tris[flip][:, [0, 2, 1]]
        return nodes, tris

    def interface_surface(self, boundary: str = "interface", displacement=None):
        """The faces of ``boundary`` as an :class:`~rockimpact.roles.InterfaceSurface`, its
        vertices moved by the nodal ``displacement`` (nn, 3) [m] if given."""
        nodes, triangles = self.interface_triangles(boundary)
        positions = self.mesh.p.T[nodes]
        if displacement is not None:
            positions = positions + displacement[nodes]
        return InterfaceSurface(nodes, triangles, positions.copy())

    def save(self, path) -> Path:
        """Write the mesh with meshio (any format it knows, e.g. .vtu, .xdmf, .msh); the
        boundaries travel as a facet-index sidecar ``<path>.boundaries.npz``."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        self.mesh.save(str(path))
        np.savez(str(path) + ".boundaries.npz", dem=[self.dem_width, self.dem_depth,
                                                      self.element_size], **self.boundaries)
        return path

    @classmethod
    def load(cls, path) -> "FarFieldMesh":
        """Read a mesh written by :meth:`save`."""
        mesh = skfem.Mesh.load(str(path))
        side = np.load(str(path) + ".boundaries.npz")
        b, depth, h = (float(v) for v in side["dem"])
        boundaries = {k: side[k] for k in side.files if k != "dem"}
        return cls(mesh, b, depth, h, boundaries)


def check_far_field_geometry(dem_width: float, dem_depth: float, element_size: float,
                             thickness: float) -> None:
    """Refuse a far field thinner than one element, or an element size ``element_size`` [m]
    that does not divide the DEM box (``dem_width`` x ``dem_depth`` [m]) and the far field's
    ``thickness`` [m]."""
    h = element_size
    if not thickness >= h * (1 - 1e-9):
        raise ParameterError(f"the far field must be at least one element thick: thickness "
                             f"{thickness:g} m is thinner than one element (element_size "
                             f"{h:g} m)")
    _check_divides(h, (("dem_width", dem_width), ("dem_depth", dem_depth),
                       ("far-field thickness", thickness)))


def build_far_field_mesh(dem_width: float, dem_depth: float, element_size: float,
                         thickness: float | None = None, outer: float | None = None,
                         kind: str = "hex") -> FarFieldMesh:
    """The far field around a DEM box of ``dem_width`` x ``dem_width`` x ``dem_depth`` [m].

    Parameters
    ----------
    dem_width, dem_depth : float
        b and the depth of the DEM box [m].
    element_size : float
        Element edge l [m]; it must divide the DEM box and the far field.
    thickness : float, optional
        Far-field thickness beyond the DEM box on the sides and below [m] (default).
    outer : float, optional
        Instead of ``thickness``: plan size of the outer box [m]; the far field below the DEM
        box is then (outer - b)/2 thick as well.
    kind : {"hex", "tet"}
        Trilinear hexahedra, or each hexahedron split into six tetrahedra.
    """
    check_positive("dem_width", dem_width, "m")
    check_positive("dem_depth", dem_depth, "m")
    check_positive("element_size", element_size, "m")
    if (thickness is None) == (outer is None):
        raise ParameterError("give exactly one of thickness [m] or outer [m]")
    if outer is not None:
        check_positive("outer", outer, "m")
        thickness = 0.5 * (outer - dem_width)
    check_far_field_geometry(dem_width, dem_depth, element_size, thickness)
    h = element_size
    if kind not in ("hex", "tet"):
        raise ParameterError(f"kind must be 'hex' or 'tet', got {kind!r}")

    half = 0.5 * dem_width + thickness
    xy = np.linspace(-half, half, int(round(2 * half / h)) + 1)
    z = np.linspace(-(dem_depth + thickness), 0.0, int(round((dem_depth + thickness) / h)) + 1)
    mesh = skfem.MeshHex.init_tensor(xy, xy, z)
    tol = 1e-9 * h
    b2 = 0.5 * dem_width
    inside = mesh.elements_satisfying(
        lambda x: (np.abs(x[0]) < b2 - tol) & (np.abs(x[1]) < b2 - tol) & (x[2] > -dem_depth + tol))
    mesh = mesh.remove_elements(inside)
    if kind == "tet":
        mesh = mesh.to_meshtet()

    def near(a, b):
        return np.abs(a - b) < tol

    boundaries, boundary, (x, y, zz) = _outer_faces(mesh, half, half, z[0], tol)
    in_plan = (np.abs(x) < b2 + tol) & (np.abs(y) < b2 + tol)
    boundaries["top"] = boundary[near(zz, 0.0) & ~in_plan]
    boundaries["interface"] = boundary[in_plan & (zz > -dem_depth - tol) & ~near(zz, 0.0)]
    return FarFieldMesh(mesh, float(dem_width), float(dem_depth), float(h), boundaries)


def _outer_faces(mesh, half_x: float, half_y: float, bottom: float, tol: float):
    """The named outer faces of a mesh in [-half_x, half_x] x [-half_y, half_y] x
    [bottom, 0] [m] (the absorbing ones, one by one and together, and the whole of z = 0 as
    ``top``), its boundary facets and their midpoints (3, k)."""
    boundary = mesh.boundary_facets()
    mid = mesh.p[:, mesh.facets[:, boundary]].mean(axis=1)
    x, y, z = mid
    named = {"absorbing_xmin": np.abs(x + half_x) < tol,
             "absorbing_xmax": np.abs(x - half_x) < tol,
             "absorbing_ymin": np.abs(y + half_y) < tol,
             "absorbing_ymax": np.abs(y - half_y) < tol,
             "absorbing_bottom": np.abs(z - bottom) < tol, "top": np.abs(z) < tol}
    faces = {k: boundary[v].astype(np.int64) for k, v in named.items()}
    faces["absorbing"] = np.sort(np.concatenate([faces[k] for k in ABSORBING_FACES]))
    return faces, boundary, mid


def build_box_mesh(width: float, depth: float, element_size: float,
                   length: float | None = None, kind: str = "hex") -> FarFieldMesh:
    """A plain box of elastic continuum, no DEM box cut out: x in [-width/2, width/2],
    y in [-length/2, length/2] (``length`` = ``width`` by default), z in [-depth, 0] [m],
    elements of edge ``element_size`` [m] (which must divide the three), hexahedra or
    ``kind="tet"`` (six tetrahedra each).

    Boundaries: ``top`` (z = 0), ``absorbing_xmin``, ``absorbing_xmax``,
    ``absorbing_ymin``, ``absorbing_ymax``, ``absorbing_bottom`` and their union
    ``absorbing``: the names the dashpots and the geostatic start use; fix them, roller
    them or give them dashpots as a problem needs."""
    length = width if length is None else length
    for name, value in (("width", width), ("length", length), ("depth", depth),
                        ("element_size", element_size)):
        check_positive(name, value, "m")
    _check_divides(element_size, (("width", width), ("length", length), ("depth", depth)))
    if kind not in ("hex", "tet"):
        raise ParameterError(f"kind must be 'hex' or 'tet', got {kind!r}")
    h = element_size

    def axis(lo, hi):
        return np.linspace(lo, hi, int(round((hi - lo) / h)) + 1)

    mesh = skfem.MeshHex.init_tensor(axis(-width / 2, width / 2), axis(-length / 2, length / 2),
                                     axis(-depth, 0.0))
    if kind == "tet":
        mesh = mesh.to_meshtet()
    boundaries, _, _ = _outer_faces(mesh, width / 2, length / 2, -depth, 1e-9 * h)
    return FarFieldMesh(mesh, 0.0, 0.0, float(h), boundaries)


def build_column_mesh(length: float, element_size: float, width: float | None = None,
                      kind: str = "hex") -> FarFieldMesh:
    """A vertical column, z in [-length, 0], of one element in cross-section (``width``,
    default ``element_size``) [m]: for wave-speed and absorption checks. Boundaries: ``top``
    (z = 0), ``absorbing_bottom`` (= ``absorbing``) and ``sides``."""
    check_positive("length", length, "m")
    check_positive("element_size", element_size, "m")
    _check_divides(element_size, (("length", length),))
    w = element_size if width is None else width
    n = int(round(length / element_size))
    mesh = skfem.MeshHex.init_tensor(np.array([0.0, w]), np.array([0.0, w]),
                                     np.linspace(-length, 0.0, n + 1))
    if kind == "tet":
        mesh = mesh.to_meshtet()
    boundary = mesh.boundary_facets()
    z = mesh.p[2, mesh.facets[:, boundary]]
    tol = 1e-9 * element_size
    top = np.all(np.abs(z) < tol, axis=0)
    bottom = np.all(np.abs(z + length) < tol, axis=0)
    boundaries = {"top": boundary[top], "absorbing_bottom": boundary[bottom],
                  "absorbing": boundary[bottom], "sides": boundary[~top & ~bottom]}
    return FarFieldMesh(mesh, 0.0, 0.0, float(element_size),
                        {k: v.astype(np.int64) for k, v in boundaries.items()})
