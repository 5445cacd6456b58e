"""rockimpact: rock blocks hitting granular strata.

Two models of one impact: a coupled DEM-FE simulation (grains in the near field, an
elastic far field around them) and the BIMPAM macroelement. See the docs (architecture: docs/architecture.rst).
"""

from .parallel import configure as _configure_threads

_configure_threads()

from .dem.block import launch_velocity, sphere_block  # noqa: E402
from .dem.laws import HertzMindlin, LinearCoulomb  # noqa: E402
from .dem.walls import FacetWall, Plane, box_planes  # noqa: E402
from .errors import (EnergyGrowthError, NonFiniteError, ParameterError, TimeStepError,  # noqa: E402
                     UnstableRunError)
from .materials import ElasticMaterial, GrainMaterial  # noqa: E402
from .simulation import EnergyBudget, Simulation, Snapshot  # noqa: E402
from .state import FIXED, NO_ROTATION, BlockState, ContactState, ParticleState  # noqa: E402
from .triggers import At, Every, When  # noqa: E402
from .io import equilibria as _equilibria  # noqa: E402,F401 (its digest of the sources as imported)

__version__ = "0.1.0"

__all__ = [
    "At", "BlockState", "ContactState", "ElasticMaterial", "EnergyBudget", "EnergyGrowthError",
    "Every", "FIXED", "FacetWall", "GrainMaterial", "HertzMindlin", "LinearCoulomb",
    "NO_ROTATION", "NonFiniteError", "ParameterError", "ParticleState", "Plane", "Simulation",
    "Snapshot", "TimeStepError", "UnstableRunError", "When", "box_planes", "launch_velocity",
    "sphere_block", "__version__",
]
