"""Pre-shapes inside the hand's joint limits.

A hand from a model file has joint limits (``hand.coordinate_limits`` (n, 2), rad); a DH hand
has none (infinite bounds). The planner's pre-shape ``x0 = x_base + S[:, :k] sigma`` (n,) rad
can leave them (the Shadow hand's open posture sits at its flexion joints' lower limits, so
every extending activation does), and a grasp closed from there would hold a joint beyond
its range: :class:`LimitedPlanProblem` clips it, coordinate by coordinate, into the limits,
as a position-controlled joint stops at its limit::

    x0 = clip(x_base + S[:, :k] sigma, lower, upper)                          (n,)

A hand without limits is unchanged (the clip is the identity).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .evaluate import PlanProblem


@dataclass(frozen=True, eq=False)
class LimitedPlanProblem(PlanProblem):
    """A :class:`~.evaluate.PlanProblem` whose pre-shapes are clipped into the joint limits."""

    def pre_shape(self, sigma) -> np.ndarray:
        """``clip(x_base + S[:, :k] sigma, lower, upper)`` (n,) (rad), the module's formula."""
        L = np.asarray(self.template.hand.coordinate_limits, float)
        return np.clip(super().pre_shape(sigma), L[:, 0], L[:, 1])
