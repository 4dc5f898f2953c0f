"""The paper's Section 5 studies on the reconstructed layouts, as tidy pandas tables.

No plotting here (see :mod:`synergrasp.paper.report`). :mod:`.engine` evaluates one synergy
selection; :mod:`.catalogue` holds the studies; :mod:`.run` runs all of them.
"""

from ..engine import COSTS, CaseModel, synergy_label
from .catalogue import (
    BARRIER_NOMINAL,
    CENTRE_OFFSET,
    EPS_NOMINAL,
    STIFFNESS_VARIANTS,
    barrier_settings,
    barrier_sweep,
    centre_offsets,
    centre_sweep,
    contact_force_picture,
    engagement,
    order_sweep,
    single_synergy_study,
    subset_study,
    subset_summary,
    subsets,
)
from .reconstruction import (
    ENUMERATION_TOP,
    contact_enumeration_table,
    enumeration_check_table,
    layout_candidate_table,
    reconstruction_sensitivity,
    reconstruction_variants,
)
from .run import WeightedProgress, plan, run_studies, total_weight

__all__ = [
    "BARRIER_NOMINAL",
    "CENTRE_OFFSET",
    "COSTS",
    "ENUMERATION_TOP",
    "EPS_NOMINAL",
    "STIFFNESS_VARIANTS",
    "CaseModel",
    "WeightedProgress",
    "barrier_settings",
    "barrier_sweep",
    "centre_offsets",
    "centre_sweep",
    "contact_enumeration_table",
    "contact_force_picture",
    "engagement",
    "enumeration_check_table",
    "layout_candidate_table",
    "order_sweep",
    "plan",
    "reconstruction_sensitivity",
    "reconstruction_variants",
    "run_studies",
    "single_synergy_study",
    "subset_study",
    "subset_summary",
    "subsets",
    "synergy_label",
    "total_weight",
]
