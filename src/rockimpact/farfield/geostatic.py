"""Geostatic start of the far field (the paper's stages iii-iv).

Initial stress with K0 set directly, compression negative, z up, surface at z = 0::

    sigma_v(z) = rho g z,   sigma0 = diag(K0 sigma_v, K0 sigma_v, sigma_v)

div sigma0 + rho g = 0 holds for any K0 (sigma_h depends on z only); the side boundaries
carry the lateral load. K0 is set, not solved for: elastic gravity loading with rollers
would give nu/(1 - nu), not the granular K0 (Itasca, "Initial Conditions").

In the explicit scheme the initial stress enters as the constant force -f_sigma0,
f_sigma0 = int B^T sigma0 dV, beside gravity f_g and the traction the DEM exerts on the
interface in equilibrium, f_t = int (sigma0 n) . N dS (n out of the far field). With the
outer faces fixed, f_g + f_t - f_sigma0 vanishes at every free dof and equals minus the
reaction at the fixed ones. Switching to dashpots applies those reactions as constant
forces and keeps the face edges pinned, so the far field stays at rest
(docs/notes/far_field.md 3.3 and 4; Itasca's force-reaction, OpenSees stage 0 -> 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import constants
from ..errors import ParameterError, check_positive
from ..roles import Operation
from .mesh import ABSORBING_FACES

_GAUSS = np.array([-1.0, 1.0]) / np.sqrt(3.0)


def geostatic_stress(z, density: float, k0: float, g: float = constants.GRAVITY) -> np.ndarray:
    """sigma0 (..., 3, 3) [Pa] at heights ``z`` [m] (z <= 0), tension positive."""
    sigma_v = density * g * np.minimum(np.asarray(z, dtype=float), 0.0)
    out = np.zeros(np.shape(z) + (3, 3))
    out[..., 0, 0] = out[..., 1, 1] = k0 * sigma_v
    out[..., 2, 2] = sigma_v
    return out


def initial_stress_force(far_field, k0: float, g: float = constants.GRAVITY) -> np.ndarray:
    """f_sigma0 = int B^T sigma0 dV per dof [N], by the far field's discretisation's
    quadrature (2 x 2 x 2 Gauss points for hexahedra, exact for the linear sigma0; the
    centroid of each constant-strain tetrahedron of the FD zones' overlays)."""
    mesh, rho = far_field.mesh.mesh, far_field.material.density
    t = mesh.t.T
    corners = mesh.p.T[t]
    f = np.zeros(far_field.n_dofs)
    points, weights, grads = far_field.discretisation.quadrature(corners)
    sigma = geostatic_stress(points[..., 2], rho, k0, g)  # (ne, q, 3, 3)
    fe = np.einsum("eq,eqij,eqaj->eai", weights, sigma, grads).reshape(len(t), -1)
    np.add.at(f, far_field.operator.dofs, fe)
    return f


def gravity_force(far_field, g: float = constants.GRAVITY) -> np.ndarray:
    """f_g = -m g e_z per dof [N] (the lumped masses; consistent for box hexahedra)."""
    f = np.zeros(far_field.n_dofs)
    f[2::3] = -far_field.mass[2::3] * g
    return f


def interface_traction(far_field, k0: float, g: float = constants.GRAVITY,
                       boundary: str = "interface") -> np.ndarray:
    """f_t = int (sigma0 n) . N dS over the quads of ``boundary`` (n out of the far field),
    2 x 2 Gauss points with bilinear N: the load the settled DEM puts on the interface [N]."""
    mesh = far_field.mesh
    facets = mesh.boundaries[boundary]
    nodes = mesh.mesh.facets[:, facets].T  # (k, 4), cyclic around each quad
    if nodes.shape[1] != 4:
        raise ParameterError("interface tractions are integrated on quadrilateral faces")
    x = mesh.mesh.p.T[nodes]  # (k, 4, 3)
    normals = mesh.facet_normals(boundary)
    areas = mesh.facet_areas(boundary)
    f = np.zeros((mesh.n_nodes, 3))
    rho = far_field.material.density
    for s in _GAUSS:
        for r in _GAUSS:
            shape = 0.25 * np.array([(1 - s) * (1 - r), (1 + s) * (1 - r), (1 + s) * (1 + r), (1 - s) * (1 + r)])
            point = np.einsum("a,kad->kd", shape, x)
            traction = np.einsum("kij,kj->ki", geostatic_stress(point[:, 2], rho, k0, g), normals)
            for a in range(4):
                np.add.at(f, nodes[:, a], (0.25 * areas * shape[a])[:, None] * traction)
    return f.ravel()


@dataclass
class GeostaticState:
    """Equilibrium of the initial stress with the outer faces fixed.

    Attributes
    ----------
    k0 : float
        sigma_h / sigma_v [-].
    residual : float
        Largest out-of-balance force at a free dof over the largest f_sigma0 entry [-].
    reactions : (ndof,) float array
        Reactions at the fixed dofs [N] (zero elsewhere).
    """

    k0: float
    residual: float
    reactions: np.ndarray


def start_geostatic(far_field, k0: float, g: float = constants.GRAVITY,
                    interface_load: bool = True) -> GeostaticState:
    """Put the far field in its K0 initial state with the absorbing faces fixed.

    Sets the far field's static load to f_g + f_t - f_sigma0 (f_t only if
    ``interface_load``, i.e. when the DEM is not coupled yet) and fixes the absorbing faces;
    returns the equilibrium check and the reactions.
    """
    check_positive("k0", k0, "-")
    for face in ABSORBING_FACES:
        far_field.fix(face)
    f_sigma = initial_stress_force(far_field, k0, g)
    static = gravity_force(far_field, g) - f_sigma
    if interface_load:
        static += interface_traction(far_field, k0, g)
    far_field.set_static_load(static)
    fixed = far_field.fixed_dofs()
    residual = float(np.abs(static[~fixed]).max() / np.abs(f_sigma).max())
    reactions = np.where(fixed, -static, 0.0)
    return GeostaticState(float(k0), residual, reactions)


def edge_nodes(mesh) -> np.ndarray:
    """Nodes on the lines where two absorbing faces meet (pinned after the switch)."""
    counts = np.zeros(mesh.n_nodes, dtype=int)
    for face in ABSORBING_FACES:
        counts[mesh.boundary_nodes(face)] += 1
    return np.flatnonzero(counts >= 2)


def switch_to_absorbing(far_field, reactions, absorber) -> None:
    """Stage iv: free the absorbing faces, apply the ``reactions`` per dof [N] they carried
    (or a :class:`GeostaticState`'s) as constant forces, keep the face edges pinned, and
    install the ``absorber``'s dashpots (in place of any settling damping)."""
    if isinstance(reactions, GeostaticState):
        reactions = reactions.reactions
    freed = far_field.release(keep=far_field.dofs_of(edge_nodes(far_field.mesh)))
    far_field.add_static_load(np.where(freed, reactions, 0.0))
    far_field.set_damping(absorber)


def _elastic(sim):
    """The simulation's far field, which a staged operation needs to be an ElasticFE."""
    from .solver import ElasticFE

    if not isinstance(sim.farfield, ElasticFE):
        raise TypeError(f"the staged start needs an ElasticFE far field (or a subclass), got "
                        f"{type(sim.farfield).__name__}")
    return sim.farfield


class StartGeostatic(Operation):
    """Stage iii on the simulation's far field: the K0 initial stress with the outer faces
    fixed (:func:`start_geostatic`; the coupled grains load the interface themselves)."""

    def __init__(self, k0: float, g: float = constants.GRAVITY, trigger=None):
        check_positive("k0", k0, "-")
        self.k0, self.g, self.trigger = float(k0), float(g), trigger
        self.state: GeostaticState | None = None  # its equilibrium check, once applied

    def apply(self, sim) -> None:
        self.state = start_geostatic(_elastic(sim), self.k0, self.g, interface_load=False)


class SetDamping(Operation):
    """Give the simulation's far field the dashpots of ``absorber`` (e.g. a settling
    damping), in place of its present ones."""

    def __init__(self, absorber, trigger=None):
        self.absorber, self.trigger = absorber, trigger

    def apply(self, sim) -> None:
        _elastic(sim).set_damping(self.absorber)


class SwitchToAbsorbing(Operation):
    """Stage iv on the simulation's far field: the reactions its fixed faces carry in the
    present state (K u - f_static there: the far field's weight and initial stress, the
    grains' weight, the strain of stage iii) become constant forces, the faces are freed
    but for their edges, and the ``absorber``'s dashpots replace the settling damping."""

    def __init__(self, absorber, trigger=None):
        self.absorber, self.trigger = absorber, trigger

    def apply(self, sim) -> None:
        ff = _elastic(sim)
        switch_to_absorbing(ff, ff.reactions(), self.absorber)
