"""Recorders and measures: block kinematics, energy ledgers, measurement spheres, the
velocity field of a section, P-wave speed."""

from .field import SectionGrid, section_velocity
from .recorders import (
    BLOCK_COLUMNS, ENERGY_COLUMNS, BlockRecorder, CoupledEnergyRecorder, EnergyRecorder,
    ProbeRecorder, Table, VelocityFieldRecorder,
)
from .sphere import SphereMeasurement, lens_volume, measure_sphere, measure_spheres
from .waves import WaveSpeed, calibrate_stiffness, p_wave_speed

__all__ = ["BLOCK_COLUMNS", "ENERGY_COLUMNS", "BlockRecorder", "CoupledEnergyRecorder",
           "EnergyRecorder", "ProbeRecorder", "SectionGrid", "SphereMeasurement", "Table",
           "VelocityFieldRecorder", "WaveSpeed", "calibrate_stiffness", "lens_volume",
           "measure_sphere", "measure_spheres", "p_wave_speed", "section_velocity"]
