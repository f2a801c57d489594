"""One plan drawn in viser's scene under a root node: the person (their URDF) in the configuration of a chosen
grasp, the PR2 (its URDF) in the plan's configuration, the object at the handover and at the goal, the robot's
grasp frame, the person's available configurations coloured by probability, and the collision capsules (the
person's as the plan carries them, the PR2's at the plan's configuration, translucent) with the plan's closest
robot-person pair as a line between their capsules and a label."""

from __future__ import annotations

import io
from dataclasses import dataclass, fields

import numpy as np
import viser
import yourdfpy
from viser.extras import ViserUrdf

from service.viewer.scene import (
    CapsuleSet,
    Placement,
    arm_segments,
    capsule_mesh,
    closest_points_of,
    person_capsules,
    placement,
    robot_capsules,
    world_T_base,
    world_T_shoulder,
)
from service.wire import Box, Configuration, Cylinder, PersonSpec, Plan, Pose, RobotSpec, Shape

OBJECT_COLOUR = (230, 120, 20)
GOAL_COLOUR = (120, 190, 120)
GHOST_SKIN = (0.87, 0.72, 0.60, 0.35)
PERSON_CAPSULE_COLOUR = (0, 175, 160)
ROBOT_CAPSULE_COLOUR = (150, 90, 200)
CAPSULE_OPACITY = 0.3
CLOSEST_COLOUR = (220, 20, 60)
LABEL_DROP = 0.06  # metres below the closest pair's line


def load_urdf(text: str) -> yourdfpy.URDF:
    """A URDF text as yourdfpy reads it for viser (visual solids only; the project's URDFs need no files)."""
    return yourdfpy.URDF.load(io.StringIO(text), build_scene_graph=True, load_meshes=True)


def _place(handle: viser.SceneNodeHandle, where: Placement) -> None:
    handle.wxyz = where.wxyz
    handle.position = where.position


@dataclass
class CapsuleNodes:
    """The capsule nodes of a plan drawn: the person's and the PR2's meshes, the closest pair's line and label."""

    person: viser.MeshHandle | None = None
    robot: viser.MeshHandle | None = None
    closest: viser.LineSegmentsHandle | None = None
    label: viser.LabelHandle | None = None

    def remove(self) -> None:
        for field in fields(self):
            handle = getattr(self, field.name)
            if handle is not None:
                handle.remove()
                setattr(self, field.name, None)


class PlanDrawing:
    """The nodes of one plan under `root` (moved by `offset` in `world`); `show` poses them for a plan."""

    def __init__(
        self,
        server: viser.ViserServer,
        root: str,
        person_spec: PersonSpec,
        robot_spec: RobotSpec,
        person_urdf: str,
        robot_urdf: str,
        offset: tuple[float, float, float] = (0.0, 0.0, 0.0),
        title: str | None = None,
    ):
        self.server = server
        self.root = root
        self.person_spec = person_spec
        self.robot_spec = robot_spec
        scene = server.scene
        self.frame = scene.add_frame(root, show_axes=False, position=offset)
        self.person_frame = scene.add_frame(f"{root}/person", show_axes=False)
        _place(self.person_frame, world_T_shoulder(person_spec))
        self.person = ViserUrdf(server, load_urdf(person_urdf), root_node_name=f"{root}/person")
        self.person_at_goal_frame = scene.add_frame(f"{root}/person_at_goal", show_axes=False)
        _place(self.person_at_goal_frame, world_T_shoulder(person_spec))
        self.person_at_goal = ViserUrdf(
            server, load_urdf(person_urdf), root_node_name=f"{root}/person_at_goal", mesh_color_override=GHOST_SKIN
        )
        self.robot_frame = scene.add_frame(f"{root}/robot", show_axes=False)
        _place(self.robot_frame, world_T_base(robot_spec))
        self.robot = ViserUrdf(server, load_urdf(robot_urdf), root_node_name=f"{root}/robot")
        self.handover = scene.add_frame(f"{root}/object_at_handover", show_axes=False)
        self.goal = scene.add_frame(f"{root}/object_at_goal", show_axes=False, visible=False)
        self.robot_grasp = scene.add_frame(f"{root}/robot_grasp", axes_length=0.08, axes_radius=0.004)
        self.configurations: viser.LineSegmentsHandle | None = None
        self.capsules = scene.add_frame(f"{root}/capsules", show_axes=False)
        self.capsule_nodes = CapsuleNodes()
        self.shapes: list[viser.SceneNodeHandle] = []
        self.drawn_shapes: list[Shape] | None = None
        labels = [("person", "person", 0.45), ("robot", "PR2", 1.6)]
        labels += [("object_at_handover", "handover", 0.15), ("object_at_goal", "goal", 0.15)]
        for node, text, height in labels:
            scene.add_label(f"{root}/{node}/label", text, position=(0.0, 0.0, height))
        if title is not None:
            scene.add_label(f"{root}/title", title, position=(0.5, 0.0, 2.1))
        self.robot_q: list[float] | None = None
        self.person_q: list[float] | None = None

    def set_object(self, shapes: list[Shape]) -> None:
        """Draw the object's shapes at the handover and, fainter, at the goal (again only if they changed)."""
        if shapes == self.drawn_shapes:
            return
        self.drawn_shapes = shapes
        for handle in self.shapes:
            handle.remove()
        self.shapes = []
        for parent, colour, opacity in ((self.handover, OBJECT_COLOUR, None), (self.goal, GOAL_COLOUR, 0.6)):
            for i, shape in enumerate(shapes):
                self.shapes.append(self._add_shape(f"{parent.name}/shape_{i}", shape, colour, opacity))

    def _add_shape(
        self, name: str, shape: Shape, colour: tuple[int, int, int], opacity: float | None
    ) -> viser.SceneNodeHandle:
        where = placement(shape.pose)
        scene = self.server.scene
        if isinstance(shape, Cylinder):
            return scene.add_cylinder(
                name, radius=shape.radius, height=shape.height, color=colour, opacity=opacity, **vars(where)
            )
        assert isinstance(shape, Box)
        size = (shape.size.x, shape.size.y, shape.size.z)
        return scene.add_box(name, color=colour, dimensions=size, opacity=opacity, **vars(where))

    def show(
        self,
        plan: Plan,
        person_q: list[float],
        goal: Pose | None,
        goal_q: list[float] | None,
        configurations: list[Configuration],
    ) -> None:
        """Pose every node for `plan`, the person in `person_q` (and `goal_q` at the goal)."""
        _place(self.handover, placement(plan.world_T_object))
        _place(self.robot_grasp, placement(plan.world_T_tool))
        self.goal.visible = goal is not None
        if goal is not None:
            _place(self.goal, placement(goal))
        self.person.update_cfg(np.array(person_q))
        self.person_q = person_q
        self.person_at_goal_frame.visible = goal_q is not None
        if goal_q is not None:
            self.person_at_goal.update_cfg(np.array(goal_q))
        self.robot_q = plan.robot_q
        if plan.robot_q is not None:
            self.robot.update_cfg(np.array(plan.robot_q))
        if self.configurations is not None:
            self.configurations.remove()
            self.configurations = None
        if configurations:
            points, colours = arm_segments(self.person_spec, configurations)
            self.configurations = self.server.scene.add_line_segments(
                f"{self.root}/configurations", points, colours, thickness=0.006
            )
        self._draw_capsules(plan)

    def _draw_capsules(self, plan: Plan) -> None:
        """The person's capsules, and at the plan's configuration the PR2's and the closest pair between them."""
        nodes = self.capsule_nodes
        nodes.remove()
        person = person_capsules(plan)
        if person.links:
            nodes.person = self._add_capsules("person", person, PERSON_CAPSULE_COLOUR)
        if plan.robot_q is None:
            return
        robot = robot_capsules(self.robot_spec, plan.robot_q)
        nodes.robot = self._add_capsules("robot", robot, ROBOT_CAPSULE_COLOUR)
        closest = closest_points_of(plan, robot, person) if person.links else None
        if closest is not None:
            scene, name = self.server.scene, f"{self.capsules.name}/closest"
            ends = np.stack((closest.robot_point, closest.person_point))
            nodes.closest = scene.add_line_segments(name, ends[None], CLOSEST_COLOUR, thickness=0.005)
            pair = closest.pair
            text = f"closest {pair.distance:.3f} m"
            below = ends.mean(0) - (0.0, 0.0, LABEL_DROP)  # clear of the object's label above it
            nodes.label = scene.add_label(f"{name}_label", text, position=below)

    def _add_capsules(self, name: str, capsules: CapsuleSet, colour: tuple[int, int, int]) -> viser.MeshHandle:
        vertices, faces = capsule_mesh(capsules)
        return self.server.scene.add_mesh_simple(
            f"{self.capsules.name}/{name}",
            vertices.reshape(-1, 3),
            faces.reshape(-1, 3),
            color=colour,
            opacity=CAPSULE_OPACITY,
            cast_shadow=False,
            receive_shadow=False,
        )

    @property
    def capsules_visible(self) -> bool:
        return self.capsules.visible

    @capsules_visible.setter
    def capsules_visible(self, value: bool) -> None:
        self.capsules.visible = value

    @property
    def visible(self) -> bool:
        return self.frame.visible

    @visible.setter
    def visible(self, value: bool) -> None:
        self.frame.visible = value
