"""What the report's claims and figures read: the study tables, the layouts and their structure."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import pandas as pd

from ...forces.closure import ClosureStatus
from ...model.grasp import Grasp

FC = ClosureStatus.FORCE_CLOSURE.value


@dataclass(frozen=True, eq=False)
class ReportContext:
    """``tables`` {key: DataFrame} from :func:`synergrasp.paper.studies.run_studies`, ``grasps``
    {layout: Grasp}, ``structure`` {layout: ranks dict as ``analyze --json``}; ``layout`` the
    layout a figure is about (see :meth:`with_layout`)."""

    tables: dict[str, pd.DataFrame]
    grasps: dict[str, Grasp]
    structure: dict[str, dict]
    quick: bool = False
    layout: str = ""
    extra: dict = field(default_factory=dict)

    def with_layout(self, layout: str) -> ReportContext:
        return replace(self, layout=layout)

    @property
    def k(self) -> int:
        return len(self.grasps[self.layout].resolved_contacts)

    # ---- helpers over the tables ----------------------------------------------------------
    def curve(self, layout, cost, variant="nominal", order="forward", table="order") -> pd.Series:
        """Optimal cost against s (NaN where the grasp is not force-closure)."""
        t = self.tables[f"{layout}_{table}"]
        d = t[(t["cost"] == cost) & (t["variant"] == variant)]
        if "order" in d:
            d = d[d["order"] == order]
        return d.set_index("s")["value"].sort_index()

    def closure(self, layout, variant="nominal", table="order") -> pd.Series:
        """Closure status against s (forward order)."""
        t = self.tables[f"{layout}_{table}"]
        d = t[(t["cost"] == "f2") & (t["variant"] == variant)]
        if "order" in d:
            d = d[d["order"] == "forward"]
        return d.set_index("s")["closure"].sort_index()

    def first_fc(self, layout, variant="nominal", table="order") -> int | None:
        c = self.closure(layout, variant, table)
        hit = c[c == FC]
        return None if hit.empty else int(hit.index[0])

    def e_reach(self, layout, variant="nominal") -> int | None:
        """Least s (forward order) at which e_s = e."""
        t = self.tables[f"{layout}_order"]
        d = t[(t["variant"] == variant) & (t["order"] == "forward") & (t["cost"] == "f2")]
        d = d.set_index("s")["e_s"].sort_index()
        hit = d[d >= self.structure[layout]["e"]]
        return None if hit.empty else int(hit.index[0])

    def single_fc(self, layout) -> list[int]:
        d = self.tables[f"{layout}_single"]
        d = d[d["cost"] == "f2"]
        return sorted(int(i) for i in d.loc[d["closure"] == FC, "synergy"])

    def candidates(self, layout) -> pd.DataFrame:
        """The layout's candidate table (:func:`synergrasp.paper.studies.layout_candidate_table`),
        computed here if the run did not include it."""
        key = f"{layout}_candidates"
        if key not in self.tables:
            from ..studies import layout_candidate_table

            self.tables[key] = layout_candidate_table(layout)
        return self.tables[key]

    def calibrated(self, layout) -> bool:
        """Was S1-alone force closure used to select this layout's reconstruction (the
        selection criterion was met, see :func:`synergrasp.paper.layouts.select_layout`)?"""
        return bool(self.candidates(layout)["criterion_met"].iloc[0])

    def barrier(self, layout, group="nominal") -> pd.DataFrame:
        t = self.tables[f"{layout}_barrier"]
        return t[t["group"] == group]


def rel_close(a: float, b: float, rtol: float) -> bool:
    return not (math.isnan(a) or math.isnan(b)) and abs(a - b) <= rtol * abs(b)
