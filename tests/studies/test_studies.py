"""Small versions of each study: the report's structure, determinism, and the direction of the results."""

import csv
import json
import math

import pytest
from typer.testing import CliRunner

from service.batch.engine import Engine
from service.cli.studies import study_app
from service.core.problem import Problem
from service.runtime.catalog import builtin_object
from service.studies.case import run_case_studies
from service.studies.simulation import run_simulation_study
from service.studies.users import cronbach_alpha, run_user_study
from service.wire import PlanRequest

SMALL = PlanRequest.model_validate(
    {
        "object": "mug",
        "region": {"counts": [2, 2, 2], "orientations": 12},
        "human_resolution": {"metres": 0.04, "radians": 0.8},
        "robot_resolution": {"metres": 0.04, "radians": 0.8},
    }
)


HERE = Engine(processes=1)  # the studies' tasks in this process (tests/cli/test_batch_ray.py runs them elsewhere)


def read_csv(path):
    with path.open() as handle:
        return list(csv.DictReader(handle))


def test_case_studies_draw_each_metric_and_expected_cost_is_lowest(tmp_path):
    report = run_case_studies(tmp_path, SMALL, goal="rack_front_upside_down", engine=HERE)
    files = {p.name for p in tmp_path.iterdir()}
    assert {"report.md", "case_no_goal.png", "case_with_goal.png", "case_no_goal.csv", "case_with_goal.csv"} <= files
    assert "## Parameters" in report.read_text()
    for name in ("case_no_goal.csv", "case_with_goal.csv"):
        rows = {r["metric"]: float(r["expected_total"]) for r in read_csv(tmp_path / name)}
        assert set(rows) == {"feasibility", "average", "expected"}
        assert rows["expected"] <= min(rows.values()) + 1e-9


def test_simulation_study_is_deterministic_and_expected_cost_beats_the_baselines(tmp_path):
    first, second = tmp_path / "a", tmp_path / "b"
    for folder in (first, second):
        run_simulation_study(folder, SMALL, objects=["mug", "plate"], goals_per_object=2, progress=False, engine=HERE)
    assert (first / "conditions.csv").read_text() == (second / "conditions.csv").read_text()
    rows = read_csv(first / "conditions.csv")
    assert len(rows) == 2 * 2 * 4  # the paper's three metrics and the pooled average beside them
    statistics = json.loads((first / "statistics.json").read_text())
    assert statistics["conditions"] == 4 and 0 <= statistics["anova"]["p"] <= 1
    assert set(statistics["tukey_hsd_p"]) == {
        "feasibility vs average",
        "feasibility vs expected",
        "average vs expected",
    }
    for baseline in ("feasibility", "average", "average_pooled"):
        assert statistics["ratios"][baseline]["of_means"] >= 1.0
        # The paired t statistic, recomputed from the per-condition costs.
        groups = statistics["groups"]
        differences = [b - e for b, e in zip(groups[baseline], groups["expected"], strict=True)]
        n = len(differences)
        mean = sum(differences) / n
        sd = math.sqrt(sum((d - mean) ** 2 for d in differences) / (n - 1))
        paired = statistics["paired_vs_expected"][baseline]
        if sd > 0:
            assert paired["t"] == pytest.approx(mean / (sd / math.sqrt(n)), rel=1e-9)
        assert paired["expected_lower_in"] == sum(d > 0 for d in differences)
    assert 0 <= statistics["friedman"]["p"] <= 1 and statistics["friedman"]["df"] == 2
    for png in ("fig4_goals.png", "fig5_objects.png"):
        assert (first / png).stat().st_size > 1000


def test_user_study_reports_the_four_measures_and_favours_expected_cost(tmp_path):
    run_user_study(tmp_path, SMALL.model_copy(update={"seed": 1}), people=4, goals=3, progress=False, engine=HERE)
    text = (tmp_path / "report.md").read_text()
    assert "Table 2" in text and "Table 3" in text and "Cronbach's alpha" in text
    for knowledge in ("myopic", "aware"):
        table = read_csv(tmp_path / f"measures_{knowledge}.csv")
        assert [r["measure"] for r in table] == ["OM1", "OM2", "OM3", "OM4"]
        # Influencing the person's grasp lowers the goal cost of the grasps they take (OM1, the paper's H1/H2).
        assert float(table[0]["min E[C]"]) <= float(table[0]["min Q"])
    choices = read_csv(tmp_path / "choices.csv")
    assert {r["knowledge"] for r in choices} == {"myopic", "aware"} and len({r["person"] for r in choices}) == 4


def test_cronbach_alpha_of_identical_items_is_one_and_of_unrelated_items_near_zero():
    import torch

    base = torch.arange(10, dtype=torch.float64)
    assert cronbach_alpha(torch.stack([base] * 4, 1)) == pytest.approx(1.0)
    generator = torch.Generator().manual_seed(0)
    assert abs(cronbach_alpha(torch.randn(2000, 4, generator=generator, dtype=torch.float64))) < 0.1


def test_study_command_line_writes_a_report(tmp_path):
    """On its default engine: a local process per core (the case studies' figures drawn in the workers)."""
    result = CliRunner().invoke(
        study_app, ["case", "--out", str(tmp_path), "--orientations", "12", "--resolution", "0.04", "0.8"]
    )
    assert result.exit_code == 0, result.output
    assert (tmp_path / "report.md").exists()
    for png in ("case_no_goal.png", "case_with_goal.png"):
        assert (tmp_path / png).read_bytes().startswith(b"\x89PNG")


def test_the_requests_settings_reach_every_condition_of_every_study(tmp_path, monkeypatch):
    """Every problem any study builds (the planner's and each simulated person's) keeps the request's search
    and scene settings; only the person's model differs where a study simulates other people."""
    request = SMALL.model_copy(
        update={
            "swivel_samples": 7,
            "clearance": 0.02,
            "regrasp_penalty": 2.5,
            "robot_resolution": SMALL.robot_resolution.model_copy(update={"metres": 0.05, "radians": 0.9}),
            "robot": SMALL.robot.model_copy(update={"torso": 0.25}),
            "seed": 3,
        }
    )
    built: list[Problem] = []
    check = Problem.__post_init__
    monkeypatch.setattr(Problem, "__post_init__", lambda self: (built.append(self), check(self))[1])
    run_case_studies(tmp_path / "case", request, goal="rack_front_upside_down", engine=HERE)
    run_simulation_study(
        tmp_path / "simulation", request, objects=["mug", "plate"], goals_per_object=2, progress=False, engine=HERE
    )
    run_user_study(tmp_path / "users", request, people=2, goals=2, progress=False, engine=HERE)
    expected = {
        "swivel_samples": 7,
        "clearance": 0.02,
        "regrasp_penalty": 2.5,
        "human_resolution": (0.04, 0.8),
        "robot_resolution": (0.05, 0.9),
    }
    for problem in built:
        assert {name: getattr(problem, name) for name in expected} == expected
        assert problem.robot.torso == 0.25 and problem.robot.x == request.robot.x
    conditions = {(p.obj.name, p.goal_names) for p in built}
    mug, plate = builtin_object("mug"), builtin_object("plate")
    wanted = {("mug", ()), ("mug", ("rack_front_upside_down",))}
    wanted |= {(o.name, (g.name,)) for o in (mug, plate) for g in o.goals[:2]}
    wanted |= {("mug", (g.name,)) for g in mug.user_study_goals[:2]}
    assert wanted <= conditions
    simulated = [p for p in built if p.rationality != request.rationality]
    assert len(simulated) >= 2 * 2  # each simulated person at each user-study goal
