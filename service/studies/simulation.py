"""The simulation study (paper section 5): 3 metrics x 4 objects x 5 goals, the expected total cost of each
metric's plan, a one-way ANOVA over metrics with Tukey's HSD as the paper ran them, and beside them the paired
analysis the design calls for (each object and goal is planned under every metric): Friedman's test over the
three metrics, and per baseline a paired t-test and a Wilcoxon signed-rank test against min E[C]. The average-cost
baseline is `average` (per-stage averages summed, eq. 4 with lambda = 0); the pooled reading (`average_pooled`)
is planned too and reported beside it."""

from __future__ import annotations

import json
import math
from pathlib import Path

import torch
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from scipy import stats

from service.batch.engine import Engine
from service.core.planner import search
from service.runtime.catalog import builtin_names, builtin_object
from service.runtime.planning import select_plans
from service.runtime.problems import build_problem, region
from service.studies.report import Report
from service.wire import PlanRequest

METRICS = ("feasibility", "average", "expected")  # the paper's three, in its analysis
PLANNED = (*METRICS, "average_pooled")  # and the other reading of the average-cost baseline, reported beside
LABELS = {
    "feasibility": "max |Q|",
    "average": "min avg C",
    "expected": "min E[C]",
    "average_pooled": "min avg C (pooled)",
}
BASELINES = ("feasibility", "average", "average_pooled")
PAPER_RATIOS = {"feasibility": 3.0, "average": 2.0, "average_pooled": 2.0}


def condition(task: tuple[PlanRequest, str, str]) -> list[dict]:
    """One condition, (request, object, goal): a row per planned metric with the costs of its best reachable
    plan."""
    request, name, goal = task
    problem = build_problem(request.model_copy(update={"object": name, "goals": [goal]}))
    scored = search(problem, region(request.region))
    rows = []
    for metric in PLANNED:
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
    return rows


def simulate(
    request: PlanRequest, objects: list[str], goals_per_object: int | None, engine: Engine, progress: bool
) -> list[dict]:
    """One row per (object, goal, metric), in that order: each condition a task of `engine`."""
    tasks = [(request, name, g.name) for name in objects for g in builtin_object(name).goals[:goals_per_object]]
    return [row for rows in engine.map(condition, tasks, "simulation study", progress) for row in rows]


def analyse(rows: list[dict]) -> dict:
    """ANOVA over the three metrics and Tukey's HSD (the paper's analysis); Friedman's test and, per baseline,
    paired t and Wilcoxon signed-rank tests against min E[C] over the conditions; baseline / expected ratios (of
    means and per condition). Conditions where any metric has no plan are left out."""
    groups = {m: [r["expected_total_cost"] for r in rows if r["metric"] == m] for m in PLANNED}
    complete = [i for i in range(len(groups["expected"])) if all(not math.isnan(groups[m][i]) for m in PLANNED)]
    groups = {m: [groups[m][i] for i in complete] for m in PLANNED}
    paper = [groups[m] for m in METRICS]
    anova = stats.f_oneway(*paper)
    tukey = stats.tukey_hsd(*paper)
    pairs = {
        f"{METRICS[i]} vs {METRICS[j]}": float(tukey.pvalue[i, j])
        for i in range(len(METRICS))
        for j in range(i + 1, len(METRICS))
    }
    friedman = stats.friedmanchisquare(*paper)
    paired = {}
    for baseline in BASELINES:
        t = stats.ttest_rel(groups[baseline], groups["expected"], alternative="greater")
        wilcoxon = stats.wilcoxon(groups[baseline], groups["expected"], alternative="greater")
        paired[baseline] = {
            "t": float(t.statistic),
            "df": len(complete) - 1,
            "t_p_one_sided": float(t.pvalue),
            "wilcoxon_W": float(wilcoxon.statistic),
            "wilcoxon_p_one_sided": float(wilcoxon.pvalue),
            "expected_lower_in": sum(b > e for b, e in zip(groups[baseline], groups["expected"], strict=True)),
        }
    means = {m: float(torch.tensor(v).mean()) for m, v in groups.items()}
    ratios = {
        baseline: {
            "of_means": means[baseline] / means["expected"],
            "per_condition_mean": float(
                torch.tensor([b / e for b, e in zip(groups[baseline], groups["expected"], strict=True)]).mean()
            ),
        }
        for baseline in BASELINES
    }
    return {
        "conditions": len(complete),
        "means": means,
        "anova": {
            "F": float(anova.statistic),
            "p": float(anova.pvalue),
            "df": [len(METRICS) - 1, len(METRICS) * len(complete) - len(METRICS)],
        },
        "tukey_hsd_p": pairs,
        "friedman": {"chi2": float(friedman.statistic), "df": len(METRICS) - 1, "p": float(friedman.pvalue)},
        "paired_vs_expected": paired,
        "ratios": ratios,
        "groups": groups,
    }


def _bars(ax, labels: list[str], series: dict[str, list[float]], errors: dict[str, list[float]] | None = None):
    """Grouped bars, one colour per metric; with `errors`, error bars and a legend entry saying what they are."""
    width = 0.8 / len(series)
    positions = torch.arange(len(labels), dtype=torch.float64)
    for i, (metric, values) in enumerate(series.items()):
        offset = (i - (len(series) - 1) / 2) * width
        ax.bar(
            (positions + offset).tolist(),
            values,
            width=width,
            label=LABELS[metric],
            yerr=errors[metric] if errors else None,
            capsize=2,
            error_kw={"elinewidth": 1, "ecolor": "black"},
        )
    ax.set_xticks(positions.tolist(), labels, fontsize=8, rotation=25, ha="right")
    ax.set_ylabel("expected total cost (handover + goal)", fontsize=8)
    ax.tick_params(axis="y", labelsize=8)
    handles, names = ax.get_legend_handles_labels()
    if errors:
        handles.append(Line2D([], [], color="black", marker="|", markersize=10, markeredgewidth=1, linestyle="none"))
        names.append("error bar: s.d. over the object's goals")
    ax.legend(handles, names, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)


def run_simulation_study(
    folder: Path,
    request: PlanRequest | None = None,
    objects: list[str] | None = None,
    goals_per_object: int | None = None,
    progress: bool = True,
    engine: Engine | None = None,
) -> Path:
    """Write the simulation study's report into `folder`; its conditions run on `engine` (default: local
    processes on every core)."""
    request = request or PlanRequest(object="mug")
    objects = objects or list(builtin_names())
    parameters = {"request": request.model_dump(mode="json"), "objects": objects, "goals_per_object": goals_per_object}
    report = Report(folder, "Simulation study", parameters)
    rows = simulate(request, objects, goals_per_object, engine or Engine(), progress)
    result = analyse(rows)
    report.text(
        f"{result['conditions']} (object, goal) conditions x 3 metrics (and the pooled reading of the average-cost "
        "baseline beside them); the dependent measure is the expected total (handover + goal) cost of each metric's "
        "best plan that the PR2 reaches, under the planner's model."
    )
    report.table(rows, "conditions")
    summary = [{"metric": m, "mean_expected_total_cost": result["means"][m]} for m in PLANNED]
    report.text("## Means")
    report.table(summary, "means")
    anova, friedman = result["anova"], result["friedman"]
    report.text(
        "## Statistics",
        f"One-way ANOVA over the three metrics (the paper's analysis): F({anova['df'][0]}, {anova['df'][1]}) = "
        f"{anova['F']:.2f}, p = {anova['p']:.3g}. Tukey HSD p-values: "
        + ", ".join(f"{k}: {v:.3g}" for k, v in result["tukey_hsd_p"].items())
        + ".",
        f"Paired (each condition planned under every metric): Friedman chi2({friedman['df']}) = "
        f"{friedman['chi2']:.2f}, p = {friedman['p']:.3g}; against min E[C], one-sided: "
        + "; ".join(
            f"{b}: t({r['df']}) = {r['t']:.2f}, p = {r['t_p_one_sided']:.3g}, Wilcoxon W = {r['wilcoxon_W']:.0f}, "
            f"p = {r['wilcoxon_p_one_sided']:.3g}, min E[C] lower in {r['expected_lower_in']}"
            for b, r in result["paired_vs_expected"].items()
        )
        + ".",
        "Baseline / expected ratios (ratio of means; mean of per-condition ratios), against the paper's: "
        + "; ".join(
            f"{b}: {r['of_means']:.2f}x, {r['per_condition_mean']:.2f}x (paper ~{PAPER_RATIOS[b]:.0f}x)"
            for b, r in result["ratios"].items()
        )
        + ".",
    )
    # Fig. 4: the mug's goals; Fig. 5: every object, averaged over its goals (the paper's three metrics).
    first = "mug" if "mug" in objects else objects[0]
    figure = Figure(figsize=(9, 3.8), layout="constrained")
    by_goal = [r for r in rows if r["object"] == first]
    goals = list(dict.fromkeys(r["goal"] for r in by_goal))
    ax = figure.add_subplot(1, 1, 1)
    _bars(ax, goals, {m: [r["expected_total_cost"] for r in by_goal if r["metric"] == m] for m in METRICS})
    ax.set_xlabel(f"goal of the {first}", fontsize=8)
    report.figure(
        figure, "fig4_goals", f"Expected total cost of each metric's plan for each goal of the {first} (Fig. 4)"
    )
    figure = Figure(figsize=(8, 3.8), layout="constrained")
    series, errors = {}, {}
    for metric in METRICS:
        values = [
            torch.tensor([r["expected_total_cost"] for r in rows if r["object"] == o and r["metric"] == metric])
            for o in objects
        ]
        series[metric] = [float(v.nanmean()) for v in values]
        errors[metric] = [float(v[~v.isnan()].std()) if (~v.isnan()).sum() > 1 else 0.0 for v in values]
    ax = figure.add_subplot(1, 1, 1)
    _bars(ax, objects, series, errors)
    ax.set_xlabel("object", fontsize=8)
    report.figure(figure, "fig5_objects", "Expected total cost per object, mean and s.d. over its goals (Fig. 5)")
    (folder / "statistics.json").write_text(json.dumps(result, indent=2))
    report.text("Statistics: [statistics.json](statistics.json)")
    return report.write()
