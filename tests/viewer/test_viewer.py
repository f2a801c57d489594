"""The viewer's controls, set on the server's GUI handles (which run the same callbacks as the browser's input):
the metrics side by side, the person's grasps, another object and goal, the collision capsules; and the capsules
drawn against the plan's and an independent forward kinematics of the served PR2 URDF."""

import math
from collections.abc import Iterator
from typing import get_args

import numpy as np
import pytest
import pytorch_kinematics as pk
import torch

from service.core.collision import robot_capsules
from service.viewer.app import NO_GOAL, Viewer
from service.viewer.sources import LocalSource
from service.wire import Metric, Plan, PlanRequest
from tests.live import TINY_PLAN
from tests.viewer.test_scene import assert_mesh_contains, point_segment_distance
from tests.viewer.test_sources import free_port

REQUEST = PlanRequest.model_validate({**TINY_PLAN, "goals": ["shelf_right_upright"], "top_k": 2})


@pytest.fixture(scope="module")
def viewer() -> Iterator[Viewer]:
    shown = Viewer(LocalSource(), REQUEST, port=free_port())
    yield shown
    shown.server.stop()


def shown_plan(viewer: Viewer) -> Plan:
    """The plan the main drawing shows: the GUI's rank of the GUI's request."""
    plans = viewer.plan(viewer.request(viewer.metric.value)).plans
    return plans[min(viewer.rank.value, len(plans)) - 1]


def plan_person_capsules(plan: Plan) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The person's capsules of the plan's wire answer: starts, ends [C, 3] and radii [C]."""
    start = np.array([[c.start.x, c.start.y, c.start.z] for c in plan.person_capsules])
    end = np.array([[c.end.x, c.end.y, c.end.z] for c in plan.person_capsules])
    return start, end, np.array([c.radius for c in plan.person_capsules])


def reference_robot_capsules(viewer: Viewer, plan: Plan) -> tuple[tuple[str, ...], np.ndarray, np.ndarray, np.ndarray]:
    """The PR2's link capsules (`kinematics.capsules`, in their links) placed by pytorch-kinematics' forward
    kinematics of the URDF the viewer draws, at the plan's configuration, and the base's pose from its spec."""
    spec = viewer.base.robot
    chain = pk.build_chain_from_urdf(viewer.urdfs[1].encode()).to(dtype=torch.float64)
    by_name = dict(zip(plan.robot_joint_names, plan.robot_q or [], strict=True))
    q = torch.tensor([[by_name[name] for name in chain.get_joint_parameter_names()]], dtype=torch.float64)
    frames = {link: pose.get_matrix()[0].numpy() for link, pose in chain.forward_kinematics(q).items()}
    c, s = math.cos(spec.heading), math.sin(spec.heading)
    world_T_base = np.array([[c, -s, 0, spec.x], [s, c, 0, spec.y], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    local = robot_capsules(spec.torso)
    poses = np.stack([world_T_base @ frames[link] for link in local.links])  # [C, 4, 4]
    start, end = (
        np.einsum("cij,cj->ci", poses[:, :3, :3], p.numpy()) + poses[:, :3, 3] for p in (local.start, local.end)
    )
    return local.links, start, end, local.radius.numpy()


def assert_capsules_drawn(mesh, start: np.ndarray, end: np.ndarray, radius: np.ndarray) -> None:
    """The mesh is one closed outward mesh per capsule that just contains it, to 1e-6 m (float32 vertices)."""
    vertices = mesh.vertices.astype(np.float64).reshape(len(radius), -1, 3)
    assert_mesh_contains(vertices, mesh.faces.reshape(len(radius), -1, 3), start, end, radius, atol=1e-6)


def test_the_persons_capsules_drawn_are_the_plans(viewer):
    plan = shown_plan(viewer)
    assert len(plan.person_capsules) > 5  # the body and the arm
    assert_capsules_drawn(viewer.drawing.capsule_nodes.person, *plan_person_capsules(plan))


def test_the_pr2s_capsules_drawn_are_its_link_capsules_at_the_plans_configuration(viewer):
    plan = shown_plan(viewer)
    links, start, end, radius = reference_robot_capsules(viewer, plan)
    assert {"base_link", "r_forearm_roll_link", "r_gripper_tool_frame"} <= set(links)
    assert_capsules_drawn(viewer.drawing.capsule_nodes.robot, start, end, radius)


def test_the_closest_pair_is_drawn_between_its_capsules_at_its_gap(viewer):
    plan = shown_plan(viewer)
    pair = plan.closest
    assert pair is not None and plan.body_clearance is not None and pair.distance >= plan.body_clearance
    nodes = viewer.drawing.capsule_nodes
    assert nodes.closest is not None and nodes.label is not None
    on_robot, on_person = nodes.closest.points.astype(np.float64)[0]
    assert np.linalg.norm(on_person - on_robot) == pytest.approx(pair.distance, abs=1e-6)
    # Each end on the surface of a capsule of its link (and inside none of that link's): the two capsules' gap.
    links, start, end, radius = reference_robot_capsules(viewer, plan)
    person_links = [c.link for c in plan.person_capsules]
    for point, (names, *capsules), link in (
        (on_robot, (links, start, end, radius), pair.robot_link),
        (on_person, (person_links, *plan_person_capsules(plan)), pair.person_link),
    ):
        mine = np.array([name == link for name in names])
        s, e, r = (a[mine] for a in capsules)
        outside = point_segment_distance(np.broadcast_to(point, s.shape)[:, None], s, e)[:, 0] - r
        assert outside.min() == pytest.approx(0.0, abs=1e-6), link
    assert f"{pair.distance:.3f} m" in nodes.label.text
    assert f"Closest to the person: `{pair.robot_link}` and `{pair.person_link}`" in viewer.summary.content


def test_the_capsules_checkbox_shows_and_hides_every_drawings_capsules(viewer):
    assert viewer.capsules.value and viewer.drawing.capsules_visible
    viewer.capsules.value = False
    assert not viewer.drawing.capsules_visible
    viewer.compare.value = True  # drawn now, following the checkbox
    assert viewer.comparison and not any(d.capsules_visible for d in viewer.comparison.values())
    assert all(d.capsule_nodes.robot is not None for d in viewer.comparison.values())
    viewer.capsules.value = True
    assert viewer.drawing.capsules_visible and all(d.capsules_visible for d in viewer.comparison.values())
    viewer.compare.value = False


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
