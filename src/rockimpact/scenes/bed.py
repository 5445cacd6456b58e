"""The standard settled bed (docs/performance.rst, "The benchmark bed"), shipped with the package.

25,200 grains of D50 = 0.090 m, Cu = 1.5, rho_s = 2690 kg/m3 settled in an open box of
2.654306 m x 2.654306 m (floor z = 0); ``bed100k`` is the same bed tiled 2 x 2 in plan
(benchmarks/data only).
"""

from __future__ import annotations

import gzip
from importlib import resources
from pathlib import Path

import numpy as np

from .. import constants
from ..dem.laws import LinearCoulomb
from ..dem.walls import Plane, box_planes
from ..state import ParticleState

BED_DENSITY = constants.GRAIN_DENSITY  #: grain solid density of the bed [kg/m3]

#: The benchmark's law: constant kn = 90 MPa x D50 (8.1e6 N/m, as the bench states it),
#: ks = 0.25 kn, mu = 0.35, no damping.
BENCHMARK_LAW = LinearCoulomb(kn=8.1e6, kt_ratio=constants.KT_RATIO, friction=constants.FRICTION)


def _bed_file(name: str) -> tuple[Path, Path]:
    data = resources.files("rockimpact") / "data"
    here = Path(str(data))
    if (here / f"bed{name}.txt.gz").exists():
        return here / f"bed{name}.txt.gz", here / f"bed{name}.box"
    bench = Path(__file__).resolve().parents[3] / "benchmarks" / "data"
    if (bench / f"bed{name}.txt.gz").exists():
        return bench / f"bed{name}.txt.gz", bench / f"bed{name}.box"
    raise FileNotFoundError(f"bed{name} is not shipped here (looked in {here} and {bench})")


def load_bed(name: str = "25k", rotation: bool = True) -> tuple[ParticleState, list[Plane]]:
    """The settled bed ``name`` ("25k" or "100k") at rest and its five box planes."""
    grains, box = _bed_file(name)
    with gzip.open(grains, "rt") as fh:
        xyzr = np.loadtxt(fh)
    length, _ = (float(v) for v in box.read_text().split())
    particles = ParticleState.spheres(xyzr[:, :3], xyzr[:, 3], BED_DENSITY, rotation=rotation)
    return particles, box_planes((0.0, 0.0, 0.0), (length, length, 10.0))
