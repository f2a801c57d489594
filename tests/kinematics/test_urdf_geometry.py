"""The URDFs' bodies: they load with their visual, collision and inertial elements in three independent parsers
(yourdfpy, urchin, Pinocchio), the kinematics are those of the arms, and the bodies have a person's and a PR2's
sizes and masses."""

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import torch
import urchin
import yourdfpy

from kinematics import HumanArm, PR2Arm, SerialArm
from kinematics.bodies import BODY_MASS_INDEX
from kinematics.chain import kinematic_urdf
from kinematics.urdf import JointSpec, LinkGeometry, Shape, capsule, emit_urdf, inertial
from tests.conftest import random_configurations

ARMS = {
    "human-right": lambda: HumanArm(side="right"),
    "human-left": lambda: HumanArm(side="left", stature=1.6),
    "pr2": lambda: PR2Arm(torso=0.1),
}


def saved(arm, tmp_path: Path) -> Path:
    path = tmp_path / "model.urdf"
    path.write_text(arm.urdf)
    return path


def with_collision_scene(arm, tmp_path: Path) -> yourdfpy.URDF:
    return yourdfpy.URDF.load(str(saved(arm, tmp_path)), build_collision_scene_graph=True, load_collision_meshes=True)


@pytest.mark.parametrize("name", ARMS)
def test_yourdfpy_and_urchin_give_the_arms_forward_kinematics(name, tmp_path):
    arm = ARMS[name]()
    path = saved(arm, tmp_path)
    q = random_configurations(arm.sampling_limits, 20, seed=4)
    expected = arm.forward(q).numpy()
    loaded = yourdfpy.URDF.load(str(path))
    assert loaded.actuated_joint_names == arm.joint_names
    robot = urchin.URDF.load(str(path))
    # atol 1e-6: pytorch-kinematics, under arm.forward, parses URDF numbers as float32.
    for row, root_T_tip in zip(q.tolist(), expected, strict=True):
        loaded.update_cfg(np.array(row))
        np.testing.assert_allclose(loaded.get_transform(arm.tip, arm.root), root_T_tip, atol=1e-6)
        poses = robot.link_fk(cfg=dict(zip(arm.joint_names, row, strict=True)), links=[arm.tip])
        np.testing.assert_allclose(next(iter(poses.values())), root_T_tip, atol=1e-6)


@pytest.mark.parametrize("name", ARMS)
def test_every_solid_is_both_visual_and_collision_geometry_in_pinocchio(name):
    arm = ARMS[name]()
    model = pin.buildModelFromXML(arm.urdf)
    visual = pin.buildGeomFromUrdfString(model, arm.urdf, pin.GeometryType.VISUAL)
    collision = pin.buildGeomFromUrdfString(model, arm.urdf, pin.GeometryType.COLLISION)
    assert visual.ngeoms == collision.ngeoms >= 15
    kinds = {type(g.geometry).__name__ for g in collision.geometryObjects}
    assert kinds == {"Box", "Cylinder", "Sphere"}


@pytest.mark.parametrize("name", ARMS)
def test_inertials_are_physical(name, tmp_path):
    """Each link's inertia is positive semi-definite and meets the triangle inequality; links without a body say
    they are massless (urchin would give them 1 kg otherwise)."""
    arm = ARMS[name]()
    robot = urchin.URDF.load(str(saved(arm, tmp_path)))
    for link in robot.links:
        moments = np.linalg.eigvalsh(link.inertial.inertia)
        assert (moments >= -1e-12).all(), link.name
        a, b, c = moments
        assert a + b >= c - 1e-12, link.name
        assert (link.inertial.mass > 0) == bool(link.visuals) == bool(link.collisions), link.name


def test_the_person_stands_on_the_floor_and_is_as_tall_as_their_stature(tmp_path):
    for arm in (HumanArm(stature=1.75, side="right"), HumanArm(stature=1.5, side="left")):
        loaded = with_collision_scene(arm, tmp_path)
        loaded.update_cfg(np.zeros(7))
        (_, low_y, low_z), (_, high_y, high_z) = loaded.collision_scene.bounds
        assert low_z == pytest.approx(-arm.shoulder_height, abs=1e-9)  # feet on the floor
        assert high_z - low_z == pytest.approx(arm.stature, abs=0.005)
        # As wide as the shoulders and the arms, the body on the arm's inner side (+y of a right shoulder).
        assert high_y - low_y == pytest.approx(arm.shoulder_width + 2 * 0.02 * arm.stature, abs=0.03)
        assert (high_y > arm.shoulder_width / 2) == (arm.side == "right")
        mass = sum(link.inertial.mass for link in urchin.URDF.load(str(saved(arm, tmp_path))).links)
        assert mass == pytest.approx(BODY_MASS_INDEX * arm.stature**2)


def test_the_pr2_stands_on_the_floor_with_its_arm_reaching_the_tool_frame(tmp_path):
    arm = PR2Arm(torso=0.2)
    loaded = with_collision_scene(arm, tmp_path)
    loaded.update_cfg(np.zeros(7))
    (_, _, low_z), (high_x, _, high_z) = loaded.collision_scene.bounds
    assert low_z == pytest.approx(0.0, abs=1e-9)
    assert 1.3 < high_z < 1.6  # the head, at the torso's height
    tool_x = arm.forward(torch.zeros(7, dtype=torch.float64))[0, 3].item()
    assert tool_x < high_x < tool_x + 0.01  # the fingers end at the tool frame


def test_inertia_of_known_solids():
    rod = LinkGeometry((Shape("cylinder", (0.01, 1.0), rpy=(0.0, math.pi / 2, 0.0)),), 3.0, "m", (1, 1, 1, 1))
    centre, inertia = inertial(rod)
    np.testing.assert_allclose(centre, 0.0)
    thin = 3.0 * (3 * 0.01**2 + 1.0) / 12  # a cylinder along x: m (3r^2 + l^2) / 12 about y and z
    np.testing.assert_allclose(inertia, np.diag([3.0 * 0.01**2 / 2, thin, thin]), atol=1e-12)
    # Two equal spheres 1 m apart: the centre between them, and m d^2 / 4 each about the axes across.
    pair = LinkGeometry(tuple(Shape("sphere", (0.1,), (x, 0.0, 0.0)) for x in (0.0, 1.0)), 2.0, "m", (1, 1, 1, 1))
    centre, inertia = inertial(pair)
    np.testing.assert_allclose(centre, (0.5, 0.0, 0.0))
    own = 2 / 5 * 1.0 * 0.1**2 * 2
    np.testing.assert_allclose(inertia, np.diag([own, own + 2 * 0.25, own + 2 * 0.25]), atol=1e-12)


def test_a_capsule_joins_its_ends():
    body, start, end = capsule((0.1, 0.2, 0.3), (0.4, -0.2, 0.3), 0.05)
    assert (start.xyz, end.xyz) == ((0.1, 0.2, 0.3), (0.4, -0.2, 0.3))
    assert body.size == pytest.approx((0.05, 0.5))
    roll, pitch, yaw = body.rpy
    direction = np.array([math.sin(pitch) * math.cos(yaw), math.sin(pitch) * math.sin(yaw), math.cos(pitch)])
    np.testing.assert_allclose(direction, np.array([0.3, -0.4, 0.0]) / 0.5, atol=1e-12)
    assert roll == 0.0


def test_bad_geometry_is_refused_with_the_problem_named():
    with pytest.raises(ValueError, match="unsupported kind 'cone'"):
        Shape("cone", (1.0,))
    with pytest.raises(ValueError, match=r"cylinder: expected 2 finite sizes > 0"):
        Shape("cylinder", (0.1, -1.0))
    with pytest.raises(ValueError, match="start and end coincide"):
        capsule((0, 0, 0), (0, 0, 0), 0.1)
    with pytest.raises(ValueError, match="expected a finite mass > 0 kg"):
        LinkGeometry((Shape("sphere", (0.1,)),), 0.0, "m", (1, 1, 1, 1))
    with pytest.raises(ValueError, match="at least one shape"):
        LinkGeometry((), 1.0, "m", (1, 1, 1, 1))
    ball = LinkGeometry((Shape("sphere", (0.1,)),), 1.0, "m", (1, 1, 1, 1))
    with pytest.raises(ValueError, match=r"links that are not in the tree: \['elsewhere'\]"):
        emit_urdf("x", "root", [JointSpec("j", "root", "a", "fixed")], {"elsewhere": ball})


def test_the_kinematics_are_built_from_the_urdf_without_its_bodies():
    arm = HumanArm()
    assert "<visual>" in arm.urdf
    chain = kinematic_urdf(arm.urdf).decode()
    assert "<visual>" not in chain and "<inertial>" not in chain and "right_shoulder_flexion" in chain
    with pytest.raises(ValueError, match="urdf: not well-formed XML"):
        SerialArm("<robot", tip="a", root="b")
