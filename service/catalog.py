"""The built-in objects as the service lists them."""

from __future__ import annotations

from service.objects import builtin_names, builtin_object
from service.schema import ObjectSummary


def object_summaries() -> list[ObjectSummary]:
    """Name, description and goal names of every built-in object, sorted by name."""
    summaries = []
    for name in builtin_names():
        spec = builtin_object(name).spec
        goals = [goal.name for goal in [*spec.goals, *spec.user_study_goals]]
        summaries.append(ObjectSummary(name=name, description=spec.description, goals=goals))
    return summaries
