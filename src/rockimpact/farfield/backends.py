"""The registry of far-field backends: the one list that the command line, the scene checks
and the docs read.

A backend is a name, a line that says what it is, and a function that builds it on the
far-field mesh from the far field's material::

    build(mesh: FarFieldMesh, material: ElasticMaterial, backend: str = "numba") -> FarField

``geostatic`` says whether it takes the paper's staged start (the K0 initial stress with
the outer faces fixed and a settling damping, then Lysmer-Kuhlemeyer dashpots), which
needs an :class:`~rockimpact.farfield.solver.ElasticFE` (or a subclass: the staging goes
through its methods); a backend without it is used as built. A user's backend is one class and one call of :func:`register_far_field`
(docs/extending.rst).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from ..errors import ParameterError


@dataclass(frozen=True)
class FarFieldBackend:
    """One far-field backend.

    Attributes
    ----------
    name : str
        What scene files and ``--farfield`` call it.
    summary : str
        One line for the command line's help and the docs.
    build : callable
        ``build(mesh, material, backend="numba") -> FarField``.
    geostatic : bool
        Whether it takes the staged K0 start and the absorbing switch.
    """

    name: str
    summary: str
    build: Callable
    geostatic: bool = True


_BACKENDS: dict[str, FarFieldBackend] = {}


def register_far_field(backend: FarFieldBackend, replace: bool = False) -> FarFieldBackend:
    """Add ``backend`` to the registry (``replace`` an existing name only if asked)."""
    if not backend.name or not backend.name.isidentifier():
        raise ParameterError(f"a far-field backend's name must be a plain word, got "
                             f"{backend.name!r}")
    if backend.name in _BACKENDS and not replace:
        raise ParameterError(f"a far-field backend {backend.name!r} is registered already "
                             "(register_far_field(..., replace=True) to replace it)")
    _BACKENDS[backend.name] = backend
    return backend


def far_field_backend(name: str) -> FarFieldBackend:
    """The backend registered as ``name``, or a ParameterError that lists them."""
    if name not in _BACKENDS:
        raise ParameterError(f"farfield must be one of {far_field_names()}, got {name!r}")
    return _BACKENDS[name]


def far_field_names() -> list[str]:
    """The registered backends' names, in registration order."""
    return list(_BACKENDS)


def far_field_backends() -> list[FarFieldBackend]:
    return list(_BACKENDS.values())


def unregister_far_field(name: str) -> FarFieldBackend:
    """Remove the backend ``name`` from the registry (and return it)."""
    return _BACKENDS.pop(far_field_backend(name).name)


def _fe(mesh, material, backend="numba", **options):
    from .solver import ElasticFE

    return ElasticFE(mesh, material, backend=backend, **options)


def _fd(mesh, material, backend="numba", **options):
    from .solver import ElasticFD

    return ElasticFD(mesh, material, backend=backend, **options)


def _rigid(mesh, material=None, backend="numba"):
    from .rigid import RigidFarField

    return RigidFarField(mesh)


register_far_field(FarFieldBackend(
    "fe", "linear elastic finite elements (scikit-fem mesh, trilinear hexahedra), lumped "
    "mass, explicit central differences", _fe))
register_far_field(FarFieldBackend(
    "fd", "the paper's FLAC-style finite-difference zones (two overlays of five tetrahedra, "
    "mixed discretisation) on the same mesh and integrator", _fd))
register_far_field(FarFieldBackend(
    "rigid", "fixed walls on the far field's interface: nothing radiated, to show what the "
    "far field changes", _rigid, geostatic=False))
