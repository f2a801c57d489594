"""The user study's objective measures (paper section 6) with simulated people.

The planner hands the mug over for each of its ten user-study goals with min |Q| (max feasibility) and with
min E[C], assuming its default person. Simulated people differ from that assumption (stature, cost weights,
rest pose, rationality) and take the mug by sampling a configuration from their own Boltzmann choice: myopic
people weigh only their handover cost, aware people add their own expected goal cost of each grasp. Which TSR
they took is then scored, as the paper's annotators did, by OM1-OM4 (its equations 5-8) under the planner's
model: the expected goal cost (lambda = 10, or 0 for the average) over the TSR's grasps feasible at the
handover (OM1, OM2) or over all of them (OM3, OM4).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from scipy import stats

from service.batch.engine import Engine
from service.core.conflicts import free_grasps
from service.core.metrics import goal_costs
from service.core.planner import Grasps, search, select
from service.core.problem import Problem, solve_person
from service.core.scene import Person
from service.runtime.catalog import builtin_object
from service.runtime.problems import build_problem, region
from service.studies.report import Report
from service.studies.streams import stream_seed
from service.wire import PlanRequest, WeightedDistanceCost

METRICS = ("feasibility", "expected")
LABELS = {"feasibility": "min |Q|", "expected": "min E[C]"}
KNOWLEDGE = ("myopic", "aware")
MEASURES = ("OM1", "OM2", "OM3", "OM4")
# The paper's Tables 2 (users not aware of the goal) and 3 (aware): (min |Q|, min E[C]) per measure.
PAPER = {
    "myopic": {"OM1": (12.43, 6.02), "OM2": (12.41, 6.30), "OM3": (12.18, 11.26), "OM4": (12.28, 11.45)},
    "aware": {"OM1": (11.42, 5.37), "OM2": (11.52, 5.61), "OM3": (11.72, 11.02), "OM4": (11.84, 11.23)},
}
PAPER_ALPHA = {"myopic": 0.9036, "aware": 0.8830}


@dataclass(frozen=True)
class SimulatedPerson:
    """A person unlike the planner's assumption."""

    stature: float
    rest: torch.Tensor
    weights: torch.Tensor
    rationality: float


def population(count: int, seed: int, model: Person) -> list[SimulatedPerson]:
    """`count` people: stature N(1.72 m, 7 cm) clipped to [1.55, 1.95], weights times lognormal(0, 0.3), rest
    shifted by N(0, 8 degrees) within the limits, lambda log-uniform on [4, 25]."""
    generator = torch.Generator().manual_seed(seed)
    arm = model.arm
    limits = arm.joint_limits
    people = []
    for _ in range(count):
        stature = float((1.72 + 0.07 * torch.randn(1, generator=generator, dtype=torch.float64)).clamp(1.55, 1.95))
        weights = arm.weights * torch.exp(0.3 * torch.randn(7, generator=generator, dtype=torch.float64))
        rest = arm.rest + math.radians(8) * torch.randn(7, generator=generator, dtype=torch.float64)
        rest = torch.maximum(torch.minimum(rest, limits[:, 1] - 0.05), limits[:, 0] + 0.05)
        log_lambda = math.log(4) + (math.log(25) - math.log(4)) * float(torch.rand(1, generator=generator))
        people.append(SimulatedPerson(stature, rest, weights, math.exp(log_lambda)))
    return people


def _pooled_goal_cost(cost: torch.Tensor, valid: torch.Tensor, grasps: torch.Tensor, lam: float, penalty: float):
    """Expected goal cost over the goal configurations of a set of grasps (mask [K]); NaN for an empty set."""
    if not grasps.any():
        return math.nan
    costs = goal_costs(cost[grasps].reshape(1, 1, -1), valid[grasps].reshape(1, 1, -1), lam, penalty)
    return float(costs.expected[0]) if lam > 0 else float(costs.average[0])


def as_request(request: PlanRequest, person: SimulatedPerson) -> PlanRequest:
    """The request with a simulated person in place of the planner's: every other setting kept."""
    return request.model_copy(
        update={
            "person": request.person.model_copy(update={"stature": person.stature}),
            "cost": WeightedDistanceCost(rest=person.rest.tolist(), weights=person.weights.tolist()),
            "rationality": person.rationality,
        }
    )


def _choose(
    person: SimulatedPerson,
    problem: Problem,
    grasps: Grasps,
    world_T_object: torch.Tensor,
    object_T_tool: torch.Tensor,
    goal_expected: torch.Tensor,
    knowledge: str,
    generator: torch.Generator,
) -> int | None:
    """The discretised grasp a simulated person (of `problem`) takes, sampled from their choice; None if they
    have none."""
    hand_length = problem.person.arm.hand
    free = free_grasps(grasps.human.object_T_grasp, object_T_tool[None], hand_length, problem.clearance)[:, 0]
    hand = solve_person(problem, world_T_object[None], grasps.human.object_T_grasp)
    valid = hand.valid[0] & free[:, None]
    if not valid.any():
        return None
    total = hand.cost[0].double()
    if knowledge == "aware":
        total = total + goal_expected[:, None]
    logits = torch.where(valid, -person.rationality * (total - total[valid].min()), -torch.inf)
    choice = int(torch.multinomial(logits.flatten().softmax(0), 1, generator=generator))
    return choice // valid.shape[1]


def goal_rows(task: tuple[PlanRequest, str, int, int]) -> list[dict]:
    """One goal of the study, (request, goal, its index, people): a row per (metric, knowledge, person) who
    took a grasp, with the TSR they took and its objective measures."""
    request, goal, goal_index, people = task
    base = build_problem(request.model_copy(update={"goals": []}))
    crowd = population(people, request.seed, base.person)
    generator = torch.Generator().manual_seed(stream_seed(request.seed, goal_index))  # the goal's choices
    at_goal = request.model_copy(update={"goals": [goal]})
    model = build_problem(at_goal)
    scored = search(model, region(request.region))
    assert scored.goals is not None
    grasps = scored.grasps
    goal_cost = scored.goals.solutions.cost[:, 0].double()  # [K, N] at this goal, the model's person
    goal_valid = scored.goals.solutions.valid[:, 0]
    tsr = grasps.human.tsr_index
    own_goal, own_problem = {}, {}
    for i, person in enumerate(crowd):
        own_problem[i] = build_problem(as_request(at_goal, person))
        solutions = solve_person(own_problem[i], model.goals, grasps.human.object_T_grasp)
        own_goal[i] = goal_costs(
            solutions.cost[0].double()[:, None],
            solutions.valid[0][:, None],
            person.rationality,
            model.regrasp_penalty,
        ).expected
    rows = []
    for metric in METRICS:
        ranked = select(model, scored, metric, top_k=1).ranked
        if not ranked:
            continue
        world_T_object, object_T_tool = ranked[0].detail.world_T_object, ranked[0].detail.object_T_tool
        free = free_grasps(grasps.human.object_T_grasp, object_T_tool[None], base.person.arm.hand, model.clearance)[
            :, 0
        ]
        feasible = solve_person(model, world_T_object[None], grasps.human.object_T_grasp).valid[0].any(-1)
        feasible &= free
        for knowledge in KNOWLEDGE:
            for i, person in enumerate(crowd):
                k = _choose(
                    person, own_problem[i], grasps, world_T_object, object_T_tool, own_goal[i], knowledge, generator
                )
                if k is None:
                    continue
                in_tsr = tsr == tsr[k]
                penalty = model.regrasp_penalty
                measures = {
                    "OM1": _pooled_goal_cost(goal_cost, goal_valid, in_tsr & feasible, 10.0, penalty),
                    "OM2": _pooled_goal_cost(goal_cost, goal_valid, in_tsr & feasible, 0.0, penalty),
                    "OM3": _pooled_goal_cost(goal_cost, goal_valid, in_tsr, 10.0, penalty),
                    "OM4": _pooled_goal_cost(goal_cost, goal_valid, in_tsr, 0.0, penalty),
                }
                rows.append(
                    {"goal": goal, "metric": metric, "knowledge": knowledge, "person": i, "tsr": grasps.human.name(k)}
                    | measures
                    | {"aggregate": float(torch.tensor(list(measures.values())).nanmean())}
                )
    return rows


def run_user_study(
    folder: Path,
    request: PlanRequest | None = None,
    people: int = 12,
    goals: int | None = None,
    progress: bool = True,
    engine: Engine | None = None,
) -> Path:
    """Write the user-study report into `folder` (mug, its user-study goals, `people` simulated people drawn
    with the request's seed); each goal a task of `engine` (default: local processes on every core)."""
    request = request or PlanRequest(object="mug")
    goal_names = [g.name for g in builtin_object("mug").user_study_goals][:goals]
    parameters = {"request": request.model_dump(mode="json"), "people": people, "goals": goal_names}
    report = Report(folder, "User study, objective measures with simulated people", parameters)
    tasks = [(request, goal, index, people) for index, goal in enumerate(goal_names)]
    rows = [row for rows in (engine or Engine()).map(goal_rows, tasks, "user study", progress) for row in rows]
    _write(report, rows, goal_names, people)
    return report.write()


def cronbach_alpha(items: torch.Tensor) -> float:
    """Cronbach's alpha of item scores [cases, items]: k / (k - 1) (1 - sum of item variances / total variance)."""
    k = items.shape[1]
    return float(k / (k - 1) * (1 - items.var(0).sum() / items.sum(1).var()))


def _write(report: Report, rows: list[dict], goal_names: list[str], people: int) -> None:
    report.text(
        f"{people} simulated people x {len(goal_names)} goals x 2 metrics x 2 knowledge conditions. Measures are "
        "goal costs under the planner's model (default person, lambda = 10), as in the paper's equations 5-8."
    )
    report.table(rows, "choices", show=False)
    summary = {}
    for knowledge in KNOWLEDGE:
        subset = [r for r in rows if r["knowledge"] == knowledge]
        table = []
        for measure in MEASURES:
            entry: dict = {"measure": measure}
            for metric in METRICS:
                values = torch.tensor([r[measure] for r in subset if r["metric"] == metric], dtype=torch.float64)
                entry[LABELS[metric].replace("|", "")] = float(values.nanmean())
            q_paper, e_paper = PAPER[knowledge][measure]
            entry["paper min Q"], entry["paper min E[C]"] = q_paper, e_paper
            table.append(entry)
        complete = torch.tensor([[r[m] for m in MEASURES] for r in subset], dtype=torch.float64)
        complete = complete[~complete.isnan().any(1)]
        alpha = cronbach_alpha(complete) if complete.shape[0] > 2 else math.nan
        significant, per_goal = 0, list[dict[str, Any]]()
        for goal in goal_names:
            pairs = {
                metric: {r["person"]: r["aggregate"] for r in subset if r["goal"] == goal and r["metric"] == metric}
                for metric in METRICS
            }
            common = sorted(set(pairs["feasibility"]) & set(pairs["expected"]))
            baseline = [pairs["feasibility"][i] for i in common]
            ours = [pairs["expected"][i] for i in common]
            differences = torch.tensor(baseline, dtype=torch.float64) - torch.tensor(ours, dtype=torch.float64)
            if len(common) < 2:
                p = 1.0
            elif float(differences.max() - differences.min()) < 1e-12:  # every person alike: no variance to test
                p = 0.0 if float(differences.abs().max()) > 1e-12 else 1.0
            else:
                p = float(stats.ttest_rel(baseline, ours).pvalue)
            per_goal.append(
                {
                    "goal": goal,
                    "people": len(common),
                    "min Q": float(torch.tensor(baseline).mean()),
                    "min E[C]": float(torch.tensor(ours).mean()),
                    "p": p,
                }
            )
        adjusted = stats.false_discovery_control([g["p"] for g in per_goal]) if per_goal else []
        for entry, p_adjusted in zip(per_goal, adjusted, strict=True):
            entry["p_adjusted"] = float(p_adjusted)
            lower = bool(p_adjusted < 0.05 and entry["min E[C]"] < entry["min Q"])
            entry["significant"] = lower
            significant += lower
        title = (
            "Table 2: people not aware of the goal (myopic)"
            if knowledge == "myopic"
            else ("Table 3: people aware of the goal")
        )
        report.text(f"## {title}")
        report.table(table, f"measures_{knowledge}")
        report.text(
            f"Cronbach's alpha over OM1-OM4: {alpha:.4f} (paper {PAPER_ALPHA[knowledge]:.4f}). Aggregate goal cost "
            f"(mean of the four) significantly lower with min E[C] (paired t-test over people, Benjamini-Hochberg "
            f"adjusted p < 0.05) for {significant} of {len(goal_names)} goals (paper: 7 of 10)."
        )
        report.table(per_goal, f"per_goal_{knowledge}")
        summary[knowledge] = {"alpha": alpha, "significant_goals": significant}
    figure = Figure(figsize=(8, 3.8), layout="constrained")
    axes = figure.subplots(1, 2, sharey=True)
    for ax, knowledge in zip(axes, KNOWLEDGE, strict=True):
        subset = [r for r in rows if r["knowledge"] == knowledge]
        for offset, metric in ((-0.2, "feasibility"), (0.2, "expected")):
            scored = [torch.tensor([r[m] for r in subset if r["metric"] == metric]) for m in MEASURES]
            measured = [v[~v.isnan()] for v in scored]
            means = [float(v.mean()) if len(v) else math.nan for v in measured]
            errors = [float(v.std() / math.sqrt(len(v))) if len(v) > 1 else 0.0 for v in measured]
            ax.bar([i + offset for i in range(4)], means, width=0.4, yerr=errors, capsize=2, label=LABELS[metric])
        ax.set_xticks(range(4), MEASURES)
        ax.set_xlabel("objective measure (the paper's eqs. 5-8)", fontsize=8)
        ax.set_title(f"{knowledge} people", fontsize=9)
        ax.tick_params(labelsize=8)
    axes[0].set_ylabel("estimated goal cost (paper's units)", fontsize=8)
    handles, names = axes[0].get_legend_handles_labels()
    handles.append(Line2D([], [], color="black", marker="|", markersize=10, linestyle="none"))
    names.append("error bar: standard error of the mean over people and goals")
    figure.legend(handles, names, loc="outside lower center", ncols=3, fontsize=8, frameon=False)
    report.figure(figure, "measures", "Objective measures OM1-OM4 by metric, myopic and aware simulated people")
