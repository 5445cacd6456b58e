"""Damping of the far field: the Lysmer-Kuhlemeyer viscous boundary (Lysmer & Kuhlemeyer
1969, J. Eng. Mech. Div. ASCE 95, 859-877), and the mass-proportional damping with which a
scene lets the far field settle before the impact.

The boundary applies the traction t = -rho c_p (v.n) n - rho c_s (v - (v.n) n) on the
absorbing faces (n the outward normal): a plane wave at normal incidence leaves without
reflection. Lumped per node: C_a = sum_f (A_f / n_f) [rho c_p n n^T + rho c_s (I - n n^T)],
diagonal on the axis-aligned faces of our meshes (corner and edge nodes sum their faces).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError, check_positive
from ..materials import ElasticMaterial
from ..roles import Absorber


@dataclass
class LysmerKuhlemeyer(Absorber):
    """Normal rho c_p and tangential rho c_s dashpots on the named absorbing faces.

    Parameters
    ----------
    faces : tuple of str
        Boundary names of the far-field mesh (default: every absorbing face).
    normal_factor, shear_factor : float
        The a and b of Lysmer-Kuhlemeyer (1 for the standard boundary) [-].
    """

    faces: tuple = ("absorbing",)
    normal_factor: float = 1.0
    shear_factor: float = 1.0

    def coefficients(self, mesh, material: ElasticMaterial, mass: np.ndarray) -> np.ndarray:
        """Dashpot coefficient per dof (3 nn,) [N s/m] (``mass`` is not used)."""
        c = np.zeros((mesh.n_nodes, 3))
        zp = self.normal_factor * material.density * material.p_wave_speed
        zs = self.shear_factor * material.density * material.s_wave_speed
        for name in self.faces:
            facets = mesh.boundaries[name]
            normals = mesh.facet_normals(name)
            if not np.allclose(np.abs(normals).max(axis=1), 1.0, atol=1e-9):
                raise ParameterError(f"absorbing face {name!r} is not axis-aligned; the lumped "
                                     "dashpots here are diagonal")
            nodes = mesh.mesh.facets[:, facets]  # (nf_nodes, k)
            share = mesh.facet_areas(name) / nodes.shape[0]
            block = zs + (zp - zs) * normals**2  # diagonal of zp nn^T + zs (I - nn^T)
            for corner in nodes:
                np.add.at(c, corner, share[:, None] * block)
        return c.ravel()


@dataclass
class MassProportionalDamping(Absorber):
    """c = omega m at every dof: a damping of ratio omega / (2 omega_k) for a mode of
    circular frequency omega_k, used to let a far field settle (then replaced).

    Parameters
    ----------
    omega : float
        [1/s].
    """

    omega: float

    def __post_init__(self):
        check_positive("omega", self.omega, "1/s")

    def coefficients(self, mesh, material: ElasticMaterial, mass: np.ndarray) -> np.ndarray:
        return self.omega * np.asarray(mass, dtype=float)


class CombinedDamping(Absorber):
    """The sum of several dampings, e.g. the dashpots with a light mass-proportional
    damping: ``CombinedDamping(LysmerKuhlemeyer(), MassProportionalDamping(5.0))``."""

    def __init__(self, *parts: Absorber):
        if not parts or not all(isinstance(p, Absorber) for p in parts):
            raise ParameterError(f"CombinedDamping takes Absorbers, got {parts!r}")
        self.parts = parts

    def coefficients(self, mesh, material: ElasticMaterial, mass: np.ndarray) -> np.ndarray:
        return sum(p.coefficients(mesh, material, mass) for p in self.parts)
