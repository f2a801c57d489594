"""The object library: built-in objects validate, their goals are reachable, grasp conflicts, bad object files."""

import json
import math

import pytest
import torch
import yaml

from kinematics.se3 import invert
from service.conflicts import free_grasps
from service.grasps import discretise
from service.objects import builtin_names, builtin_object, load_object, parse_object
from service.scene import Person

RESOLUTION = (0.02, math.pi / 8)


def test_the_four_objects_of_the_paper_are_built_in():
    assert builtin_names() == ["glass", "mug", "pitcher", "plate"]
    mug = builtin_object("mug")
    assert [t.name for t in mug.human_tsrs] == ["handle", "side_thumb_up", "side_thumb_down", "top", "bottom", "rim"]
    assert len(mug.goal_names(user_study=True)) == 10
    for name in builtin_names():
        obj = builtin_object(name)
        assert len(obj.human_tsrs) >= 3 and len(obj.robot_tsrs) >= 1 and len(obj.goal_names()) == 5


@pytest.mark.parametrize("name", ["glass", "mug", "pitcher", "plate"])
def test_every_goal_is_reachable_by_the_default_person_with_some_human_grasp(name):
    obj, person = builtin_object(name), Person()
    grasps = discretise(obj.human_tsrs, RESOLUTION)
    shoulder_T_world = invert(person.world_T_shoulder)
    for goal in obj.goal_names() + obj.goal_names(user_study=True):
        shoulder_T_palm = shoulder_T_world @ obj.goal(goal) @ grasps.object_T_grasp
        assert person.arm.inverse(shoulder_T_palm).valid.any(), f"{name}: goal {goal} is out of reach"


def test_robot_holding_the_mug_handle_blocks_the_persons_handle_grasp_and_leaves_the_far_side_free():
    mug = builtin_object("mug")
    handle = mug.robot_tsrs[0]
    assert handle.name == "robot_handle"
    robot = handle.to_transform(handle.grid(steps=3))
    human_handle = mug.human_tsrs[0]
    side = mug.human_tsrs[1]
    handle_free = free_grasps(human_handle.to_transform(human_handle.grid(steps=3)), robot)
    assert not handle_free.any()
    # The palm on the far side of the body from the handle (yaw pi).
    far_side = side.to_transform(torch.tensor([[0.0, 0.0, 0.0, 0.0, 0.0, math.pi]], dtype=torch.float64))
    assert free_grasps(far_side, robot).all()
    # ...while the same grasp next to the handle is blocked.
    near_side = side.to_transform(torch.tensor([[0.0, 0.0, 0.0, 0.0, 0.0, 0.8]], dtype=torch.float64))
    assert not free_grasps(near_side, robot).any()


def test_conflicts_are_batched_over_both_grasp_sets():
    mug = builtin_object("mug")
    human, robot = discretise(mug.human_tsrs, RESOLUTION), discretise(mug.robot_tsrs, RESOLUTION)
    A = free_grasps(human.object_T_grasp, robot.object_T_grasp)
    assert A.shape == (len(human), len(robot))
    assert free_grasps(human.object_T_grasp[5:6], robot.object_T_grasp[7:8])[0, 0] == A[5, 7]
    # More clearance can only block more.
    assert (free_grasps(human.object_T_grasp, robot.object_T_grasp, clearance=0.05) <= A).all()


def test_an_object_file_in_json_loads_like_the_yaml_one(tmp_path):
    spec = builtin_object("glass").spec
    path = tmp_path / "my_glass.json"
    path.write_text(json.dumps(spec.model_dump(mode="json")))
    assert load_object(path).spec == spec


def mug_data() -> dict:
    return builtin_object("mug").spec.model_dump(mode="json")


@pytest.mark.parametrize(
    ("edit", "where"),
    [
        (lambda d: d["human_grasps"][2]["Bw"].__setitem__(2, [0.1, -0.1]), r"human_grasps\.2\.Bw"),
        (lambda d: d["robot_grasps"][0]["T0_w"][0].__setitem__(0, 2.0), r"robot_grasps\.0\.T0_w"),
        (lambda d: d["goals"][0]["pose"]["position"].__setitem__("x", float("nan")), r"goals\.0\.pose\.position\.x"),
        (lambda d: d["goals"][0]["pose"].__setitem__("orientation", {"x": 0, "y": 0, "z": 0, "w": 2}), "quaternion"),
        (lambda d: d["human_grasps"][0].__setitem__("colour", "red"), r"human_grasps\.0\.colour"),
        (lambda d: d.__setitem__("human_grasps", []), "human_grasps"),
        (lambda d: d["shapes"][0].__setitem__("radius", -1), r"shapes\.0\.cylinder\.radius"),
    ],
)
def test_bad_object_files_give_an_error_naming_the_field(edit, where):
    data = mug_data()
    edit(data)
    with pytest.raises(ValueError, match=where):
        parse_object(yaml.safe_dump(data), "bad_mug.yaml")


def test_unknown_objects_and_goals_are_named():
    with pytest.raises(KeyError, match="built-in objects"):
        builtin_object("teapot")
    with pytest.raises(KeyError, match="known goals"):
        builtin_object("mug").goal("moon")
    with pytest.raises(ValueError, match="not valid YAML"):
        parse_object("name: [unclosed", "broken.yaml")
