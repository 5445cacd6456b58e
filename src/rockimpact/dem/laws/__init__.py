"""Contact laws: each one class, with its pair force and elastic energy as Numba functions
and their NumPy twins (the :class:`~rockimpact.roles.ContactLaw` contract)."""

from .hertz import HertzMindlin
from .linear import LinearCoulomb, damping_ratio, restitution_from_damping

__all__ = ["HertzMindlin", "LinearCoulomb", "damping_ratio", "restitution_from_damping"]
