"""The elastic far field around the DEM box (or on its own, in a plain box): its mesh, the
FE and FD discretisations, the integrator, boundary conditions, absorbing boundaries, the
geostatic start, and the registry of backends."""

from .absorbing import CombinedDamping, LysmerKuhlemeyer, MassProportionalDamping
from .backends import (
    FarFieldBackend, far_field_backend, far_field_backends, far_field_names, register_far_field,
    unregister_far_field,
)
from .geostatic import (
    GeostaticState, SetDamping, StartGeostatic, SwitchToAbsorbing, start_geostatic,
    switch_to_absorbing,
)
from .conditions import Condition, PrescribedDisplacement, PrescribedVelocity, TiedPatch
from .mesh import (
    ABSORBING_FACES, FarFieldMesh, build_box_mesh, build_column_mesh, build_far_field_mesh,
)
from .operators import Discretisation, Elements, FlacZones, element_operator
from .rigid import RigidFarField
from .solver import ElasticFD, ElasticFE

__all__ = ["ABSORBING_FACES", "CombinedDamping", "Condition", "Discretisation", "ElasticFD",
           "ElasticFE", "Elements", "FarFieldBackend", "FarFieldMesh", "FlacZones",
           "GeostaticState", "LysmerKuhlemeyer", "MassProportionalDamping",
           "PrescribedDisplacement", "PrescribedVelocity", "RigidFarField", "SetDamping",
           "StartGeostatic", "SwitchToAbsorbing", "TiedPatch", "build_box_mesh",
           "build_column_mesh", "build_far_field_mesh",
           "element_operator", "far_field_backend", "far_field_backends", "far_field_names",
           "register_far_field", "start_geostatic", "switch_to_absorbing",
           "unregister_far_field"]
