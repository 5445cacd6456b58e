"""Crushable grains (the source paper's Appendix B; Ciantia et al. 2015, as reconstructed in
``../shared/reference/crushing.md``): a contact-stress criterion with a size effect and a
seeded scatter (:mod:`.strength`), split tables of inscribed fragments (:mod:`.splits`),
and the operation that breaks grains inside the step (:mod:`.breakage`)."""

from .breakage import Breakage, BreakageLog, CapacityError
from .splits import (
    SPLITS, check_split_table, fragments, random_rotation, retained_fraction, split_table,
)
from .strength import GrainStrength, limit_force, overlap_threshold

__all__ = ["Breakage", "BreakageLog", "CapacityError", "GrainStrength", "SPLITS",
           "check_split_table", "fragments", "limit_force", "overlap_threshold",
           "random_rotation", "retained_fraction", "split_table"]
