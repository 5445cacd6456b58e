"""Recorders and measures: block kinematics, energy ledgers, measurement spheres, P-wave
speed."""

from .recorders import (
    BLOCK_COLUMNS, ENERGY_COLUMNS, BlockRecorder, CoupledEnergyRecorder, EnergyRecorder,
    ProbeRecorder, Table,
)
from .sphere import SphereMeasurement, lens_volume, measure_sphere, measure_spheres
from .waves import WaveSpeed, calibrate_stiffness, p_wave_speed

__all__ = ["BLOCK_COLUMNS", "ENERGY_COLUMNS", "BlockRecorder", "CoupledEnergyRecorder",
           "EnergyRecorder", "ProbeRecorder", "SphereMeasurement", "Table", "WaveSpeed",
           "calibrate_stiffness", "lens_volume", "measure_sphere", "measure_spheres", "p_wave_speed"]
