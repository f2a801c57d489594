"""The personalisation study: plans for the fitted model against plans for the nominal and the true model, for
the simulated person, and the report's structure."""

from __future__ import annotations

import json
import math

from service.studies.personalization import KINDS, people, run_condition, run_personalization_study, true_cost
from service.wire import PlanRequest

SMALL = PlanRequest.model_validate(
    {
        "object": "mug",
        "goals": ["shelf_right_upright"],
        "region": {"counts": [2, 2, 2], "orientations": 12},
        "human_resolution": {"metres": 0.04, "radians": 0.8},
        "robot_resolution": {"metres": 0.04, "radians": 0.8},
    }
)


def test_plans_for_the_fitted_model_are_at_least_as_good_for_the_person_as_plans_for_the_nominal_one():
    """Three simulated people, 20 observed handovers with joint angles each: under each person's true model, the
    plan for the true model is the best (no plan beats it), and plans for the fitted models cost the people no
    more on average than plans for the nominal model."""
    fitted, nominal = [], []
    for person in people(SMALL, 3):
        best = true_cost(SMALL, person.model, person.model)
        fitted.append(run_condition(SMALL, person, "grasp+joints", 20)["expected_total_cost"])
        nominal.append(run_condition(SMALL, person, "grasp+joints", 0)["expected_total_cost"])
        assert best <= fitted[-1] + 1e-6 and best <= nominal[-1] + 1e-6
    assert sum(fitted) <= sum(nominal) + 1e-9
    assert all(math.isfinite(c) for c in fitted + nominal)


def test_the_report_has_every_condition_the_learning_curve_and_the_recovery(tmp_path):
    report = run_personalization_study(tmp_path, SMALL, count=2, sizes=(0, 3), progress=False)
    files = {p.name for p in tmp_path.iterdir()}
    assert {"report.md", "summary.csv", "conditions.csv", "learning_curve.png", "recovery.png"} <= files
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert [(s["kind"], s["n"]) for s in summary] == [(k, n) for k in KINDS for n in (0, 3)]
    assert all(s["people"] == 2 for s in summary)
    assert all(s["gain_over_nominal"] == 0.0 for s in summary if s["n"] == 0)
    assert all(s["excess_over_oracle"] >= -1e-6 for s in summary)
    assert "## Parameters" in report.read_text()


def test_each_simulated_person_is_the_same_whatever_the_grid_and_the_crowd():
    """Person k's true model comes from a stream of its own: neither the grasp grid (how many draws the earlier
    people's choices took) nor how many people are drawn changes it; another seed does."""
    finer = SMALL.model_copy(update={"human_resolution": SMALL.human_resolution.model_copy(update={"radians": 0.5})})
    models = [person.model for person in people(SMALL, 3)]
    assert [person.model for person in people(finer, 3)] == models
    assert [person.model for person in people(SMALL, 2)] == models[:2]
    assert people(SMALL.model_copy(update={"seed": 1}), 1)[0].model != models[0]
