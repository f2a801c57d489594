"""The emitted URDFs: well formed, loadable by Pinocchio, limits exact, bad trees refused."""

import math
from xml.etree import ElementTree as ET

import pinocchio as pin
import pytest

from kinematics import HumanArm, PR2Arm
from kinematics.urdf import JointSpec, emit_urdf


@pytest.mark.parametrize("side", ["right", "left"])
def test_human_urdf_loads_in_pinocchio_with_the_anatomical_limits(side):
    arm = HumanArm(side=side)
    model = pin.buildModelFromXML(arm.urdf)
    assert model.nq == 7
    assert list(model.names)[1:] == arm.joint_names
    assert model.lowerPositionLimit[3] == 0.0
    assert model.upperPositionLimit[3] == pytest.approx(math.radians(150), abs=1e-12)
    assert ET.fromstring(arm.urdf).find("link").get("name") == f"{side}_shoulder"


def test_pr2_urdf_has_continuous_rolls_and_float64_limits():
    arm = PR2Arm()
    model = pin.buildModelFromXML(arm.urdf)
    assert model.nq == 9  # two continuous joints take (cos, sin)
    assert model.upperPositionLimit[0] == 0.7146  # read back exactly
    kinds = {j.get("name"): j.get("type") for j in ET.fromstring(arm.urdf).iter("joint")}
    assert kinds["r_forearm_roll_joint"] == kinds["r_wrist_roll_joint"] == "continuous"
    assert kinds["torso_lift_joint"] == "fixed"


def test_torso_height_moves_the_shoulder():
    low, high = PR2Arm(torso=0.0), PR2Arm(torso=0.3)
    q = low.sampling_limits.mean(-1).clamp(-1, 1).double()
    assert (high.forward(q)[2, 3] - low.forward(q)[2, 3]).item() == pytest.approx(0.3, abs=1e-6)


def test_emit_refuses_a_joint_whose_parent_is_not_defined():
    with pytest.raises(ValueError, match="parent link 'nowhere'"):
        emit_urdf("x", "root", [JointSpec("j", "nowhere", "a", "revolute")])
    with pytest.raises(ValueError, match="unsupported kind"):
        emit_urdf("x", "root", [JointSpec("j", "root", "a", "prismatic")])
