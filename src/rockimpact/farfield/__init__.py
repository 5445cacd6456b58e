"""The elastic far field around the DEM box: its mesh, the FE and FD discretisations, the
integrator, absorbing boundaries, the geostatic start, and the registry of backends."""

from .absorbing import LysmerKuhlemeyer, MassProportionalDamping
from .backends import (
    FarFieldBackend, far_field_backend, far_field_backends, far_field_names, register_far_field,
    unregister_far_field,
)
from .geostatic import (
    GeostaticState, SetDamping, StartGeostatic, SwitchToAbsorbing, start_geostatic,
    switch_to_absorbing,
)
from .mesh import ABSORBING_FACES, FarFieldMesh, build_column_mesh, build_far_field_mesh
from .operators import Discretisation, Elements, FlacZones, element_operator
from .rigid import RigidFarField
from .solver import ElasticFD, ElasticFE

__all__ = ["ABSORBING_FACES", "Discretisation", "ElasticFD", "ElasticFE", "Elements",
           "FarFieldBackend", "FarFieldMesh", "FlacZones", "GeostaticState", "LysmerKuhlemeyer",
           "MassProportionalDamping", "RigidFarField", "SetDamping", "StartGeostatic",
           "SwitchToAbsorbing", "build_column_mesh", "build_far_field_mesh",
           "element_operator", "far_field_backend", "far_field_backends", "far_field_names",
           "register_far_field", "start_geostatic", "switch_to_absorbing",
           "unregister_far_field"]
