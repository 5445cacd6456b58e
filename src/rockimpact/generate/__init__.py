"""Granular strata: grain-size distributions, pluviation, density control (the wave speed
and its calibration are in :mod:`rockimpact.measure.waves`)."""

from .density import DensityBounds, DensitySearch, density_bounds, find_friction, relative_density
from .pluviation import Pluviation, PluviationReport, SettlingError
from .psd import PSD, realised

__all__ = ["DensityBounds", "DensitySearch", "PSD", "Pluviation", "PluviationReport",
           "SettlingError", "density_bounds", "find_friction", "realised", "relative_density"]
