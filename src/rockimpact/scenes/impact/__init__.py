"""The coupled DEM-far-field impact of the source paper: the scene (``scene``), its five
stages (``stages``), the run and its report (``runner``), the figures (``plots``)."""

from .runner import (
    COORDINATION_Z_OVER_R, PROBES_X_OVER_R, PROBES_Z_OVER_R, ImpactRun, ImpactStart,
    bimpam_beside, field_grid, probe_centres, probe_radius, resume, run, start_impact, write_run,
)
from .scene import SCALES, UNITS, ImpactScene, scene_dict
from .stages import (
    SETTLING_RESTITUTION, Prepared, Stratum, far_field, far_field_material, impact_operations,
    pluviated_stratum, prepare, settle, settling_operations, stratum_from_file,
    stratum_impedance,
)

__all__ = ["COORDINATION_Z_OVER_R", "ImpactRun", "ImpactScene", "ImpactStart",
           "PROBES_X_OVER_R", "PROBES_Z_OVER_R", "Prepared", "SCALES", "SETTLING_RESTITUTION",
           "Stratum", "UNITS", "bimpam_beside", "far_field", "far_field_material", "field_grid",
           "impact_operations", "pluviated_stratum", "prepare", "probe_centres",
           "probe_radius", "resume", "run", "scene_dict", "settle", "settling_operations",
           "start_impact", "stratum_from_file", "stratum_impedance", "write_run"]
