"""Macroelements: BIMPAM, the upscaled visco-plastic model of a block impact (docs/bimpam.rst)."""

from .bimpam import BIMPAM, COLUMNS, ImpactResult
from .calibrate import CalibrationResult, calibrate
from .impact_law import ImpactOutcome, impact_law
from .parameters import CHOICES, BIMPAMOptions, BIMPAMParameters, Launch, MacroBlock

__all__ = ["BIMPAM", "BIMPAMOptions", "BIMPAMParameters", "CHOICES", "COLUMNS",
           "CalibrationResult", "ImpactOutcome", "ImpactResult", "Launch", "MacroBlock",
           "calibrate", "impact_law"]
