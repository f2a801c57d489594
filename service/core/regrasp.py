"""The regrasp at the goal as a real action (with the transfer cost on, `service.core.transfer`): a grasp with no
configuration at any goal costs the best grasp's expected goal cost plus the regrasp penalty (the motion of the
regrasp is not costed), instead of the penalty alone."""

from __future__ import annotations

import torch

from service.core.metrics import GoalCosts


def regrasp_at_best(costs: GoalCosts, penalty: float) -> GoalCosts:
    """Goal costs where a grasp without goal configurations costs the best grasp's expected goal cost plus the
    penalty (its mean cost likewise), instead of the penalty alone."""
    has = costs.count > 0
    best_expected = torch.where(has, costs.expected, torch.inf).min()
    best_average = torch.where(has, costs.average, torch.inf).min()
    return GoalCosts(
        count=costs.count,
        expected=torch.where(has, costs.expected, best_expected + penalty),
        average=torch.where(has, costs.average, best_average + penalty),
    )
