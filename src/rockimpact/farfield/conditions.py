"""Boundary conditions of the far field beyond fixed dofs: prescribed motion and tied patches.

Each condition sets the velocity of its dofs after the free update of a step, as a fixed
dof is set to rest (:meth:`~rockimpact.farfield.solver.ElasticFE.advance`)::

    prescribed velocity       v_n+1/2 = v(t_n + dt/2)
    prescribed displacement   v_n+1/2 = (u(t_n + dt) - u_n) / dt
    tied patch                v_n+1/2 = sum (m + dt c / 2) v / sum (m + dt c / 2)   per component

A tied patch moves as one rigid body in translation: the mean weighted by the effective
masses of the semi-implicit step is its momentum balance (a footing, a plate), and the
forces that tie its nodes sum to zero. The force a condition exerts on its dofs follows
from the step itself (the far field's :meth:`constraint_forces`), and its work is booked
with the loads' in the energy ledger.

A roller on an axis-aligned face is a fixed normal component
(:meth:`~rockimpact.farfield.solver.ElasticFE.roller`); a symmetry plane is a roller.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from ..errors import ParameterError


def _dofs(dofs) -> np.ndarray:
    dofs = np.unique(np.asarray(dofs, dtype=np.int64).ravel())
    if dofs.size == 0:
        raise ParameterError("a boundary condition needs at least one dof")
    return dofs


def _value(value, t: float, n: int, name: str, unit: str) -> np.ndarray:
    """``value`` (a number, an array of one per dof, or a function of time [s] giving
    either) at time ``t``, as n values."""
    out = np.broadcast_to(np.asarray(value(t) if callable(value) else value, dtype=float),
                          (n,))
    if not np.isfinite(out).all():
        raise ParameterError(f"the prescribed {name} at t = {t:.6g} s is not finite [{unit}]")
    return out


class Condition(ABC):
    """A constraint on some dofs of the far field, imposed on the velocity of each step.

    Attributes
    ----------
    dofs : (k,) int array
        The dofs it constrains (dof = 3 node + component).
    """

    dofs: np.ndarray
    static: bool = True  # whether a static solve can hold it

    @abstractmethod
    def impose(self, v: np.ndarray, u: np.ndarray, inertia: np.ndarray, t: float,
               dt: float) -> None:
        """Set ``v`` [m/s] on :attr:`dofs` for the step from ``t`` [s] to ``t + dt``; ``u``
        [m] is the displacement at ``t`` and ``inertia`` the effective mass m + dt c/2 [kg]
        of every dof."""


class PrescribedVelocity(Condition):
    """The velocity of ``dofs`` prescribed: ``velocity`` [m/s], a number, one per dof, or a
    function of time t [s] returning either (evaluated at the half step)."""

    static = False

    def __init__(self, dofs, velocity):
        self.dofs, self.velocity = _dofs(dofs), velocity
        _value(velocity, 0.0, len(self.dofs), "velocity", "m/s")

    def impose(self, v, u, inertia, t, dt):
        v[self.dofs] = _value(self.velocity, t + 0.5 * dt, len(self.dofs), "velocity", "m/s")


class PrescribedDisplacement(Condition):
    """The displacement of ``dofs`` prescribed: ``displacement`` [m], a number, one per dof,
    or a function of time t [s] returning either (reached at the end of each step)."""

    def __init__(self, dofs, displacement):
        self.dofs, self.displacement = _dofs(dofs), displacement
        _value(displacement, 0.0, len(self.dofs), "displacement", "m")

    def target(self, t: float) -> np.ndarray:
        """The prescribed displacement of :attr:`dofs` at ``t`` [s] [m]."""
        return _value(self.displacement, t, len(self.dofs), "displacement", "m")

    def impose(self, v, u, inertia, t, dt):
        v[self.dofs] = (self.target(t + dt) - u[self.dofs]) / dt


class TiedPatch(Condition):
    """``nodes`` tied into one rigid body that translates along ``components`` (0 = x,
    1 = y, 2 = z): a rigid footing or plate, loaded through the nodal loads of its nodes."""

    def __init__(self, nodes, components=(0, 1, 2)):
        nodes = np.unique(np.asarray(nodes, dtype=np.int64).ravel())
        components = tuple(int(c) for c in components)
        if nodes.size < 2:
            raise ParameterError(f"a tied patch needs at least two nodes, got {nodes.size}")
        if not components or any(c not in (0, 1, 2) for c in components):
            raise ParameterError(f"components must be among 0, 1, 2 (x, y, z), got {components}")
        self.nodes, self.components = nodes, components
        self.groups = [3 * nodes + c for c in components]  # the dofs moving together
        self.dofs = np.sort(np.concatenate(self.groups))

    def impose(self, v, u, inertia, t, dt):
        for dofs in self.groups:
            w = inertia[dofs]
            v[dofs] = float(np.sum(w * v[dofs]) / np.sum(w))
