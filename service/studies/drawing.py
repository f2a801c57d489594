"""Figures of handovers: the person's arm, the object and the PR2 in 3D (clipped to the axes' box, so that no
line runs over the tick labels), and cost histograms."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import cast

import torch
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from mpl_toolkits.mplot3d import Axes3D

from service.core.collision import person_in_world, robot_links
from service.core.conflicts import GRIPPER_SPHERES
from service.core.problem import Problem
from service.core.scene import Person, RobotPlacement
from service.runtime.poses import pose_to_matrix
from service.runtime.problems import build_problem, object_spec
from service.wire import Box, CostHistogram, Cylinder, Plan, PlanRequest, Shape

ARM_COLOUR, OBJECT_COLOUR, ROBOT_COLOUR = "tab:blue", "tab:brown", "tab:grey"


def _transform(points: torch.Tensor, a_T_b: torch.Tensor) -> torch.Tensor:
    return points @ a_T_b[:3, :3].T + a_T_b[:3, 3]


def _shape_edges(shape: Cylinder | Box) -> list[torch.Tensor]:
    """Polylines [n, 3] outlining a shape in its own frame."""
    if isinstance(shape, Cylinder):
        angle = torch.linspace(0, 2 * math.pi, 25, dtype=torch.float64)
        ring = torch.stack((shape.radius * angle.cos(), shape.radius * angle.sin(), torch.zeros_like(angle)), -1)
        half = torch.tensor([0.0, 0.0, shape.height / 2], dtype=torch.float64)
        lines = [ring - half, ring + half]
        for i in range(0, 24, 6):
            lines.append(torch.stack((ring[i] - half, ring[i] + half)))
        return lines
    sx, sy, sz = shape.size.x / 2, shape.size.y / 2, shape.size.z / 2
    corners = torch.tensor([[x, y, z] for x in (-sx, sx) for y in (-sy, sy) for z in (-sz, sz)], dtype=torch.float64)
    pairs = [(a, b) for a in range(8) for b in range(a + 1, 8) if bin(a ^ b).count("1") == 1]
    return [corners[[a, b]] for a, b in pairs]


def draw_object(ax: Axes3D, shapes: list[Shape], world_T_object: torch.Tensor) -> None:
    for shape in shapes:
        world_T_shape = world_T_object @ pose_to_matrix(shape.pose)
        for line in _shape_edges(shape):
            points = _transform(line, world_T_shape)
            ax.plot(*points.T.tolist(), color=OBJECT_COLOUR, linewidth=1.2, axlim_clip=True)


def draw_person(ax: Axes3D, person: Person, q: torch.Tensor) -> None:
    """The arm as links from the shoulder to the palm, with a stick torso and head."""
    world_T_shoulder = person.world_T_shoulder
    links = _transform(person.arm.link_positions(q.double()), world_T_shoulder)
    ax.plot(*links.T.tolist(), color=ARM_COLOUR, linewidth=3, marker="o", markersize=3, axlim_clip=True)
    shoulder = world_T_shoulder[:3, 3]
    other = _transform(torch.tensor([[0.0, 0.0, 0.0]], dtype=torch.float64), person.world_T_person)[0]
    other = torch.tensor([2 * other[0] - shoulder[0], 2 * other[1] - shoulder[1], shoulder[2]], dtype=torch.float64)
    hip = (shoulder + other) / 2 - torch.tensor([0.0, 0.0, 0.3 * person.stature], dtype=torch.float64)
    body = torch.stack((shoulder, other, hip, shoulder))
    ax.plot(*body.T.tolist(), color="black", linewidth=1, axlim_clip=True)
    head = (shoulder + other) / 2 + torch.tensor([0.0, 0.0, 0.1 * person.stature], dtype=torch.float64)
    ax.scatter(*head.tolist(), s=200, color="black", alpha=0.3, axlim_clip=True)


def draw_robot(ax: Axes3D, robot: RobotPlacement, q: list[float] | None, world_T_tool: torch.Tensor) -> None:
    """The PR2 arm (if a configuration is given) and the gripper's collision spheres."""
    if q is not None:
        links = _transform(robot.arm.link_positions(torch.tensor(q, dtype=torch.float64)), robot.world_T_base)
        ax.plot(*links.T.tolist(), color=ROBOT_COLOUR, linewidth=3, marker="o", markersize=3, axlim_clip=True)
    spheres = torch.tensor(GRIPPER_SPHERES, dtype=torch.float64)
    centres = _transform(spheres[:, :3], world_T_tool)
    ax.scatter(*centres.T.tolist(), s=(spheres[:, 3] * 900).tolist(), color=ROBOT_COLOUR, alpha=0.6, axlim_clip=True)


def _capsule_outline(start: torch.Tensor, end: torch.Tensor, radius: float) -> list[torch.Tensor]:
    """Polylines [n, 3] outlining a capsule: a ring at each end of its segment and four lines along its side."""
    axis = end - start
    length = float(axis.norm())
    z = axis / length if length > 1e-9 else torch.tensor([0.0, 0.0, 1.0], dtype=torch.float64)
    helper = torch.tensor([1.0, 0.0, 0.0] if abs(float(z[0])) < 0.9 else [0.0, 1.0, 0.0], dtype=torch.float64)
    x = torch.linalg.cross(helper, z)
    x = x / x.norm()
    y = torch.linalg.cross(z, x)
    angle = torch.linspace(0, 2 * math.pi, 17, dtype=torch.float64)[:, None]
    ring = radius * (angle.cos() * x + angle.sin() * y)
    lines = [start + ring, end + ring]
    if length > 1e-9:
        lines += [torch.stack((start + ring[i], end + ring[i])) for i in range(0, 16, 4)]
    else:  # a sphere: three great circles
        lines.append(start + radius * (angle.cos() * x + angle.sin() * z))
    return lines


def draw_capsules(ax: Axes3D, problem: Problem, person_q: torch.Tensor, robot_q: list[float] | None) -> None:
    """The collision capsules of the person (body and arm at person_q) and of the PR2 (at robot_q, if given)."""
    for capsule in person_in_world(problem.person, person_q.double()):
        for line in _capsule_outline(capsule.start, capsule.end, capsule.radius):
            ax.plot(*line.T.tolist(), color=ARM_COLOUR, linewidth=0.4, alpha=0.35)
    if robot_q is None:
        return
    robot, (start, end) = robot_links(problem.robot, torch.tensor(robot_q, dtype=torch.float64))
    for i, radius in enumerate(robot.radius.tolist()):
        for line in _capsule_outline(start[i], end[i], radius):
            ax.plot(*line.T.tolist(), color=ROBOT_COLOUR, linewidth=0.4, alpha=0.35)


def scene_axes(figure: Figure, position: tuple[int, int, int], title: str, person: Person) -> Axes3D:
    ax = cast(Axes3D, figure.add_subplot(*position, projection="3d"))
    ax.set_title(title, fontsize=9)
    centre = person.world_T_shoulder[:3, 3].tolist()
    span = 0.6
    ax.set_xlim(centre[0] - 0.2, centre[0] - 0.2 + 2 * span)
    ax.set_ylim(centre[1] - span, centre[1] + span)
    ax.set_zlim(centre[2] - 1.0, centre[2] + 0.2)
    ax.set_box_aspect((2 * span, 2 * span, 1.2))
    ax.view_init(elev=18, azim=-60)
    ax.tick_params(labelsize=6, pad=0)
    for axis, name in ((ax.xaxis, "x"), (ax.yaxis, "y"), (ax.zaxis, "z")):
        axis.set_label_text(f"{name} (m)", fontsize=7)
        axis.labelpad = -4
    return ax


def scene_legend(figure: Figure, extra: Sequence[Artist] = ()) -> None:
    """One legend for the figure's scenes: which lines are the person, the robot and the object (and `extra`
    handles, for the figure's other panels)."""
    handles: list[Artist] = [
        Line2D([], [], color=ARM_COLOUR, linewidth=3, marker="o", markersize=3, label="person's arm"),
        Line2D([], [], color="black", linewidth=1, label="person's torso and head"),
        Line2D([], [], color=ROBOT_COLOUR, linewidth=3, marker="o", markersize=5, label="PR2 arm and gripper"),
        Line2D([], [], color=OBJECT_COLOUR, linewidth=1.2, label="object"),
        Line2D([], [], color="grey", linewidth=0.6, alpha=0.5, label="collision capsules"),
        *extra,
    ]
    figure.legend(handles=handles, loc="outside lower center", ncols=len(handles), fontsize=8, frameon=False)


def draw_histogram(ax: Axes, histogram: CostHistogram, title: str, top: float | None = None) -> None:
    """Configuration costs with the great / OK / bad regions shaded, as in the paper's Fig. 2; `top` fixes the
    cost axis's range (0 to top), so that histograms drawn side by side compare."""
    edges = histogram.edges
    widths = [b - a for a, b in itertools.pairwise(edges)]
    ax.bar(edges[:-1], histogram.counts, width=widths, align="edge", color="tab:blue", edgecolor="white")
    great, bad = histogram.thresholds.great, histogram.thresholds.bad
    ax.axvspan(0, great, color="tab:green", alpha=0.15, label=f"great ({histogram.great})")
    ax.axvspan(great, bad, color="tab:orange", alpha=0.15, label=f"OK ({histogram.ok})")
    right = edges[-1] if top is None else top
    ax.axvspan(bad, right, color="tab:red", alpha=0.1, label=f"bad ({histogram.bad})")
    ax.set_xlim(0, right)
    ax.set_xlabel("configuration cost C(q)", fontsize=8)
    ax.set_ylabel("configurations", fontsize=8)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    ax.tick_params(labelsize=7)


def plan_figure(request: PlanRequest, plan: Plan) -> Figure:
    """One plan of `request`: the person's most probable configuration with the object and the PR2, the
    histogram of the available configurations' costs, and the likeliest grasps' probabilities."""
    problem = build_problem(request)
    figure = Figure(figsize=(13, 4.6), layout="constrained")
    ax = scene_axes(
        figure,
        (1, 3, 1),
        f"plan {plan.rank}: robot {plan.robot_grasp}, person {plan.most_probable.grasp}",
        problem.person,
    )
    draw_person(ax, problem.person, torch.tensor(plan.most_probable.q))
    draw_object(ax, object_spec(request).shapes, pose_to_matrix(plan.world_T_object))
    draw_robot(ax, problem.robot, plan.robot_q, pose_to_matrix(plan.world_T_tool))
    draw_capsules(ax, problem, torch.tensor(plan.most_probable.q), plan.robot_q)
    draw_histogram(figure.add_subplot(1, 3, 2), plan.histogram, f"E[total] = {plan.expected_total_cost:.3f}")
    bars = figure.add_subplot(1, 3, 3)
    choices = plan.grasp_distribution[:8]
    bars.barh([f"{c.grasp} #{c.grasp_index}" for c in choices][::-1], [c.probability for c in choices][::-1])
    bars.set_xlabel("probability the person takes it", fontsize=8)
    bars.tick_params(labelsize=7)
    scene_legend(figure)
    return figure
