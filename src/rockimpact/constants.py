"""Physical constants and the source paper's values, in SI units, each stated once.

The tables of the source paper ("Inclined Block Impacts on Granular Strata: Coupled DEM-FDM
Numerical Investigation and Rheological Modelling"): Table 2 (the far field of the
reference test), Table 3 (the DEM stratum); the block and the fall of the Listolade
reference test (Sect. 3.1.2). Components
take these as their defaults; scenes and the command line override them.
"""

from __future__ import annotations

#: Acceleration of gravity g [m/s2] (the paper's V0 = sqrt(2 g H) = 9.8 m/s at H = 4.9 m).
GRAVITY = 9.81

# ---- Table 3: the DEM stratum -------------------------------------------------------------
D50 = 0.09  #: median grain diameter D50 [m]
CU = 1.5  #: coefficient of uniformity D60/D10 [-]
GRAIN_DENSITY = 2690.0  #: solid density rho_s [kg/m3]
KT_RATIO = 0.25  #: tangential over normal contact stiffness k_s/K_n [-]
KN_OVER_D50 = 90e6  #: normal contact stiffness over D50, K_n/D50 [Pa]
FRICTION = 0.35  #: interparticle friction mu [-]

# ---- Table 2: the far field of the reference test -----------------------------------------
FARFIELD_DENSITY = 1720.0  #: rho [kg/m3]
K0 = 0.9  #: at-rest earth pressure coefficient sigma_h/sigma_v [-]
FARFIELD_YOUNG = 100e6  #: E [Pa]
FARFIELD_POISSON = 0.25  #: nu [-]

# ---- Sect. 3.1: geometry and the Listolade reference test ----------------------------------
DEM_WIDTH = 4.0  #: DEM box b [m] (a cube)
FARFIELD_THICKNESS = 6.0  #: far field beyond the DEM box L [m]
ELEMENT_SIZE = 0.5  #: far-field element edge l [m]
BLOCK_RADIUS = 0.45  #: R [m]
BLOCK_MASS = 850.0  #: m [kg]
FALL_HEIGHT = 4.9  #: H [m]

# ---- ours, not the paper's -----------------------------------------------------------------
STRATUM_SEED = 1  #: the pluviation's default random seed, in every command and scene [-]
