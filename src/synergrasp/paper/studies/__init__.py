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
    contact_enumeration_table,
    contact_force_picture,
    engagement,
    layout_candidate_table,
    order_sweep,
    reconstruction_sensitivity,
    single_synergy_study,
    subset_study,
    subset_summary,
    subsets,
)
from .run import plan, run_studies

__all__ = [
    "BARRIER_NOMINAL", "CENTRE_OFFSET", "COSTS", "EPS_NOMINAL", "STIFFNESS_VARIANTS",
    "CaseModel", "barrier_settings", "barrier_sweep", "centre_offsets", "centre_sweep", "contact_enumeration_table", "contact_force_picture",
    "engagement", "layout_candidate_table", "order_sweep", "plan", "reconstruction_sensitivity", "run_studies", "single_synergy_study", "subset_study",
    "subset_summary", "subsets", "synergy_label",
]  # fmt: skip
