"""Served plans re-derived from what the service publishes, by none of its code: the PR2's and the person's
forward kinematics by Pinocchio from the served URDFs, TSR membership from the served object spec (SciPy's
Euler angles), and the paper's sums (eqs. 2-4) from the configurations `/v1/evaluate` lists. The scene is the
documented default one (docs/planning.md, docs/model.md): the person 1.75 m tall at the origin facing +x, the
right shoulder at 0.818 H height and half of 0.259 H to the right, the PR2's base 1 m in front facing the person.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Iterator
from typing import Any

import httpx
import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

from tests.live import LiveServer

STATURE = 1.75
WORLD_T_SHOULDER = np.eye(4)
WORLD_T_SHOULDER[:3, 3] = (0.0, -0.259 * STATURE / 2, 0.818 * STATURE)
WORLD_T_BASE = np.eye(4)
WORLD_T_BASE[:3, :3] = Rotation.from_euler("z", math.pi).as_matrix()
WORLD_T_BASE[:3, 3] = (1.0, 0.0, 0.0)
SCALE = 6.85  # the weighted distance in the paper's cost units (docs/planning.md)
GOALS = {  # two goals pooled; one that some grasps reach only by a regrasp
    "two goals": ["shelf_right_upright", "table_front_upright"],
    "a regrasp": ["rack_front_upside_down"],
}
GRID: dict[str, Any] = {
    "object": "mug",
    "human_resolution": {"metres": 0.04, "radians": 0.8},
    "robot_resolution": {"metres": 0.04, "radians": 0.8},
    "region": {"counts": [2, 2, 2], "orientations": 12},
    "top_k": 3,
}
POSITION, ANGLE, RELATIVE = 1e-6, 1e-6, 1e-6  # metres, radians, relative error of a cost or a sum


@pytest.fixture(scope="module", params=GOALS)
def served(request: pytest.FixtureRequest) -> Iterator[dict[str, Any]]:
    """A plan request, each plan evaluated, the object spec and both URDFs, from a real server."""
    goals = GOALS[request.param]
    with LiveServer() as live, httpx.Client(base_url=live.url, timeout=60) as http:
        plan = http.post("/v1/plan", json=GRID | {"goals": goals})
        assert plan.status_code == 200, plan.text
        plans = plan.json()["plans"]
        assert len(plans) == GRID["top_k"]
        evaluations = []
        for each in plans:
            body = {key: value for key, value in GRID.items() if key not in ("region", "top_k")}
            body |= {"goals": goals, "world_T_object": each["world_T_object"], "object_T_tool": each["object_T_tool"]}
            evaluation = http.post("/v1/evaluate", json=body)
            assert evaluation.status_code == 200, evaluation.text
            evaluations.append(evaluation.json())
        yield {
            "goals": goals,
            "response": plan.json(),
            "plans": plans,
            "evaluations": evaluations,
            "object": http.get("/v1/objects/mug").json(),
            "human": pin.buildModelFromXML(http.get("/v1/models/human.urdf").text),
            "pr2": pin.buildModelFromXML(http.get("/v1/models/pr2.urdf").text),
        }


def matrix(pose: dict[str, Any]) -> np.ndarray:
    """A wire pose (position, unit quaternion x y z w) as a 4 x 4 transform."""
    T = np.eye(4)
    o = pose["orientation"]
    T[:3, :3] = Rotation.from_quat([o["x"], o["y"], o["z"], o["w"]]).as_matrix()
    T[:3, 3] = [pose["position"][axis] for axis in "xyz"]
    return T


def forward(model: pin.Model, names: list[str], values: list[float], frame: str) -> np.ndarray:
    """root_T_frame of `model` at joint values by name (a continuous joint's angle as Pinocchio's cos, sin)."""
    q = pin.neutral(model)
    for name, value in zip(names, values, strict=True):
        joint = model.joints[model.getJointId(name)]
        q[joint.idx_q : joint.idx_q + joint.nq] = [math.cos(value), math.sin(value)] if joint.nq == 2 else [value]
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[model.getFrameId(frame)].homogeneous


def within_limits(model: pin.Model, names: list[str], values: list[float]) -> bool:
    for name, value in zip(names, values, strict=True):
        joint = model.joints[model.getJointId(name)]
        if joint.nq == 1:
            low, high = model.lowerPositionLimit[joint.idx_q], model.upperPositionLimit[joint.idx_q]
            if not low - ANGLE <= value <= high + ANGLE:
                return False
    return True


def in_tsr(tsr: dict[str, Any], object_T_grasp: np.ndarray) -> bool:
    """Whether a grasp pose lies in a TSR: T0_w Tw Tw_e with Tw's translation and roll, pitch, yaw (Rz Ry Rx)
    within Bw, angles up to whole turns, either Euler triple of the rotation."""
    Tw = np.linalg.inv(np.array(tsr["T0_w"])) @ object_T_grasp @ np.linalg.inv(np.array(tsr["Tw_e"]))
    bounds = np.array(tsr["Bw"])
    if not all(low - POSITION <= x <= high + POSITION for x, (low, high) in zip(Tw[:3, 3], bounds[:3], strict=True)):
        return False
    yaw, pitch, roll = Rotation.from_matrix(Tw[:3, :3]).as_euler("ZYX")
    for triple in ((roll, pitch, yaw), (roll + math.pi, math.pi - pitch, yaw + math.pi)):
        if all(
            any(low - ANGLE <= angle + 2 * math.pi * turns <= high + ANGLE for turns in (-2, -1, 0, 1, 2))
            for angle, (low, high) in zip(triple, bounds[3:], strict=True)
        ):
            return True
    return False


def assert_close_pose(A: np.ndarray, B: np.ndarray) -> None:
    assert np.abs(A[:3, 3] - B[:3, 3]).max() < POSITION
    assert Rotation.from_matrix(A[:3, :3].T @ B[:3, :3]).magnitude() < ANGLE


def test_each_gripper_pose_is_the_served_pr2_urdfs_forward_kinematics_of_its_configuration(served):
    robot_grasps = {tsr["name"]: tsr for tsr in served["object"]["robot_grasps"]}
    for plan in served["plans"]:
        names, q = plan["robot_joint_names"], plan["robot_q"]
        base_T_tool = forward(served["pr2"], names, q, "r_gripper_tool_frame")
        world_T_tool = matrix(plan["world_T_tool"])
        assert_close_pose(WORLD_T_BASE @ base_T_tool, world_T_tool)
        assert_close_pose(matrix(plan["world_T_object"]) @ matrix(plan["object_T_tool"]), world_T_tool)
        assert within_limits(served["pr2"], names, q)
        assert in_tsr(robot_grasps[plan["robot_grasp"]], matrix(plan["object_T_tool"]))


def test_every_listed_configuration_puts_the_palm_in_its_grasps_tsr_within_the_joint_limits(served):
    human = served["human"]
    names = list(human.names[1:])  # the URDF's joints, in chain order
    human_grasps = {tsr["name"]: tsr for tsr in served["object"]["human_grasps"]}
    goals = {goal["name"]: matrix(goal["pose"]) for goal in served["object"]["goals"]}
    world_T_goal = [goals[name] for name in served["goals"]]
    checked: dict[str, int] = defaultdict(int)
    for plan, evaluation in zip(served["plans"], served["evaluations"], strict=True):
        world_T_object = matrix(plan["world_T_object"])
        listed = [("handover", c, world_T_object) for c in evaluation["handover_configurations"]]
        listed += [("goal", c, world_T_goal[c["goal_index"]]) for c in evaluation["goal_configurations"]]
        for stage, configuration, world_T_at in listed:
            shoulder_T_palm = forward(human, names, configuration["q"], "right_palm")
            object_T_palm = np.linalg.inv(world_T_at) @ WORLD_T_SHOULDER @ shoulder_T_palm
            assert in_tsr(human_grasps[configuration["grasp"]], object_T_palm), configuration
            assert within_limits(human, names, configuration["q"]), configuration
            checked[stage] += 1
    assert checked["handover"] > 10 and checked["goal"] > 10, checked


def test_each_cost_is_the_person_models_weighted_distance(served):
    model = served["response"]["person_model"]
    rest, weights = np.array(model["rest"]), np.array(model["weights"])
    for evaluation in served["evaluations"]:
        for c in evaluation["handover_configurations"] + evaluation["goal_configurations"]:
            cost = SCALE * math.sqrt(float(weights @ (np.array(c["q"]) - rest) ** 2))
            assert c["cost"] == pytest.approx(cost, rel=RELATIVE)


def test_the_scores_are_the_papers_sums_over_the_listed_configurations(served):
    lam = served["response"]["person_model"]["rationality"]
    for plan, evaluation in zip(served["plans"], served["evaluations"], strict=True):
        hand, at_goals = evaluation["handover_configurations"], evaluation["goal_configurations"]
        penalty = evaluation["regrasp_penalty"]
        costs = np.array([c["cost"] for c in hand])
        boltzmann = np.exp(-lam * (costs - costs.min()))
        P = boltzmann / boltzmann.sum()  # eq. 2
        np.testing.assert_allclose([c["probability"] for c in hand], P, rtol=RELATIVE)
        by_grasp: dict[int, list[float]] = defaultdict(list)
        for c in at_goals:
            by_grasp[c["grasp_index"]].append(c["cost"])
        goal_expected, goal_mean = {}, {}
        for k in {c["grasp_index"] for c in hand}:
            goal = np.array(by_grasp.get(k, []))
            if goal.size:
                weight = np.exp(-lam * (goal - goal.min()))
                goal_expected[k], goal_mean[k] = float(weight @ goal / weight.sum()), float(goal.mean())
            else:
                goal_expected[k] = goal_mean[k] = penalty
        grasp = [c["grasp_index"] for c in hand]
        expected = float(P @ costs + P @ np.array([goal_expected[k] for k in grasp]))  # eqs. 3-4
        average = float(costs.mean() + np.mean([goal_mean[k] for k in grasp]))
        feasibility = len(hand) + sum(len(by_grasp.get(k, [])) for k in set(grasp))
        for source in (plan, evaluation["plan"]):
            assert source["expected_total_cost"] == pytest.approx(expected, rel=RELATIVE)
            assert source["scores"]["expected_cost"] == pytest.approx(expected, rel=RELATIVE)
            assert source["scores"]["average_cost"] == pytest.approx(average, rel=RELATIVE)
            assert source["scores"]["feasibility"] == feasibility
        total = costs + np.array([goal_expected[k] for k in grasp])
        assert plan["most_probable"]["q"] == hand[int(np.argmax(P))]["q"]
        assert plan["riskiest"]["q"] == hand[int(np.argmax(P * (total - total.min())))]["q"]


def test_the_plans_are_ranked_by_expected_cost(served):
    costs = [plan["expected_total_cost"] for plan in served["plans"]]
    assert costs == sorted(costs) and [plan["rank"] for plan in served["plans"]] == [1, 2, 3]
