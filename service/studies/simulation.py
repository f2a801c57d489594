"""The simulation study (paper section 5): 3 metrics x 4 objects x 5 goals, the expected total cost of each
metric's plan, a one-way ANOVA over metrics with Tukey's HSD, and the baseline / expected ratios."""

from __future__ import annotations

import json
import math
from pathlib import Path

import torch
from matplotlib.figure import Figure
from rich.progress import Progress
from scipy import stats

from service.core.planner import search
from service.runtime.catalog import builtin_names, builtin_object
from service.runtime.planning import select_plans
from service.runtime.problems import build_problem, region
from service.studies.report import Report
from service.wire import PlanRequest

METRICS = ("feasibility", "average", "expected")
LABELS = {"feasibility": "max |Q|", "average": "min avg C", "expected": "min E[C]"}
PAPER_RATIOS = {"feasibility": 3.0, "average": 2.0}


def simulate(request: PlanRequest, objects: list[str], goals_per_object: int | None, progress: bool) -> list[dict]:
    """One row per (object, goal, metric): the expected costs of the metric's best reachable plan."""
    conditions = [(name, g.name) for name in objects for g in builtin_object(name).goals[:goals_per_object]]
    rows = []
    with Progress(disable=not progress, transient=True) as bar:
        task = bar.add_task("simulation study", total=len(conditions))
        for name, goal in conditions:
            problem = build_problem(request.model_copy(update={"object": name, "goals": [goal]}))
            scored = search(problem, region(request.region))
            for metric in METRICS:
                response = select_plans(problem, scored, metric, top_k=1)
                plan = response.plans[0] if response.plans else None
                rows.append(
                    {
                        "object": name,
                        "goal": goal,
                        "metric": metric,
                        "expected_total_cost": plan.expected_total_cost if plan else math.nan,
                        "expected_handover_cost": plan.expected_handover_cost if plan else math.nan,
                        "expected_goal_cost": plan.expected_goal_cost if plan else math.nan,
                        "feasibility": plan.scores.feasibility if plan else math.nan,
                        "average_cost": plan.scores.average_cost if plan else math.nan,
                        "robot_grasp": plan.robot_grasp if plan else "",
                        "likeliest_grasp": plan.grasp_distribution[0].grasp if plan else "",
                        "skipped_unreachable": response.skipped_unreachable,
                    }
                )
            bar.advance(task)
    return rows


def analyse(rows: list[dict]) -> dict:
    """ANOVA over metrics, Tukey's HSD, and baseline / expected ratios (of means and per condition)."""
    groups = {m: [r["expected_total_cost"] for r in rows if r["metric"] == m] for m in METRICS}
    complete = [i for i in range(len(groups["expected"])) if all(not math.isnan(groups[m][i]) for m in METRICS)]
    groups = {m: [groups[m][i] for i in complete] for m in METRICS}
    anova = stats.f_oneway(*groups.values())
    tukey = stats.tukey_hsd(*groups.values())
    pairs = {
        f"{METRICS[i]} vs {METRICS[j]}": float(tukey.pvalue[i, j])
        for i in range(len(METRICS))
        for j in range(i + 1, len(METRICS))
    }
    means = {m: float(torch.tensor(v).mean()) for m, v in groups.items()}
    ratios = {
        baseline: {
            "of_means": means[baseline] / means["expected"],
            "per_condition_mean": float(
                torch.tensor([b / e for b, e in zip(groups[baseline], groups["expected"], strict=True)]).mean()
            ),
        }
        for baseline in ("feasibility", "average")
    }
    return {
        "conditions": len(complete),
        "means": means,
        "anova": {
            "F": float(anova.statistic),
            "p": float(anova.pvalue),
            "df": [len(METRICS) - 1, 3 * len(complete) - 3],
        },
        "tukey_hsd_p": pairs,
        "ratios": ratios,
        "groups": groups,
    }


def _bars(ax, labels: list[str], series: dict[str, list[float]], errors: dict[str, list[float]] | None = None):
    width = 0.8 / len(series)
    positions = torch.arange(len(labels), dtype=torch.float64)
    for i, (metric, values) in enumerate(series.items()):
        ax.bar(
            (positions + (i - 1) * width).tolist(),
            values,
            width=width,
            label=LABELS[metric],
            yerr=errors[metric] if errors else None,
            capsize=2,
        )
    ax.set_xticks(positions.tolist(), labels, fontsize=7, rotation=20, ha="right")
    ax.set_ylabel("expected total cost", fontsize=8)
    ax.legend(fontsize=7)


def run_simulation_study(
    folder: Path,
    request: PlanRequest | None = None,
    objects: list[str] | None = None,
    goals_per_object: int | None = None,
    progress: bool = True,
) -> Path:
    """Write the simulation study's report into `folder`."""
    request = request or PlanRequest(object="mug")
    objects = objects or list(builtin_names())
    parameters = {"request": request.model_dump(mode="json"), "objects": objects, "goals_per_object": goals_per_object}
    report = Report(folder, "Simulation study", parameters)
    rows = simulate(request, objects, goals_per_object, progress)
    result = analyse(rows)
    report.text(
        f"{result['conditions']} (object, goal) conditions x 3 metrics; the dependent measure is the expected total "
        "(handover + goal) cost of each metric's best plan that the PR2 reaches, under the planner's model."
    )
    report.table(rows, "conditions")
    summary = [{"metric": m, "mean_expected_total_cost": result["means"][m]} for m in METRICS]
    report.text("## Means")
    report.table(summary, "means")
    anova = result["anova"]
    report.text(
        "## Statistics",
        f"One-way ANOVA over metrics: F({anova['df'][0]}, {anova['df'][1]}) = {anova['F']:.2f}, p = {anova['p']:.3g}.",
        "Tukey HSD p-values: " + ", ".join(f"{k}: {v:.3g}" for k, v in result["tukey_hsd_p"].items()) + ".",
        "Baseline / expected ratios (ratio of means; mean of per-condition ratios), against the paper's: "
        + "; ".join(
            f"{b}: {r['of_means']:.2f}x, {r['per_condition_mean']:.2f}x (paper ~{PAPER_RATIOS[b]:.0f}x)"
            for b, r in result["ratios"].items()
        )
        + ".",
    )
    # Fig. 4: the mug's goals; Fig. 5: every object, averaged over its goals.
    first = "mug" if "mug" in objects else objects[0]
    figure = Figure(figsize=(9, 3.5))
    by_goal = [r for r in rows if r["object"] == first]
    goals = list(dict.fromkeys(r["goal"] for r in by_goal))
    _bars(
        figure.add_subplot(1, 1, 1),
        goals,
        {m: [r["expected_total_cost"] for r in by_goal if r["metric"] == m] for m in METRICS},
    )
    report.figure(
        figure, "fig4_goals", f"Expected total cost of each metric's plan for each goal of the {first} (Fig. 4)"
    )
    figure = Figure(figsize=(7, 3.5))
    series, errors = {}, {}
    for metric in METRICS:
        values = [
            torch.tensor([r["expected_total_cost"] for r in rows if r["object"] == o and r["metric"] == metric])
            for o in objects
        ]
        series[metric] = [float(v.nanmean()) for v in values]
        errors[metric] = [float(v[~v.isnan()].std()) if (~v.isnan()).sum() > 1 else 0.0 for v in values]
    _bars(figure.add_subplot(1, 1, 1), objects, series, errors)
    report.figure(figure, "fig5_objects", "Expected total cost per object, mean and s.d. over its goals (Fig. 5)")
    (folder / "statistics.json").write_text(json.dumps(result, indent=2))
    report.text("Statistics: [statistics.json](statistics.json)")
    return report.write()
