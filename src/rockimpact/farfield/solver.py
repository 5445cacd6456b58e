"""The elastic far field: explicit central differences on a lumped-mass mesh.

One integrator for every spatial operator (the FE element operator now; the FD zone
operator shares it)::

    r      = f_static + f_ext - K u_n
    v_n+1/2 = [(m - dt/2 c) v_n-1/2 + dt r] / (m + dt/2 c)      (dashpots trapezoidal)
    v = 0 on fixed dofs;  u_n+1 = u_n + dt v_n+1/2

The dashpots are taken semi-implicitly (dt/2 c with the mass, as SPECFEM folds its Stacey
terms into the mass): the explicit form goes unstable near the stable step
(docs/notes/far_field.md, 2.1). The energy ledger is the discrete one that this scheme
conserves exactly::

    kinetic = 1/2 m v_n+1/2^2,   strain = 1/2 (K u_n) . u_n+1,
    dashpot += dt c vbar^2,      work += dt f_ext . vbar,      vbar = (v_n-1/2 + v_n+1/2)/2

so kinetic + strain + dashpot - work stays at its initial value to round-off. Prescribed
motions and tied patches (:mod:`rockimpact.farfield.conditions`) set the velocity of their
dofs after the update; the force that takes, f_c = [(m + dt/2 c) v_n+1/2 - (m - dt/2 c)
v_n-1/2] / dt - r, does the work dt f_c . vbar, booked with the loads'.

On its own, with a plain box (:func:`~rockimpact.farfield.mesh.build_box_mesh`), it is a
small elastodynamics code: named constant nodal loads, per-step :class:`NodalLoads`,
rollers, prescribed motions, tied patches, dashpots or mass-proportional damping, and a
direct static solve for settlements (:meth:`ElasticFE.solve_static`).
"""

from __future__ import annotations


import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .. import parallel
from ..errors import NonFiniteError, ParameterError, TimeStepError, check_positive
from ..materials import ElasticMaterial
from ..roles import Absorber, FarField, FarFieldEnergy, InterfaceSurface, NodalLoads
from . import kernels as numba_kernels
from . import reference as numpy_kernels
from .conditions import Condition, PrescribedDisplacement, TiedPatch
from .mesh import FarFieldMesh
from .operators import (Discretisation, Elements, FlacZones, element_bound_time_step,
                        lumped_mass, stable_time_step)

BACKENDS = {"numba": numba_kernels, "numpy": numpy_kernels}
SERIAL_BELOW = 2000  # elements: a smaller model's step runs on one thread (parallel.py)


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
    Its state changes only through :meth:`fix`, :meth:`fix_dofs`, :meth:`roller`,
    :meth:`release`, :meth:`constrain`, :meth:`set_static_load`, :meth:`add_static_load`,
    :meth:`set_load`, :meth:`remove_load`, :meth:`set_damping`, :meth:`solve_static` and
    the steps.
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
        self._loads: dict[str, np.ndarray] = {}
        self._f_static = np.zeros(n)
        self.conditions: list[Condition] = []
        self._constrained = np.zeros(n, dtype=bool)
        self._f_constraint = np.zeros(n)
        self.set_damping(absorber)
        self.time = 0.0
        self.steps = 0
        self._fe = np.zeros(self.operator.dofs.shape)
        self._f_int = np.zeros(n)
        self._t_offsets, self._t_slots = self.kernels.transpose_dofs(self.operator.dofs, n)
        self._matrices_t = np.ascontiguousarray(self.operator.matrices.transpose(0, 2, 1))
        self._kinetic = 0.0
        self._strain = 0.0
        self.dashpot_energy = 0.0
        self.external_work = 0.0
        self._dt_stable = None
        self._dt_bound = None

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

    def roller(self, name: str) -> None:
        """A roller on the axis-aligned boundary ``name``: its nodes keep their normal
        component (a symmetry plane, a smooth rigid wall), slide freely along it."""
        normals = self.mesh.facet_normals(name)
        axis = np.argmax(np.abs(normals), axis=1)
        if not np.allclose(np.abs(normals).max(axis=1), 1.0, atol=1e-9):
            raise ParameterError(f"a roller needs an axis-aligned face; {name!r} is not")
        faces = self.mesh.mesh.facets[:, self.mesh.boundaries[name]]  # (nodes per face, k)
        self.fix_dofs((3 * faces + axis[None, :]).ravel())

    def constrain(self, condition: Condition) -> Condition:
        """Impose ``condition`` (a prescribed velocity or displacement, a tied patch) from
        the next step on; returns it. Conditions act after the fixed dofs, in order."""
        if not isinstance(condition, Condition):
            raise ParameterError(f"constrain() takes a Condition (PrescribedVelocity, "
                                 f"PrescribedDisplacement, TiedPatch), got {condition!r}")
        if condition.dofs.max() >= self.n_dofs:
            raise ParameterError(f"a condition names dof {int(condition.dofs.max())}; the far "
                                 f"field has {self.n_dofs}")
        self.conditions.append(condition)
        self._constrained[condition.dofs] = True
        return condition

    def constraint_forces(self) -> np.ndarray:
        """The forces (3 nn,) [N] the conditions exerted on their dofs in the last step
        (e.g. the load a prescribed footing settlement takes; 0 elsewhere)."""
        view = self._f_constraint.view()
        view.flags.writeable = False
        return view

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

    def set_load(self, name: str, nodes, force) -> None:
        """The constant load ``name``: ``force`` [N] on each of ``nodes``, a (3,) vector for
        all or one (k, 3) row per node (it replaces a load of that name)."""
        nodes = np.asarray(nodes, dtype=np.int64).ravel()
        force = np.asarray(force, dtype=np.float64)
        if force.shape not in ((3,), (len(nodes), 3)) or not np.isfinite(force).all():
            raise ParameterError(f"load {name!r}: force must be finite, of shape (3,) or "
                                 f"({len(nodes)}, 3) [N], got shape {force.shape}")
        if nodes.size and (nodes.min() < 0 or nodes.max() >= self.n_dofs // 3):
            raise ParameterError(f"load {name!r}: nodes must be in [0, {self.n_dofs // 3})")
        f = np.zeros((self.n_dofs // 3, 3))
        np.add.at(f, nodes, np.broadcast_to(force, (len(nodes), 3)))
        self._set_named(name, f.ravel())

    def remove_load(self, name: str) -> None:
        """Remove the constant load ``name``."""
        if name not in self._loads:
            raise ParameterError(f"no load named {name!r}; loads: {sorted(self._loads)}")
        del self._loads[name]
        self._sum_loads()

    def loads(self) -> dict:
        """The constant loads by name, each per dof (3 nn,) [N] (read-only copies)."""
        return {k: v.copy() for k, v in self._loads.items()}

    def set_static_load(self, f: np.ndarray) -> None:
        """Replace the constant load ``"static"`` per dof (3 nn,) [N] (the staged start's
        gravity, initial stress and reactions)."""
        self._set_named("static", f)

    def add_static_load(self, f: np.ndarray) -> None:
        """Add to the constant load ``"static"`` per dof (3 nn,) [N]."""
        self.set_static_load(self._loads.get("static", 0.0) + np.asarray(f, dtype=float))

    def _set_named(self, name, f):
        f = np.asarray(f, dtype=np.float64)
        if f.shape != (self.n_dofs,) or not np.isfinite(f).all():
            raise ParameterError(f"load {name!r} must be finite with shape ({self.n_dofs},) [N]")
        self._loads[name] = f.copy()
        self._sum_loads()

    def _sum_loads(self):
        """The constant load that every step applies: the sum of the named ones."""
        self._f_static = sum(self._loads.values(), np.zeros(self.n_dofs))

    def set_damping(self, absorber: Absorber | None) -> None:
        """Take the dashpots of ``absorber`` (or none) in place of the present ones."""
        self.absorber = absorber
        self.damping = (np.zeros(self.operator.n_dofs) if absorber is None else
                        absorber.coefficients(self.mesh, self.material, self.mass))

    def reactions(self) -> np.ndarray:
        """The reactions the fixed dofs carry now, K u - f_static there (0 elsewhere) [N],
        f_static the sum of the constant loads."""
        return np.where(self._fixed, self.internal_force() - self._f_static, 0.0)

    def stable_time_step(self) -> float:
        """2 / omega_max of the undamped operator [s], by an eigenvalue solve (computed
        once: 0.5 s on the paper's 19,968 hexahedra, tens of seconds on 10^5)."""
        if self._dt_stable is None:
            self._dt_stable = stable_time_step(self.stiffness, self.mass)
        return self._dt_stable

    def stable_time_step_bound(self) -> float:
        """The element-by-element lower bound of :meth:`stable_time_step` [s] (no global
        solve; 20 % below it on uniform hexahedra)."""
        if self._dt_bound is None:
            self._dt_bound = element_bound_time_step(self.operator, self.material.density)
        return self._dt_bound

    def interface(self, boundary: str = "interface") -> InterfaceSurface:
        """The faces of ``boundary`` as triangles facing the grains, where they are now."""
        return self.mesh.interface_surface(boundary, self.node_displacement())

    # ---------------------------------------------------------------- stepping
    def internal_force(self, u: np.ndarray | None = None) -> np.ndarray:
        """K u [N] (of the current displacement by default)."""
        out = np.empty(self.n_dofs)
        self._internal_force(self.u if u is None else u, out)
        return out

    def _internal_force(self, u, out):
        op = self.operator
        # a few hundred elements cost less than waking a second thread
        small = len(op.dofs) < SERIAL_BELOW
        with parallel.at_most(1 if small else None):
            self.kernels.internal_force(u, op.dofs, op.group, self._matrices_t,
                                        self._t_offsets, self._t_slots, self._fe, out)

    def advance(self, dt: float, loads: NodalLoads | None = None) -> float:
        """One central-difference step of ``dt`` [s] under the nodal ``loads`` [N]; returns
        their work dt F . vbar [J]."""
        f_ext = self._f_static.copy()
        loaded = loads is not None and loads.node_ids.size
        if loaded:
            np.add.at(f_ext.reshape(-1, 3), loads.node_ids, loads.forces)
        self._internal_force(self.u, self._f_int)
        v_old = self.v
        half = 0.5 * dt * self.damping
        v = ((self.mass - half) * v_old + dt * (f_ext - self._f_int)) / (self.mass + half)
        v[self._fixed] = 0.0
        if self.conditions:
            self._impose_conditions(v, v_old, f_ext, dt, half)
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
        if self.conditions:
            self.external_work += dt * float(np.sum(self._f_constraint * vbar))
        self.time += dt
        self.steps += 1
        if not loaded:
            return 0.0
        return dt * float(np.sum(loads.forces * vbar.reshape(-1, 3)[loads.node_ids]))

    def _impose_conditions(self, v, v_old, f_ext, dt, half):
        """Set the conditions' velocities and the forces that took (on their dofs only)."""
        inertia = self.mass + half
        for condition in self.conditions:
            condition.impose(v, self.u, inertia, self.time, dt)
        c = self._constrained
        self._f_constraint[...] = 0.0
        self._f_constraint[c] = ((inertia[c] * v[c] - (self.mass[c] - half[c]) * v_old[c]) / dt
                                 - (f_ext[c] - self._f_int[c]))

    def solve_static(self) -> np.ndarray:
        """Static equilibrium K u = f under the constant loads, by a sparse direct solve:
        fixed dofs keep their displacement, prescribed displacements take their value at
        the present time, tied patches move as one. Sets u (v = 0) and restarts the energy
        ledger from that state; returns the displacement (nn, 3) [m].

        A prescribed velocity has no static meaning and is refused, as is a far field that
        its supports do not hold (a rigid-body motion left free)."""
        if any(not c.static for c in self.conditions):
            raise ParameterError("solve_static: a prescribed velocity has no static meaning; "
                                 "prescribe a displacement instead")
        u, known, t = self._static_reduction()
        rhs = t.T @ (self._f_static - self.stiffness @ np.where(known, u, 0.0))
        reduced = (t.T @ self.stiffness @ t).tocsc()
        with np.errstate(all="ignore"):
            try:
                q = spla.splu(reduced).solve(rhs)
            except RuntimeError as exc:  # exactly singular
                raise ParameterError(f"solve_static: the far field is not held ({exc}); fix "
                                     "or roller enough faces") from None
        residual = np.linalg.norm(reduced @ q - rhs)
        if not np.isfinite(q).all() or residual > 1e-8 * max(np.linalg.norm(rhs), 1e-300):
            raise ParameterError("solve_static: the far field is not held (a rigid-body "
                                 "motion is free); fix or roller enough faces")
        self.u = np.where(known, u, t @ q)
        self.v = np.zeros(self.n_dofs)
        self._kinetic = 0.0
        self._strain = 0.5 * float(np.sum(self.internal_force() * self.u))
        self.dashpot_energy = self.external_work = 0.0
        return self.node_displacement()

    def _static_reduction(self):
        """(u, known, T): the displacement with the fixed and prescribed dofs set, the mask
        of those dofs, and the map T (n_dofs x n_unknowns) from the unknowns, one per free
        dof and one per tied group, to the other dofs: u = u_known + T q."""
        u = self.u.copy()
        known = self._fixed.copy()
        for c in self.conditions:
            if isinstance(c, PrescribedDisplacement):
                u[c.dofs] = c.target(self.time)
                known[c.dofs] = True
        index = np.full(self.n_dofs, -1, dtype=np.int64)
        free = np.flatnonzero(~known)
        index[free] = np.arange(len(free))
        n = len(free)
        for c in self.conditions:
            if isinstance(c, TiedPatch):
                for group in c.groups:
                    index[group[~known[group]]] = n
                    n += 1
        kept = np.flatnonzero(index >= 0)
        col = np.unique(index[kept], return_inverse=True)[1].ravel()  # no gaps
        t = sp.csr_matrix((np.ones(len(kept)), (kept, col)),
                          shape=(self.n_dofs, int(col.max(initial=-1)) + 1))
        return u, known, t

    def run(self, dt: float, steps: int, loads=None) -> None:
        """``steps`` steps of ``dt`` [s]; ``loads(fe)`` may return the loads of each step.

        A step above the stable one raises :class:`TimeStepError`.
        """
        check_positive("dt", dt, "s")
        if dt > self.stable_time_step_bound() and dt > self.stable_time_step():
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
    two overlays of five tetrahedra with mixed discretisation (docs/notes/far_field.md, 6),
    on the same hexahedral mesh, integrator, dashpots and ledger as :class:`ElasticFE`.
    Parameters as :class:`ElasticFE`."""

    default_discretisation = FlacZones
