"""What the viewer draws, from the wire answers: arm segments where the kinematics put them, colours by
probability, the person's grasp of a plan and its goal configuration."""

import numpy as np
import pytest
import torch

from service.runtime.planning import run_evaluate, run_plan
from service.runtime.poses import pose_to_matrix
from service.runtime.problems import person
from service.viewer.scene import LIKELY, UNLIKELY, arm_segments, person_choice, placement, probability_colours
from service.wire import EvaluateRequest, PersonSpec, PlanRequest, Pose
from tests.live import TINY_PLAN

REQUEST = PlanRequest.model_validate({**TINY_PLAN, "goals": ["shelf_right_upright"], "top_k": 2})


@pytest.fixture(scope="module")
def planned():
    response = run_plan(REQUEST)
    plan = response.plans[0]
    fields = REQUEST.model_dump(exclude={"metric", "region", "top_k"})
    evaluation = run_evaluate(
        EvaluateRequest.model_validate(
            {
                **fields,
                "world_T_object": plan.world_T_object.model_dump(),
                "object_T_tool": plan.object_T_tool.model_dump(),
            }
        )
    )
    return plan, evaluation


def test_arm_segments_run_from_the_shoulder_to_the_palm_in_world(planned):
    _, evaluation = planned
    spec = PersonSpec(x=0.3, heading=0.5)
    configurations = evaluation.handover_configurations[:5]
    points, colours = arm_segments(spec, configurations)
    who = person(spec)
    per_arm = points.shape[0] // len(configurations)
    assert points.shape == (per_arm * len(configurations), 2, 3) and per_arm == 3  # upper arm, forearm, hand
    arms = points.reshape(len(configurations), per_arm, 2, 3)
    palm = who.world_T_shoulder @ who.arm.forward(torch.tensor([c.q for c in configurations], dtype=torch.float64))
    np.testing.assert_allclose(arms[:, 0, 0], who.world_T_shoulder[:3, 3].expand(5, 3).numpy(), atol=1e-5)
    np.testing.assert_allclose(arms[:, -1, 1], palm[:, :3, 3].numpy(), atol=1e-5)
    np.testing.assert_array_equal(arms[:, 0, 1], arms[:, 1, 0])  # joined at the elbow
    assert colours.shape == points.shape and colours.dtype == np.uint8


def test_colours_run_from_unlikely_to_the_likeliest():
    colours = probability_colours(np.array([0.0, 0.1, 0.2]))
    np.testing.assert_array_equal(colours[0], UNLIKELY)
    np.testing.assert_array_equal(colours[2], LIKELY)
    assert UNLIKELY[0] < colours[1][0] < LIKELY[0]
    with pytest.raises(ValueError, match="expected a vector"):
        probability_colours(np.zeros((2, 2)))


def test_a_grasp_of_the_plan_with_its_likeliest_goal_configuration(planned):
    plan, evaluation = planned
    choice = person_choice(plan, evaluation, 0)
    assert choice.choice == plan.grasp_distribution[0] and choice.handover_q == plan.grasp_distribution[0].best_q
    at_goal = [c for c in evaluation.goal_configurations if c.grasp_index == choice.choice.grasp_index]
    assert at_goal and choice.goal_q == max(at_goal, key=lambda c: c.probability).q
    assert person_choice(plan, None, 0).goal_q is None
    with pytest.raises(ValueError, match=r"grasp index: expected 0 to \d+, got 99"):
        person_choice(plan, evaluation, 99)


def test_a_wire_pose_is_placed_as_its_transform():
    pose = Pose.model_validate(
        {"position": {"x": 1, "y": 2, "z": 3}, "orientation": {"x": 0, "y": 0.6, "z": 0, "w": 0.8}}
    )
    where = placement(pose)
    assert where.position == (1, 2, 3) and where.wxyz == (0.8, 0, 0.6, 0)
    assert torch.allclose(pose_to_matrix(pose)[:3, 3], torch.tensor([1.0, 2.0, 3.0], dtype=torch.float64))
