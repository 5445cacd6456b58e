"""Far-field operators: element stiffness, lumped mass, the stable step.

Linear elasticity, small strain, isotropic: sigma = lambda tr(eps) I + 2 mu eps. Element
matrices (Hughes 1987, Sect. 3.7)::

    K_e[(a,i),(b,j)] = int_e  lambda d_i N_a d_j N_b + mu d_j N_a d_i N_b
                              + mu delta_ij grad N_a . grad N_b  dV

for trilinear hexahedra (axis-aligned boxes, 2 x 2 x 2 Gauss points) and linear tetrahedra
(one point, exact). Elements are grouped by shape: a uniform structured mesh has a single
element matrix, so assembly is a broadcast and the per-step internal force an
element-by-element product (dem-style kernels in farfield/kernels.py). scikit-fem's generic
``linear_elasticity`` assembly gives the same matrix (tests) but takes tens of seconds on the
paper's mesh (reference/far_field.md, 1.6).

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


def _box_gradients(signs, half):
    """Shape-function gradients (8 gauss, 8 nodes, 3) and the Jacobian determinant of an
    axis-aligned box with corner ``signs`` (8, 3) in {-1, 1} and half sizes ``half`` (3,)."""
    xi = np.array([[a, b, c] for a in _GAUSS for b in _GAUSS for c in _GAUSS])  # (8, 3)
    factors = 1.0 + signs[None, :, :] * xi[:, None, :]  # (g, a, k)
    grads = np.empty((8, 8, 3))
    for k in range(3):
        others = [l for l in range(3) if l != k]
        grads[:, :, k] = (0.125 * signs[None, :, k] * factors[:, :, others[0]]
                          * factors[:, :, others[1]] / half[k])
    return grads, float(np.prod(half))


def _stiffness_from_gradients(grads, weights, lam, mu):
    """sum_g w_g [lambda B_ai B_bj + mu B_aj B_bi + mu delta_ij B_a.B_b] as (3n, 3n)."""
    n = grads.shape[1]
    k = (lam * np.einsum("g,gai,gbj->aibj", weights, grads, grads)
         + mu * np.einsum("g,gaj,gbi->aibj", weights, grads, grads)
         + mu * np.einsum("g,gak,gbk,ij->aibj", weights, grads, grads, np.eye(3)))
    return k.reshape(3 * n, 3 * n)


def _hex_matrix(corners, lam, mu):
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    half = 0.5 * (hi - lo)
    signs = np.sign(corners - 0.5 * (lo + hi))
    if not np.allclose(np.abs(corners - 0.5 * (lo + hi)), half, rtol=0, atol=1e-9 * half.max()):
        raise ParameterError("hexahedra must be axis-aligned boxes (use kind='tet' otherwise)")
    grads, det = _box_gradients(signs, half)
    return _stiffness_from_gradients(grads, np.full(8, det), lam, mu), 8.0 * det


def _tet_matrix(corners, lam, mu):
    edges = (corners[1:] - corners[0]).T  # columns x1-x0, x2-x0, x3-x0
    det = np.linalg.det(edges)
    if not abs(det) > 0:
        raise ParameterError("a tetrahedron has zero volume")
    inv = np.linalg.inv(edges)  # rows: gradients of the barycentric coordinates 1..3
    grads = np.vstack([-inv.sum(axis=0), inv])[None]  # (1, 4, 3)
    volume = abs(det) / 6.0
    return _stiffness_from_gradients(grads, np.array([volume]), lam, mu), volume


def _tet_gradients(x):
    """Gradients (4, 3) of the barycentric functions of tetrahedron ``x`` (4, 3) and its
    volume: grad N_l = -n_l S_l / (3 V) in FLAC's words (Gauss theorem)."""
    edges = (x[1:] - x[0]).T
    inv = np.linalg.inv(edges)
    return np.vstack([-inv.sum(axis=0), inv]), abs(np.linalg.det(edges)) / 6.0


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


def _flac_zone_matrix(corners, lam, mu):
    """The FLAC-style zone operator as a 24 x 24 matrix: two overlays of five constant-strain
    tetrahedra, mixed discretisation (each tetrahedron's volumetric strain replaced by the
    volume-weighted mean of its overlay), sigma = K_b eps_v I + 2 mu dev(eps), nodal forces
    -V sigma grad N, each overlay weighted 1/2 (reference/far_field.md, 6)."""
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    signs = np.sign(corners - 0.5 * (lo + hi))
    bulk = lam + 2.0 * mu / 3.0
    k = np.zeros((24, 24))
    for tets in _flac_overlays(signs):
        geo = [_tet_gradients(corners[t]) for t in tets]
        vol = np.array([v for _, v in geo])
        # volumetric strain of each tet as a row over the 24 zone dofs
        div = np.zeros((len(tets), 24))
        for m, (t, (g, _)) in enumerate(zip(tets, geo)):
            for l, node in enumerate(t):
                div[m, 3 * node:3 * node + 3] = g[l]
        mean_div = vol @ div / vol.sum()
        for m, (t, (g, v)) in enumerate(zip(tets, geo)):
            grad = np.zeros((3, 3, 24))  # d u_i / d x_j as rows over the zone dofs
            for l, node in enumerate(t):
                for i in range(3):
                    grad[i, :, 3 * node + i] = g[l]
            eps = 0.5 * (grad + grad.transpose(1, 0, 2))
            dev = eps - np.eye(3)[:, :, None] * np.trace(eps)[None, None, :] / 3.0
            sigma = bulk * np.eye(3)[:, :, None] * mean_div[None, None, :] + 2.0 * mu * dev
            for l, node in enumerate(t):
                # force on node l: -V sigma . grad N_l, so K = +V grad N_l . sigma (per dof)
                k[3 * node:3 * node + 3] += 0.5 * v * np.einsum("ijc,j->ic", sigma, g[l])
    return k, float(np.prod(hi - lo))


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
    def element_matrix(self, corners: np.ndarray, lam: float, mu: float):
        """(K_e (3 nn, 3 nn) [N/m], volume [m3]) of the element with ``corners`` (nn, 3) [m]
        for the Lame constants ``lam`` and ``mu`` [Pa]."""

    @abstractmethod
    def quadrature(self, corners: np.ndarray, group: np.ndarray):
        """Points (ne, q, 3) [m], weights (ne, q) [m3] and shape-function gradients
        (ne, q, nn, 3) [1/m] of every element (``corners`` (ne, nn, 3); ``group`` the shape
        of each, as :class:`ElementOperator` keeps it): int_e B^T sigma dV = sum_q w B^T
        sigma(x_q)."""

    def operator(self, mesh, material: ElasticMaterial) -> "ElementOperator":
        """The element operator of the scikit-fem ``mesh`` for ``material``: one matrix per
        element shape."""
        lam, mu = material.lame_lambda, material.shear_modulus
        t = mesh.t.T.astype(np.int64)  # (ne, nn)
        corners = mesh.p.T[t]  # (ne, nn, 3)
        relative = corners - corners[:, :1, :]
        scale = float(np.abs(relative).max()) or 1.0
        key = np.round(relative.reshape(len(t), -1) / scale, 9)
        shapes, group = np.unique(key, axis=0, return_inverse=True)
        first = np.array([np.flatnonzero(group == g)[0] for g in range(len(shapes))])
        made = [self.element_matrix(corners[e], lam, mu) for e in first]
        matrices = np.stack([m for m, _ in made])
        volumes = np.array([v for _, v in made])[group]
        dofs = (3 * t[:, :, None] + np.arange(3)).reshape(len(t), -1)
        return ElementOperator(dofs, group.astype(np.int64).ravel(), matrices, volumes,
                               3 * mesh.p.shape[1])


class Elements(Discretisation):
    """Finite elements: trilinear hexahedra (axis-aligned boxes, 2 x 2 x 2 Gauss points) or
    linear tetrahedra (one point, exact), by the mesh's element."""

    name = "fe"

    def element_matrix(self, corners, lam, mu):
        if corners.shape[0] == 8:
            return _hex_matrix(corners, lam, mu)
        if corners.shape[0] == 4:
            return _tet_matrix(corners, lam, mu)
        raise ParameterError(f"elements with {corners.shape[0]} nodes are not supported "
                             "(hex8, tet4)")

    def quadrature(self, corners, group):
        if corners.shape[1] == 4:
            return _tet_quadrature(corners, False, group)
        return _hex_quadrature(corners)


class FlacZones(Discretisation):
    """The FLAC-style zones of the source paper's finite-difference far field: each
    hexahedral zone two overlays of five constant-strain tetrahedra with mixed
    discretisation (:func:`_flac_zone_matrix`)."""

    name = "fd"

    def element_matrix(self, corners, lam, mu):
        if corners.shape[0] != 8:
            raise ParameterError("the FD zone operator needs hexahedral zones (kind='hex')")
        return _flac_zone_matrix(corners, lam, mu)

    def quadrature(self, corners, group):
        return _tet_quadrature(corners, True, group)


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
    lo, hi = corners.min(axis=1), corners.max(axis=1)
    half = 0.5 * (hi - lo)
    centre = 0.5 * (lo + hi)
    signs = np.sign(corners - centre[:, None, :])  # (ne, 8, 3)
    xi = np.array([[a, b, c] for a in _GAUSS for b in _GAUSS for c in _GAUSS])  # (8, 3)
    points = centre[:, None, :] + xi[None] * half[:, None, :]
    factors = 1.0 + signs[:, None, :, :] * xi[None, :, None, :]  # (ne, q, a, k)
    grads = np.empty(factors.shape)
    for k in range(3):
        o = [l for l in range(3) if l != k]
        grads[..., k] = 0.125 * signs[:, None, :, k] * factors[..., o[0]] * factors[..., o[1]] / half[:, None, None, k]
    weights = np.repeat(np.prod(half, axis=1)[:, None], 8, axis=1)
    return points, weights, grads


def _tet_quadrature(corners, zones: bool, group):
    """Centroid rule over tetrahedra: the tets themselves (tet4), or the two overlays of five
    tets of each FD zone, each overlay weighted 1/2. Elements of one shape (``group``) share
    their tetrahedra, volumes and gradients."""
    ne, nn = corners.shape[:2]
    q = 10 if zones else 1
    points = np.empty((ne, q, 3))
    weights = np.empty((ne, q))
    grads = np.zeros((ne, q, nn, 3))
    for g in np.unique(group):
        members = np.flatnonzero(group == g)
        c0 = corners[members[0]]
        if zones:
            signs = np.sign(c0 - 0.5 * (c0.min(axis=0) + c0.max(axis=0)))
            tets, share = [t for overlay in _flac_overlays(signs) for t in overlay], 0.5
        else:
            tets, share = [list(range(4))], 1.0
        for m, tet in enumerate(tets):
            grad, volume = _tet_gradients(c0[tet])
            points[members, m] = corners[members][:, tet].mean(axis=1)
            weights[members, m] = share * volume
            grads[np.ix_(members, [m], tet)] = grad
    return points, weights, grads


def lumped_mass(mesh, density: float, volumes: np.ndarray) -> np.ndarray:
    """Row-sum lumped mass per dof (3 nn,) [kg]: each element gives rho V / n_nodes to each
    of its nodes (exact for hex8 boxes and tet4: int N_a dV = V / n_nodes)."""
    t = mesh.t
    share = np.repeat(density * volumes / t.shape[0], t.shape[0])
    node_mass = np.bincount(t.T.ravel(), share, minlength=mesh.p.shape[1])
    return np.repeat(node_mass, 3)


def stable_time_step(stiffness: sp.spmatrix, mass: np.ndarray) -> float:
    """2 / omega_max with omega_max^2 the largest eigenvalue of M^-1 K (lumped M) [s]:
    the stability limit of central differences without damping."""
    scale = sp.diags(1.0 / np.sqrt(mass))
    a = scale @ stiffness @ scale
    lam = spla.eigsh(a, k=1, which="LA", return_eigenvectors=False, tol=1e-6)[0]
    return 2.0 / math.sqrt(lam)
