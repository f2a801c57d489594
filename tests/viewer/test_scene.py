"""What the viewer draws, from the wire answers: arm segments where the kinematics put them, colours by
probability, the person's grasp of a plan and its goal configuration."""

import numpy as np
import pytest
import torch

from clients.clearance import CapsuleSet
from service.runtime.planning import run_evaluate, run_plan
from service.runtime.poses import pose_to_matrix
from service.runtime.problems import person
from service.viewer.scene import (
    LIKELY,
    UNLIKELY,
    arm_segments,
    capsule_mesh,
    person_choice,
    placement,
    probability_colours,
)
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


def point_segment_distance(points: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """[..., V]: each point's distance to its segment (points [..., V, 3], segments [..., 3]), by projection."""
    axis = (end - start)[..., None, :]
    length2 = (axis * axis).sum(-1)
    along = np.clip(((points - start[..., None, :]) * axis).sum(-1) / np.where(length2 > 0, length2, 1.0), 0, 1)
    return np.linalg.norm(points - start[..., None, :] - along[..., None] * axis, axis=-1)


def mesh_volumes(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """[C]: the signed volume of each capsule's closed mesh (positive where its faces turn outwards)."""
    corners = vertices.reshape(-1, 3)[faces]  # [C, F, 3 corners, 3]
    return np.einsum("cfd,cfd->cf", corners[..., 0, :], np.cross(corners[..., 1, :], corners[..., 2, :])).sum(-1) / 6


# Points of a triangle by barycentric weights: its corners, edge midpoints, centroid and between.
WEIGHTS = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [0, 1, 1], [1, 0, 1], [1, 1, 1], [4, 1, 1]]) / 1.0
WEIGHTS /= WEIGHTS.sum(1, keepdims=True)


def assert_mesh_contains(vertices, faces, start, end, radius, atol: float) -> None:
    """Each capsule's mesh (vertices [C, V, 3], faces [C, F, 3] into them flattened) just contains its capsule:
    every vertex at one common multiple (1 to 1.05) of its radius from its segment, no point of a face nearer than
    the radius, closed and facing outwards (a volume above the capsule's), and reaching past both ends."""
    distance = point_segment_distance(vertices, start, end)
    factor = float(np.median(distance / radius[:, None]))
    assert 1.0 < factor < 1.05
    np.testing.assert_allclose(distance, np.broadcast_to(factor * radius[:, None], distance.shape), atol=atol, rtol=0)
    corners = vertices.reshape(-1, 3)[faces]  # [C, F, 3, 3]
    on_faces = np.einsum("sk,cfkd->cfsd", WEIGHTS, corners).reshape(len(radius), -1, 3)
    assert (point_segment_distance(on_faces, start, end) >= radius[:, None] - atol).all()
    length = np.linalg.norm(end - start, axis=-1)
    ratio = mesh_volumes(vertices, faces) / (np.pi * radius**2 * length + 4 / 3 * np.pi * radius**3)
    assert ((ratio > 1.0) & (ratio < factor**3)).all(), ratio
    axis = np.where(length[:, None] > 0, (end - start) / np.maximum(length, 1e-12)[:, None], (0.0, 0.0, 1.0))
    along = ((vertices - start[:, None]) * axis[:, None]).sum(-1)  # the poles: the extremes along the axis
    np.testing.assert_allclose(along.max(1), length + factor * radius, atol=atol, rtol=0)
    np.testing.assert_allclose(along.min(1), -factor * radius, atol=atol, rtol=0)


def test_a_capsule_mesh_just_contains_its_capsule():
    generator = np.random.default_rng(4)
    start = generator.normal(size=(6, 3))
    end = start + generator.normal(size=(6, 3)) * 0.3
    end[0] = start[0]  # a sphere
    end[1] = start[1] + (0.4, 0.0, 0.0)  # along x (another helper axis)
    radius = generator.uniform(0.01, 0.2, 6)
    vertices, faces = capsule_mesh(CapsuleSet(tuple("abcdef"), start, end, radius))
    assert vertices.shape[0] == faces.shape[0] == 6 and faces.max() == 6 * vertices.shape[1] - 1
    assert_mesh_contains(vertices, faces, start, end, radius, atol=1e-12)
