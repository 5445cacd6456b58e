"""Grain flags: the bits of ``ParticleState.flags``, shared by the state and the engines."""

FIXED = 1  #: prescribed motion: the grain keeps its velocity; the power it delivers is booked
NO_ROTATION = 2  #: rotation inhibited (the source paper's choice)
