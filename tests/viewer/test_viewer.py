"""The viewer's controls, set on the server's GUI handles (which run the same callbacks as the browser's input):
the metrics side by side, the person's grasps, another object and goal."""

from collections.abc import Iterator
from typing import get_args

import pytest

from service.viewer.app import NO_GOAL, Viewer
from service.viewer.sources import LocalSource
from service.wire import Metric, PlanRequest
from tests.live import TINY_PLAN
from tests.viewer.test_sources import free_port

REQUEST = PlanRequest.model_validate({**TINY_PLAN, "goals": ["shelf_right_upright"], "top_k": 2})


@pytest.fixture(scope="module")
def viewer() -> Iterator[Viewer]:
    shown = Viewer(LocalSource(), REQUEST, port=free_port())
    yield shown
    shown.server.stop()


def test_comparing_the_metrics_shows_the_best_plan_of_each_side_by_side(viewer):
    viewer.compare.value = True
    assert not viewer.drawing.visible
    offsets = []
    for metric, drawing in viewer.comparison.items():
        best = viewer.plan(viewer.request(metric)).plans[0]
        assert drawing.visible and drawing.robot_q == best.robot_q, metric
        offsets.append(drawing.frame.position[1])
    assert sorted(viewer.comparison) == sorted(get_args(Metric))  # every metric of the wire
    assert offsets == sorted(offsets) and len(set(offsets)) == len(offsets)  # side by side along y
    viewer.compare.value = False
    assert viewer.drawing.visible and not any(d.visible for d in viewer.comparison.values())


def test_stepping_through_the_persons_grasps(viewer):
    viewer.metric.value = "feasibility"  # its best plans leave the person several grasps
    plan = viewer.plan(viewer.request("feasibility")).plans[0]
    assert len(plan.grasp_distribution) >= 2
    for step, choice in enumerate(plan.grasp_distribution[:3], start=1):
        viewer.grasp.value = step
        assert viewer.drawing.person_q == choice.best_q
        assert f"Person's grasp {step} of {len(plan.grasp_distribution)}: `{choice.grasp}`" in viewer.summary.content
    viewer.grasp.value = 1
    viewer.metric.value = "expected"


def test_another_object_offers_its_goals_and_draws_its_shapes(viewer):
    viewer.object.value = "glass"
    glass = viewer.source.object_spec("glass")
    assert viewer.goal.options[0] == NO_GOAL and set(viewer.goal.options[1:]) == {
        g.name for g in [*glass.goals, *glass.user_study_goals]
    }
    viewer.goal.value = NO_GOAL
    assert not viewer.drawing.goal.visible and not viewer.drawing.person_at_goal_frame.visible
    assert len(viewer.drawing.shapes) == 2 * len(glass.shapes)
    assert "by expected cost" in viewer.summary.content
