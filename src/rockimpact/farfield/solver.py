"""The elastic far field: explicit central differences on a lumped-mass mesh.

One integrator for every spatial operator (the FE element operator now; the FD zone
operator shares it)::

    r      = f_static + f_ext - K u_n
    v_n+1/2 = [(m - dt/2 c) v_n-1/2 + dt r] / (m + dt/2 c)      (dashpots trapezoidal)
    v = 0 on fixed dofs;  u_n+1 = u_n + dt v_n+1/2

The dashpots are taken semi-implicitly (dt/2 c with the mass, as SPECFEM folds its Stacey
terms into the mass): the explicit form goes unstable near the stable step
(reference/far_field.md, 2.1). The energy ledger is the discrete one that this scheme
conserves exactly::

    kinetic = 1/2 m v_n+1/2^2,   strain = 1/2 (K u_n) . u_n+1,
    dashpot += dt c vbar^2,      work += dt f_ext . vbar,      vbar = (v_n-1/2 + v_n+1/2)/2

so kinetic + strain + dashpot - work stays at its initial value to round-off.
"""

from __future__ import annotations

import numpy as np

from ..errors import NonFiniteError, ParameterError, TimeStepError, check_positive
from ..materials import ElasticMaterial
from ..roles import Absorber, FarField, FarFieldEnergy, InterfaceLoads, InterfaceSurface
from . import kernels as numba_kernels
from . import reference as numpy_kernels
from .mesh import FarFieldMesh
from .operators import Discretisation, Elements, FlacZones, lumped_mass, stable_time_step

BACKENDS = {"numba": numba_kernels, "numpy": numpy_kernels}


class ElasticFE(FarField):
    """Linear elastic far field, trilinear hexahedra (or linear tetrahedra), lumped mass.

    Parameters
    ----------
    mesh : FarFieldMesh
        The mesh and its named boundaries.
    material : ElasticMaterial
        E [Pa], nu [-], rho [kg/m3] (the paper: 100 MPa, 0.25, 1720).
    absorber : Absorber, optional
        Damping of the far field (``LysmerKuhlemeyer()`` dashpots on its absorbing faces).
    backend : {"numba", "numpy"}
        Kernels of the internal force.
    discretisation : Discretisation, optional
        The spatial operator (finite :class:`~rockimpact.farfield.operators.Elements` by
        default).

    Notes
    -----
    Between stages a scene changes it only through :meth:`fix`, :meth:`fix_dofs`,
    :meth:`release`, :meth:`set_static_load`, :meth:`add_static_load` and
    :meth:`set_damping`.
    """

    default_discretisation = Elements

    def __init__(self, mesh: FarFieldMesh, material: ElasticMaterial,
                 absorber: Absorber | None = None, backend: str = "numba",
                 discretisation: Discretisation | None = None):
        if backend not in BACKENDS:
            raise ParameterError(f"backend must be one of {sorted(BACKENDS)}, got {backend!r}")
        self.mesh, self.material = mesh, material
        self.backend = backend
        self.kernels = BACKENDS[backend]
        self.discretisation = discretisation or self.default_discretisation()
        self.operator = self.discretisation.operator(mesh.mesh, material)
        self.stiffness = self.operator.assemble()
        self.mass = lumped_mass(mesh.mesh, material.density, self.operator.volumes)
        n = self.operator.n_dofs
        self._fixed = np.zeros(n, dtype=bool)
        self.u = np.zeros(n)
        self.v = np.zeros(n)
        self._f_static = np.zeros(n)
        self.set_damping(absorber)
        self.time = 0.0
        self.steps = 0
        self._fe = np.zeros(self.operator.dofs.shape)
        self._f_int = np.zeros(n)
        self._t_offsets, self._t_slots = self.kernels.transpose_dofs(self.operator.dofs, n)
        self._kinetic = 0.0
        self._strain = 0.0
        self.dashpot_energy = 0.0
        self.external_work = 0.0
        self._dt_stable = None

    # ---------------------------------------------------------------- set-up
    @property
    def n_dofs(self) -> int:
        return self.operator.n_dofs

    def dofs_of(self, nodes, components=(0, 1, 2)) -> np.ndarray:
        """Global dofs of ``nodes`` for ``components`` (0 = x, 1 = y, 2 = z)."""
        nodes = np.asarray(nodes, dtype=np.int64)
        return (3 * nodes[:, None] + np.asarray(components)[None, :]).ravel()

    def fix(self, name: str, components=(0, 1, 2)) -> None:
        """Fix the ``components`` of every node of boundary ``name``."""
        self.fix_dofs(self.dofs_of(self.mesh.boundary_nodes(name), components))

    def fix_dofs(self, dofs) -> None:
        """Fix the degrees of freedom ``dofs`` (their velocity stays 0)."""
        self._fixed[np.asarray(dofs, dtype=np.int64)] = True

    def fixed_dofs(self) -> np.ndarray:
        """The fixed dofs as a read-only mask (3 nn,)."""
        view = self._fixed.view()
        view.flags.writeable = False
        return view

    def release(self, keep=()) -> np.ndarray:
        """Free every fixed dof but the dofs ``keep``; returns the mask of those freed."""
        freed = self._fixed.copy()
        self._fixed[...] = False
        self._fixed[np.asarray(keep, dtype=np.int64)] = True
        freed &= ~self._fixed
        return freed

    def set_static_load(self, f: np.ndarray) -> None:
        """Replace the constant nodal load per dof (3 nn,) [N]."""
        f = np.asarray(f, dtype=np.float64)
        if f.shape != (self.n_dofs,) or not np.isfinite(f).all():
            raise ParameterError(f"a static load must be finite with shape ({self.n_dofs},) [N]")
        self._f_static = f.copy()

    def add_static_load(self, f: np.ndarray) -> None:
        """Add a constant nodal load per dof (3 nn,) [N]."""
        self.set_static_load(self._f_static + f)

    def set_damping(self, absorber: Absorber | None) -> None:
        """Take the dashpots of ``absorber`` (or none) in place of the present ones."""
        self.absorber = absorber
        self.damping = (np.zeros(self.operator.n_dofs) if absorber is None else
                        absorber.coefficients(self.mesh, self.material, self.mass))

    def reactions(self) -> np.ndarray:
        """The reactions the fixed dofs carry now, K u - f_static there (0 elsewhere) [N]."""
        return np.where(self._fixed, self.internal_force() - self._f_static, 0.0)

    def stable_time_step(self) -> float:
        """2 / omega_max of the undamped operator [s] (computed once)."""
        if self._dt_stable is None:
            self._dt_stable = stable_time_step(self.stiffness, self.mass)
        return self._dt_stable

    def interface(self, boundary: str = "interface") -> InterfaceSurface:
        """The faces of ``boundary`` as triangles facing the grains, where they are now."""
        return self.mesh.interface_surface(boundary, self.node_displacement())

    # ---------------------------------------------------------------- stepping
    def internal_force(self, u: np.ndarray | None = None) -> np.ndarray:
        """K u [N] (of the current displacement by default)."""
        op = self.operator
        out = np.empty(self.n_dofs)
        self.kernels.internal_force(self.u if u is None else u, op.dofs, op.group, op.matrices,
                                    self._t_offsets, self._t_slots, self._fe, out)
        return out

    def advance(self, dt: float, loads: InterfaceLoads | None = None) -> float:
        """One central-difference step of ``dt`` [s] under the nodal ``loads`` [N]; returns
        their work dt F . vbar [J]."""
        f_ext = self._f_static.copy()
        loaded = loads is not None and loads.node_ids.size
        if loaded:
            np.add.at(f_ext.reshape(-1, 3), loads.node_ids, loads.forces)
        op = self.operator
        self.kernels.internal_force(self.u, op.dofs, op.group, op.matrices, self._t_offsets,
                                    self._t_slots, self._fe, self._f_int)
        v_old = self.v
        half = 0.5 * dt * self.damping
        v = ((self.mass - half) * v_old + dt * (f_ext - self._f_int)) / (self.mass + half)
        v[self._fixed] = 0.0
        u_old_force = self._f_int
        self.u += dt * v
        self.v = v
        vbar = 0.5 * (v_old + v)
        self._kinetic = 0.5 * float(np.sum(self.mass * v * v))
        if not np.isfinite(self._kinetic):
            node = int(np.flatnonzero(~np.isfinite(v))[0]) // 3 if (~np.isfinite(v)).any() else -1
            raise NonFiniteError(f"far field step {self.steps + 1}: velocity of node {node} is "
                                 f"not finite (dt = {dt:.4g} s, stable step "
                                 f"{self.stable_time_step():.4g} s)")
        # plain sums, not BLAS dots: OpenBLAS threads spinning after a call would steal the
        # cores from the next Numba parallel region
        self._strain = 0.5 * float(np.sum(u_old_force * self.u))
        self.dashpot_energy += dt * float(np.sum(self.damping * vbar * vbar))
        self.external_work += dt * float(np.sum(f_ext * vbar))
        self.time += dt
        self.steps += 1
        if not loaded:
            return 0.0
        return dt * float(np.sum(loads.forces * vbar.reshape(-1, 3)[loads.node_ids]))

    def run(self, dt: float, steps: int, loads=None) -> None:
        """``steps`` steps of ``dt`` [s]; ``loads(fe)`` may return the loads of each step.

        A step above the stable one raises :class:`TimeStepError`.
        """
        check_positive("dt", dt, "s")
        if dt > self.stable_time_step():
            raise TimeStepError(f"dt = {dt:.4g} s exceeds the far field's stable step "
                                f"{self.stable_time_step():.4g} s")
        for _ in range(steps):
            self.advance(dt, loads(self) if loads is not None else None)

    def energy(self) -> FarFieldEnergy:
        """The energy ledger after the last step [J]."""
        return FarFieldEnergy(self._kinetic, self._strain, self.dashpot_energy, self.external_work)

    def node_velocity(self) -> np.ndarray:
        """Nodal velocities (nn, 3) at the last half step [m/s]."""
        return self.v.reshape(-1, 3)

    def node_displacement(self) -> np.ndarray:
        """Nodal displacements (nn, 3) [m]."""
        return self.u.reshape(-1, 3)


class ElasticFD(ElasticFE):
    """The FLAC-style structured finite-difference far field of the source paper: zones of
    two overlays of five tetrahedra with mixed discretisation (reference/far_field.md, 6),
    on the same hexahedral mesh, integrator, dashpots and ledger as :class:`ElasticFE`.
    Parameters as :class:`ElasticFE`."""

    default_discretisation = FlacZones
