"""The paper's two case studies (its Figs. 2 and 3): the mug handed over by each metric's best plan, without a
goal and with one."""

from __future__ import annotations

from pathlib import Path

import torch
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from service.batch.engine import Engine
from service.core.planner import Search, search
from service.core.problem import Problem
from service.runtime.planning import select_plans
from service.runtime.poses import pose_to_matrix
from service.runtime.problems import build_problem, object_spec, region
from service.studies.drawing import (
    draw_capsules,
    draw_histogram,
    draw_object,
    draw_person,
    draw_robot,
    scene_axes,
    scene_legend,
)
from service.studies.report import Report, png
from service.wire import Plan, PlanRequest, Shape

METRICS = ("feasibility", "average", "expected")
LABELS = {"feasibility": "max feasibility |Q|", "average": "min average cost", "expected": "min expected cost E[C]"}
BARS = 8  # the likeliest grasps drawn per plan
HANDOVER_COLOUR, GOAL_COLOUR = "tab:blue", "tab:orange"


def _summary(metric: str, plan: Plan) -> dict:
    top = plan.grasp_distribution[0]
    return {
        "metric": metric,
        "robot_grasp": plan.robot_grasp,
        "expected_total": plan.expected_total_cost,
        "expected_handover": plan.expected_handover_cost,
        "expected_goal": plan.expected_goal_cost,
        "feasibility": plan.scores.feasibility,
        "average_cost": plan.scores.average_cost,
        "great": plan.histogram.great,
        "ok": plan.histogram.ok,
        "bad": plan.histogram.bad,
        "likeliest_grasp": top.grasp,
        "likeliest_grasp_probability": top.probability,
    }


def _draw_candidate(
    figure: Figure, position: tuple[int, int, int], title: str, problem: Problem, shapes: list[Shape], plan: Plan, q
) -> None:
    ax = scene_axes(figure, position, title, problem.person)
    draw_person(ax, problem.person, torch.tensor(q))
    draw_object(ax, shapes, pose_to_matrix(plan.world_T_object))
    draw_robot(ax, problem.robot, plan.robot_q, pose_to_matrix(plan.world_T_tool))
    draw_capsules(ax, problem, torch.tensor(q), plan.robot_q)


def _best_goal_configuration(scored: Search, grasp_index: int) -> tuple[list[float], int] | None:
    """The cheapest goal configuration of a grasp (over all goals) and its goal's index, or None (regrasp)."""
    assert scored.goals is not None
    solutions = scored.goals.solutions
    valid = solutions.valid[grasp_index]  # [G, N]
    if not valid.any():
        return None
    cost = torch.where(valid, solutions.cost[grasp_index], torch.inf)
    flat = int(cost.argmin())
    goal, n = divmod(flat, cost.shape[1])
    return solutions.q[grasp_index, goal, n].tolist(), goal


def without_goal(request: PlanRequest) -> tuple[list[dict], bytes]:
    """Case 1 (Fig. 2): each metric's plan without a goal, as table rows and the figure's PNG."""
    shapes = object_spec(request).shapes
    problem = build_problem(request.model_copy(update={"goals": []}))
    scored = search(problem, region(request.region))
    plans = {m: select_plans(problem, scored, m, top_k=1).plans for m in METRICS}
    missing = [m for m, p in plans.items() if not p]
    if missing:
        raise ValueError(f"no reachable plan for metric(s) {missing}; widen the search")
    figure = Figure(figsize=(13, 12), layout="constrained")
    cost_range = max(plans[m][0].histogram.edges[-1] for m in METRICS)  # one cost axis for the three rows
    for row, metric in enumerate(METRICS):
        plan = plans[metric][0]
        _draw_candidate(
            figure,
            (3, 3, 3 * row + 1),
            f"{LABELS[metric]}\nmost probable: {plan.most_probable.grasp} "
            f"(C={plan.most_probable.cost:.2f}, P={plan.most_probable.probability:.2f})",
            problem,
            shapes,
            plan,
            plan.most_probable.q,
        )
        _draw_candidate(
            figure,
            (3, 3, 3 * row + 2),
            f"riskiest (largest P (C - C_min)): {plan.riskiest.grasp}\n"
            f"(C={plan.riskiest.cost:.2f}, P={plan.riskiest.probability:.3f})",
            problem,
            shapes,
            plan,
            plan.riskiest.q,
        )
        draw_histogram(
            figure.add_subplot(3, 3, 3 * row + 3), plan.histogram, f"E[C] = {plan.expected_total_cost:.3f}", cost_range
        )
    scene_legend(figure)
    return [_summary(m, plans[m][0]) for m in METRICS], png(figure)


def with_goal(request: PlanRequest, goal: str) -> tuple[list[dict], bytes]:
    """Case 2 (Fig. 3): each metric's plan with `goal`, as table rows and the figure's PNG."""
    shapes = object_spec(request).shapes
    problem = build_problem(request.model_copy(update={"goals": [goal]}))
    scored = search(problem, region(request.region))
    plans = {m: select_plans(problem, scored, m, top_k=1).plans for m in METRICS}
    figure = Figure(figsize=(13, 12), layout="constrained")
    rows, bar_axes = [], list[Axes]()
    for row, metric in enumerate(METRICS):
        if not plans[metric]:
            raise ValueError(f"no reachable plan for metric {metric} with goal {goal}; widen the search")
        plan = plans[metric][0]
        top = plan.most_probable
        _draw_candidate(
            figure,
            (3, 3, 3 * row + 1),
            f"{LABELS[metric]}\nat the handover: {top.grasp} (C={top.cost:.2f})",
            problem,
            shapes,
            plan,
            top.q,
        )
        at_goal = _best_goal_configuration(scored, top.grasp_index)
        ax = scene_axes(
            figure,
            (3, 3, 3 * row + 2),
            "at the goal: "
            + (f"C={problem.cost(torch.tensor(at_goal[0])).item():.2f}" if at_goal else "regrasp needed"),
            problem.person,
        )
        draw_object(ax, shapes, problem.goals[at_goal[1] if at_goal else 0])
        if at_goal:
            draw_person(ax, problem.person, torch.tensor(at_goal[0]))
        bars = figure.add_subplot(3, 3, 3 * row + 3, sharey=bar_axes[0] if bar_axes else None)
        bar_axes.append(bars)
        choices = plan.grasp_distribution[:BARS]
        labels = [f"{c.grasp} #{c.grasp_index}\nP={c.probability:.2f}" for c in choices]
        positions = torch.arange(len(choices), dtype=torch.float64)
        handover, at_goal_cost = [c.expected_handover_cost for c in choices], [c.expected_goal_cost for c in choices]
        bars.bar((positions - 0.2).tolist(), handover, width=0.4, color=HANDOVER_COLOUR)
        bars.bar((positions + 0.2).tolist(), [c or 0.0 for c in at_goal_cost], width=0.4, color=GOAL_COLOUR)
        bars.set_xticks(positions.tolist(), labels, fontsize=6, rotation=45, ha="right")
        bars.set_xlim(-0.5, BARS - 0.5)  # one bar width in every row, however many grasps a plan leaves
        bars.set_xlabel("the likeliest grasps (grasp #index, P of the person taking it)", fontsize=7)
        bars.set_ylabel("expected cost", fontsize=8)
        bars.set_title(f"per grasp, E[total] = {plan.expected_total_cost:.3f}", fontsize=9)
        bars.tick_params(axis="y", labelsize=7)
        rows.append(_summary(metric, plan))
    scene_legend(
        figure,
        [
            Patch(color=HANDOVER_COLOUR, label="expected handover cost of the grasp"),
            Patch(color=GOAL_COLOUR, label="expected goal cost of the grasp"),
        ],
    )
    return rows, png(figure)


def case(task: tuple[PlanRequest, str | None]) -> tuple[list[dict], bytes]:
    """One case study, (request, goal): without a goal when `goal` is None."""
    request, goal = task
    return without_goal(request) if goal is None else with_goal(request, goal)


def run_case_studies(
    folder: Path,
    request: PlanRequest | None = None,
    goal: str = "rack_front_upside_down",
    engine: Engine | None = None,
    progress: bool = True,
) -> Path:
    """Write the two case studies' report into `folder`; `request` sets the object and search (no goals). The
    two cases are tasks of `engine` (default: local processes on every core)."""
    request = request or PlanRequest(object="mug")
    report = Report(folder, "Case studies", {"request": request.model_dump(mode="json"), "goal": goal})
    (rows, figure), (goal_rows, goal_figure) = (engine or Engine()).map(
        case, [(request, None), (request, goal)], "case studies", progress
    )
    report.text("## Case 1: handover without a goal (Fig. 2)")
    report.table(rows, "case_no_goal")
    report.image(
        figure,
        "case_no_goal",
        "Most probable and riskiest configurations, and every available "
        "configuration's cost, for the plan each metric chooses (no goal)",
    )
    report.text(f"## Case 2: handover with the goal `{goal}` (Fig. 3)")
    report.table(goal_rows, "case_with_goal")
    report.image(
        goal_figure,
        "case_with_goal",
        "The most probable handover configuration, the cheapest goal "
        "configuration of its grasp, and each likely grasp's expected handover and goal cost",
    )
    return report.write()
