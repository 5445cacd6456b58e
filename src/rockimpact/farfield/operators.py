"""Far-field operators: element stiffness, lumped mass, the stable step.

Linear elasticity, small strain, isotropic: sigma = lambda tr(eps) I + 2 mu eps. Element
matrices (Hughes 1987, Sect. 3.7)::

    K_e[(a,i),(b,j)] = int_e  lambda d_i N_a d_j N_b + mu d_j N_a d_i N_b
                              + mu delta_ij grad N_a . grad N_b  dV

for trilinear hexahedra (axis-aligned boxes, 2 x 2 x 2 Gauss points) and linear tetrahedra
(one point, exact). Elements are grouped by shape: a uniform structured mesh has a single
element matrix, so assembly is a broadcast and the per-step internal force an
element-by-element product (dem-style kernels in farfield/kernels.py); the matrices of all
shapes are built at once, vectorised over elements (a graded mesh has one per element).
scikit-fem's generic ``linear_elasticity`` assembly gives the same matrix (tests) but takes
tens of seconds on the paper's mesh (docs/notes/far_field.md, 1.6).

The structured finite-difference backend of the paper (FLAC3D's mixed-discretisation zones)
is linear too: its zone operator is built here as a 24 x 24 matrix and runs in the same
element-by-element kernel and integrator. Each discretisation is an object
(:class:`Elements`, :class:`FlacZones`) that supplies its element matrices and the
quadrature of its initial stress.

Degrees of freedom are node-major: dof = 3 node + component.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..errors import ParameterError
from ..materials import ElasticMaterial

_GAUSS = np.array([-1.0, 1.0]) / math.sqrt(3.0)


def _gauss_points():
    """The 2 x 2 x 2 Gauss points (8, 3) of the reference cube [-1, 1]^3."""
    return np.array([[a, b, c] for a in _GAUSS for b in _GAUSS for c in _GAUSS])


def _box_gradients(signs, half):
    """Shape-function gradients (ne, 8 gauss, 8 nodes, 3) [1/m] of axis-aligned boxes with
    corner ``signs`` (ne, 8, 3) in {-1, 1} and half sizes ``half`` (ne, 3) [m]."""
    xi = _gauss_points()
    factors = 1.0 + signs[:, None, :, :] * xi[None, :, None, :]  # (e, g, a, k)
    grads = np.empty(factors.shape)
    for k in range(3):
        o = [l for l in range(3) if l != k]
        grads[..., k] = (0.125 * signs[:, None, :, k] * factors[..., o[0]] * factors[..., o[1]]
                         / half[:, None, None, k])
    return grads


def _box_geometry(corners):
    """Centres (ne, 3), half sizes (ne, 3) and corner signs (ne, 8, 3) of hexahedra
    ``corners`` (ne, 8, 3), which must be axis-aligned boxes."""
    lo, hi = corners.min(axis=1), corners.max(axis=1)
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    offset = corners - centre[:, None, :]
    if not np.allclose(np.abs(offset), half[:, None, :], rtol=0,
                       atol=1e-9 * float(half.max(initial=1.0))):
        raise ParameterError("hexahedra must be axis-aligned boxes (use kind='tet' otherwise)")
    return centre, half, np.sign(offset)


def _stiffness_from_gradients(grads, weights, lam, mu):
    """sum_g w_g [lambda B_ai B_bj + mu B_aj B_bi + mu delta_ij B_a.B_b] as (ne, 3n, 3n)
    from gradients (ne, g, n, 3) and weights (ne, g)."""
    ne, _, n, _ = grads.shape
    k = (lam * np.einsum("eg,egai,egbj->eaibj", weights, grads, grads)
         + mu * np.einsum("eg,egaj,egbi->eaibj", weights, grads, grads))
    laplace = mu * np.einsum("eg,egak,egbk->eab", weights, grads, grads)
    k += laplace[:, :, None, :, None] * np.eye(3)[None, None, :, None, :]
    return k.reshape(ne, 3 * n, 3 * n)


def _hex_matrices(corners, lam, mu):
    _, half, signs = _box_geometry(corners)
    det = np.prod(half, axis=1)
    weights = np.repeat(det[:, None], 8, axis=1)
    return _stiffness_from_gradients(_box_gradients(signs, half), weights, lam, mu), 8.0 * det


def _tet_gradients(x):
    """Gradients (ne, 4, 3) [1/m] of the barycentric functions of tetrahedra ``x``
    (ne, 4, 3) and their volumes (ne,): grad N_l = -n_l S_l / (3 V) in FLAC's words."""
    edges = np.transpose(x[:, 1:] - x[:, :1], (0, 2, 1))  # columns x1-x0, x2-x0, x3-x0
    det = np.linalg.det(edges)
    if not np.all(np.abs(det) > 0):
        raise ParameterError("a tetrahedron has zero volume")
    inv = np.linalg.inv(edges)  # rows: gradients of the barycentric coordinates 1..3
    return np.concatenate([-inv.sum(axis=1, keepdims=True), inv], axis=1), np.abs(det) / 6.0


def _tet_matrices(corners, lam, mu):
    grads, volume = _tet_gradients(corners)
    return _stiffness_from_gradients(grads[:, None], volume[:, None], lam, mu), volume


def _flac_overlays(signs):
    """Two overlays of five tetrahedra of a hexahedral zone (FLAC3D, "Numerical
    Implementation"): per overlay a central tetrahedron on the corners of one parity and
    four corner tetrahedra, each an opposite-parity corner with its three neighbours."""
    ijk = ((signs + 1) // 2).astype(int)
    index = {tuple(c): a for a, c in enumerate(ijk)}
    overlays = []
    for parity in (0, 1):
        centre = [a for a, c in enumerate(ijk) if c.sum() % 2 == parity]
        tets = [centre]
        for a, c in enumerate(ijk):
            if c.sum() % 2 != parity:
                neighbours = [index[tuple(np.where(np.arange(3) == k, 1 - c[k], c))] for k in range(3)]
                tets.append([a] + neighbours)
        overlays.append(tets)
    return overlays


def _by_corner_order(corners):
    """Groups of zones whose corners come in the same order, as (member indices, the
    overlays of that order): the tetrahedra of a zone follow from its corner signs."""
    _, _, signs = _box_geometry(corners)
    orders, which = np.unique(signs.reshape(len(signs), -1), axis=0, return_inverse=True)
    which = which.ravel()
    return [(np.flatnonzero(which == k), _flac_overlays(order.reshape(8, 3)))
            for k, order in enumerate(orders)]


def _flac_zone_matrices(corners, lam, mu):
    """The FLAC-style zone operator as 24 x 24 matrices (ne, 24, 24): two overlays of five
    constant-strain tetrahedra, mixed discretisation (each tetrahedron's volumetric strain
    replaced by the volume-weighted mean of its overlay), sigma = K_b eps_v I + 2 mu dev(eps),
    nodal forces -V sigma grad N, each overlay weighted 1/2 (docs/notes/far_field.md, 6).

    Per tetrahedron (gradients g_a, volume V) the block of nodes a, b, components i, c is
    V mu [delta_ic g_a.g_b / 2 + g_ac g_bi / 2 - g_ai g_bc / 3] (the deviatoric part), and
    node a against every zone dof (n, c) gets V K_b g_ai div_nc / 2 (the overlay's mean
    volumetric strain)."""
    bulk = lam + 2.0 * mu / 3.0
    eye = np.eye(3)
    k = np.zeros((len(corners), 8, 3, 8, 3))
    for members, overlays in _by_corner_order(corners):
        x = corners[members]
        kz = np.zeros((len(members), 8, 3, 8, 3))
        for tets in overlays:
            geo = [_tet_gradients(x[:, t]) for t in tets]  # each (m, 4, 3), (m,)
            vol = np.stack([v for _, v in geo], axis=1)  # (m, 5)
            div = np.zeros((len(members), 8, 3))  # the overlay's mean divergence per dof
            for t, (g, v) in zip(tets, geo):
                div[:, t] += v[:, None, None] * g
            div /= vol.sum(axis=1)[:, None, None]
            for t, (g, v) in zip(tets, geo):
                dot = np.einsum("eak,ebk->eab", g, g)
                dev = (0.5 * dot[:, :, None, :, None] * eye[None, None, :, None, :]
                       + 0.5 * np.einsum("eac,ebi->eaibc", g, g)
                       - np.einsum("eai,ebc->eaibc", g, g) / 3.0)
                dev *= (mu * v)[:, None, None, None, None]
                for a in range(4):
                    for b in range(4):
                        kz[:, t[a], :, t[b], :] += dev[:, a, :, b, :]
                    kz[:, t[a]] += (0.5 * bulk * v[:, None, None, None] * g[:, a, :, None, None]
                                    * div[:, None, :, :])
        k[members] = kz
    return k.reshape(len(corners), 24, 24), np.prod(corners.max(axis=1) - corners.min(axis=1),
                                                     axis=1)


@dataclass
class ElementOperator:
    """K u element by element: one matrix per element shape.

    Attributes
    ----------
    dofs : (ne, nd) int64 array
        Global dofs of each element, node-major.
    group : (ne,) int64 array
        Index of each element's matrix in ``matrices``.
    matrices : (ng, nd, nd) float array
        Element stiffness matrices [N/m].
    volumes : (ne,) float array
        Element volumes [m3].
    n_dofs : int
    """

    dofs: np.ndarray
    group: np.ndarray
    matrices: np.ndarray
    volumes: np.ndarray
    n_dofs: int

    def assemble(self) -> sp.csr_matrix:
        """The global stiffness matrix (CSR) [N/m]."""
        nd = self.dofs.shape[1]
        rows = np.repeat(self.dofs, nd, axis=1).ravel()
        cols = np.tile(self.dofs, (1, nd)).ravel()
        vals = self.matrices[self.group].reshape(len(self.group), -1).ravel()
        return sp.csr_matrix((vals, (rows, cols)), shape=(self.n_dofs, self.n_dofs))


class Discretisation(ABC):
    """How the continuum is discretised on a mesh: the stiffness matrix of one element (or
    zone) and the quadrature with which its initial stress becomes nodal forces. The
    far field's integrator, mass and dashpots are the same for every discretisation.

    Attributes
    ----------
    name : str
        Its short name (the far-field backend's, e.g. "fe").
    """

    name: str = ""

    @abstractmethod
    def element_matrices(self, corners: np.ndarray, lam: float, mu: float):
        """(K_e (ne, 3 nn, 3 nn) [N/m], volumes (ne,) [m3]) of the elements with ``corners``
        (ne, nn, 3) [m] for the Lame constants ``lam`` and ``mu`` [Pa], all at once."""

    @abstractmethod
    def quadrature(self, corners: np.ndarray):
        """Points (ne, q, 3) [m], weights (ne, q) [m3] and shape-function gradients
        (ne, q, nn, 3) [1/m] of every element (``corners`` (ne, nn, 3)):
        int_e B^T sigma dV = sum_q w B^T sigma(x_q)."""

    def operator(self, mesh, material: ElasticMaterial) -> "ElementOperator":
        """The element operator of the scikit-fem ``mesh`` for ``material``: one matrix per
        element shape, the shapes' matrices built in one vectorised call."""
        lam, mu = material.lame_lambda, material.shear_modulus
        t = mesh.t.T.astype(np.int64)  # (ne, nn)
        corners = mesh.p.T[t]  # (ne, nn, 3)
        relative = corners - corners[:, :1, :]
        scale = float(np.abs(relative).max()) or 1.0
        key = np.round(relative.reshape(len(t), -1) / scale, 9)
        _, first, group = np.unique(key, axis=0, return_index=True, return_inverse=True)
        matrices, volumes = self.element_matrices(corners[first], lam, mu)
        dofs = (3 * t[:, :, None] + np.arange(3)).reshape(len(t), -1)
        group = group.astype(np.int64).ravel()
        return ElementOperator(dofs, group, matrices, volumes[group], 3 * mesh.p.shape[1])


class Elements(Discretisation):
    """Finite elements: trilinear hexahedra (axis-aligned boxes, 2 x 2 x 2 Gauss points) or
    linear tetrahedra (one point, exact), by the mesh's element."""

    name = "fe"

    def element_matrices(self, corners, lam, mu):
        if corners.shape[1] == 8:
            return _hex_matrices(corners, lam, mu)
        if corners.shape[1] == 4:
            return _tet_matrices(corners, lam, mu)
        raise ParameterError(f"elements with {corners.shape[1]} nodes are not supported "
                             "(hex8, tet4)")

    def quadrature(self, corners):
        if corners.shape[1] == 4:
            return _tet_quadrature(corners, zones=False)
        return _hex_quadrature(corners)


class FlacZones(Discretisation):
    """The FLAC-style zones of the source paper's finite-difference far field: each
    hexahedral zone two overlays of five constant-strain tetrahedra with mixed
    discretisation (:func:`_flac_zone_matrices`)."""

    name = "fd"

    def element_matrices(self, corners, lam, mu):
        if corners.shape[1] != 8:
            raise ParameterError("the FD zone operator needs hexahedral zones (kind='hex')")
        return _flac_zone_matrices(corners, lam, mu)

    def quadrature(self, corners):
        return _tet_quadrature(corners, zones=True)


def element_operator(mesh, material: ElasticMaterial,
                     discretisation: Discretisation | None = None) -> ElementOperator:
    """The element operator of a hex8 or tet4 scikit-fem mesh for ``material`` under
    ``discretisation`` (finite :class:`Elements` by default)."""
    discretisation = discretisation or Elements()
    if not isinstance(discretisation, Discretisation):
        raise ParameterError(f"discretisation must be a Discretisation (Elements() or "
                             f"FlacZones()), got {discretisation!r}")
    return discretisation.operator(mesh, material)


def _hex_quadrature(corners):
    """2 x 2 x 2 Gauss points of every axis-aligned box (exact for a linear stress)."""
    centre, half, signs = _box_geometry(corners)
    points = centre[:, None, :] + _gauss_points()[None] * half[:, None, :]
    weights = np.repeat(np.prod(half, axis=1)[:, None], 8, axis=1)
    return points, weights, _box_gradients(signs, half)


def _tet_quadrature(corners, zones: bool):
    """Centroid rule over tetrahedra: the tets themselves (tet4), or the two overlays of five
    tets of each FD zone (which follow from its corner order), each overlay weighted 1/2."""
    ne, nn = corners.shape[:2]
    if not zones:
        grads, volume = _tet_gradients(corners)
        return corners.mean(axis=1)[:, None], volume[:, None], grads[:, None]
    points = np.empty((ne, 10, 3))
    weights = np.empty((ne, 10))
    grads = np.zeros((ne, 10, nn, 3))
    for members, overlays in _by_corner_order(corners):
        tets = [t for overlay in overlays for t in overlay]
        for m, tet in enumerate(tets):
            x = corners[members][:, tet]
            grad, volume = _tet_gradients(x)
            points[members, m] = x.mean(axis=1)
            weights[members, m] = 0.5 * volume
            grads[members[:, None], m, np.array(tet)[None, :]] = grad
    return points, weights, grads


def lumped_mass(mesh, density: float, volumes: np.ndarray) -> np.ndarray:
    """Row-sum lumped mass per dof (3 nn,) [kg]: each element gives rho V / n_nodes to each
    of its nodes (exact for hex8 boxes and tet4: int N_a dV = V / n_nodes)."""
    t = mesh.t
    share = np.repeat(density * volumes / t.shape[0], t.shape[0])
    node_mass = np.bincount(t.T.ravel(), share, minlength=mesh.p.shape[1])
    return np.repeat(node_mass, 3)


def element_bound_time_step(operator: ElementOperator, density: float) -> float:
    """A lower bound of the stable step [s], element by element: omega_max^2 of the lumped
    mesh is at most the largest omega_e^2 = lambda_max(K_e) / (rho V_e / n_nodes) of its
    elements (Irons' element eigenvalue theorem; Hughes 1987, The Finite Element Method, Ch. 9).
    On uniform hexahedra it is 20 % below the exact step, and costs one small eigenvalue
    problem per element shape."""
    nodes = operator.dofs.shape[1] // 3
    shape_volume = np.zeros(len(operator.matrices))
    shape_volume[operator.group] = operator.volumes
    lam = np.linalg.eigvalsh(operator.matrices)[:, -1]
    return 2.0 / math.sqrt(float(np.max(lam * nodes / (density * shape_volume))))


def stable_time_step(stiffness: sp.spmatrix, mass: np.ndarray) -> float:
    """2 / omega_max with omega_max^2 the largest eigenvalue of M^-1 K (lumped M) [s]:
    the stability limit of central differences without damping."""
    scale = sp.diags(1.0 / np.sqrt(mass))
    a = scale @ stiffness @ scale
    lam = spla.eigsh(a, k=1, which="LA", return_eigenvectors=False, tol=1e-6)[0]
    return 2.0 / math.sqrt(lam)
