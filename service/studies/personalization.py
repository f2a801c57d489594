"""The personalisation study: does planning for a person's fitted model beat planning for the nominal one?

Simulated people whose lambda, cost weights w and rest configuration q* differ from the nominal model (`RANGES`)
take handovers of random candidates (random handover poses of the request's region and random robot grasps that
leave them a configuration), choosing by the Boltzmann model with their own parameters. For n = 0, 1, 2, 5, 10, 20
observed handovers (the first n of each person's 20; by grasp only, and by grasp with joint angles), the person's
model is fitted (`service.runtime.fitting.run_fit`), the request is planned for the fitted model, and the plan is
evaluated under the person's true model: its expected total cost, beside the plan for the nominal model (n = 0
fits the prior, which is the nominal model) and the plan for the true model (the best the planner can do for the
person). Each condition (person, observation kind, n) is one call of `run_condition`.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import torch
from matplotlib.figure import Figure
from rich.progress import Progress

from service.core.costs import PAPER_SCALE
from service.core.fit import PersonModel, draw_choices, offered, stack
from service.core.planner import discretise_grasps
from service.runtime.fitting import run_fit, wire_model
from service.runtime.planning import run_evaluate, run_plan
from service.runtime.poses import matrix_to_pose
from service.runtime.problems import build_problem, region
from service.studies.report import Report
from service.studies.streams import stream_seed
from service.wire import EvaluateRequest, PlanRequest, RegionSpec
from service.wire.fit import FitRequest, ObservedHandover, personalised
from service.wire.fit import PersonModel as WirePersonModel

SIZES = (0, 1, 2, 5, 10, 20)
KINDS = ("grasp", "grasp+joints")
# The people: lambda log-uniform on [3, 30]; each weight x exp(U[-0.7, 0.7]), renormalised to the nominal sum (the
# fit identifies w up to scale); each rest angle + U[-0.3, 0.3] rad, within the joint limits (0.05 rad inside).
RATIONALITY_RANGE = (3.0, 30.0)
LOG_WEIGHT_FACTOR = 0.7
REST_SHIFT_RAD = 0.3
RANGES = {"rationality": RATIONALITY_RANGE, "log_weight_factor": LOG_WEIGHT_FACTOR, "rest_shift_rad": REST_SHIFT_RAD}


@dataclass(frozen=True)
class SimulatedPerson:
    """A person's true model and the handovers they took (20, in order)."""

    model: WirePersonModel
    observations: tuple[ObservedHandover, ...]


def draw_model(nominal: PersonModel, limits: torch.Tensor, generator: torch.Generator) -> PersonModel:
    """One person's true model, from `RANGES`."""
    low, high = RATIONALITY_RANGE
    u = torch.rand(15, generator=generator, dtype=torch.float64)
    lam = math.exp(math.log(low) + (math.log(high) - math.log(low)) * float(u[0]))
    weights = nominal.weights * torch.exp(LOG_WEIGHT_FACTOR * (2 * u[1:8] - 1))
    rest = nominal.rest + REST_SHIFT_RAD * (2 * u[8:] - 1)
    rest = torch.maximum(torch.minimum(rest, limits[:, 1] - 0.05), limits[:, 0] + 0.05)
    return PersonModel(lam, weights * (nominal.weights.sum() / weights.sum()), rest)


def people(request: PlanRequest, count: int, handovers: int = max(SIZES)) -> list[SimulatedPerson]:
    """`count` people drawn with the request's seed, each with `handovers` observed handovers of random
    candidates (with their joint angles; the grasp-only condition drops them); person k's model and draws from a
    stream of its own (`stream_seed(seed, k)`)."""
    problem = build_problem(request)
    grasps = discretise_grasps(problem)
    poses = region(request.region).poses(problem.person)
    arm = problem.person.arm
    nominal = PersonModel(request.rationality, arm.weights, arm.rest)
    crowd = []
    for k in range(count):
        generator = torch.Generator().manual_seed(stream_seed(request.seed, k))
        model = draw_model(nominal, arm.joint_limits.to(torch.float64), generator)
        draws = 4 * handovers  # candidates that leave no configuration are drawn again
        p = torch.randint(poses.shape[0], (draws,), generator=generator)
        r = torch.randint(len(grasps.robot), (draws,), generator=generator)
        offers = offered(problem, poses[p], grasps.robot.object_T_grasp[r])
        kept = [i for i, offer in enumerate(offers) if offer.q.shape[0] > 0][:handovers]
        nothing = [torch.zeros(offers[i].q.shape[0], dtype=torch.bool) for i in kept]
        data = stack([offers[i].q for i in kept], nothing, [None] * len(kept))
        chosen = draw_choices(data, model, PAPER_SCALE, generator).tolist()
        observations = tuple(
            ObservedHandover(
                object=request.object,
                world_T_object=matrix_to_pose(poses[p[i]]).model_dump(),
                object_T_tool=matrix_to_pose(grasps.robot.object_T_grasp[r[i]]).model_dump(),
                person=request.person,
                grasp=offers[i].names[int(offers[i].tsr_index[c])],
                q=offers[i].q[c].tolist(),
            )
            for i, c in zip(kept, chosen, strict=True)
        )
        crowd.append(SimulatedPerson(wire_model(model), observations))
    return crowd


def true_cost(request: PlanRequest, truth: WirePersonModel, planned_for: WirePersonModel) -> float:
    """The person's expected total cost, under their true model, of the best plan for `planned_for`."""
    response = run_plan(personalised(request, planned_for).model_copy(update={"top_k": 1}))
    if not response.plans:
        return math.nan
    plan = response.plans[0]
    values = personalised(request, truth).model_dump(exclude={"metric", "region", "top_k"})
    evaluation = run_evaluate(
        EvaluateRequest.model_validate(
            {
                **values,
                "world_T_object": plan.world_T_object.model_dump(),
                "object_T_tool": plan.object_T_tool.model_dump(),
            }
        )
    )
    return evaluation.plan.expected_total_cost if evaluation.plan is not None else math.nan


def recovery(fitted: WirePersonModel, truth: WirePersonModel) -> dict[str, float]:
    """|log lambda ratio|, RMS log ratio of the weights, RMS rest error (radians)."""
    w, v = torch.tensor(fitted.weights), torch.tensor(truth.weights)
    q, p = torch.tensor(fitted.rest), torch.tensor(truth.rest)
    return {
        "lambda_log_error": abs(math.log(fitted.rationality / truth.rationality)),
        "weights_log_rms": float((w / v).log().square().mean().sqrt()),
        "rest_rms_rad": float((q - p).square().mean().sqrt()),
    }


def run_condition(request: PlanRequest, person: SimulatedPerson, kind: str, n: int) -> dict:
    """One condition: fit the first `n` handovers (joint angles dropped for `grasp`), plan for the fit, and the
    person's true expected total cost of that plan, with the recovery errors and the fit's standard errors."""
    observations = [o if kind == "grasp+joints" else o.model_copy(update={"q": None}) for o in person.observations[:n]]
    fitted = run_fit(
        FitRequest(
            observations=observations,
            human_resolution=request.human_resolution,
            swivel_samples=request.swivel_samples,
            clearance=request.clearance,
        )
    )
    return {
        "kind": kind,
        "n": n,
        "expected_total_cost": true_cost(request, person.model, fitted.model),
        **recovery(fitted.model, person.model),
        "lambda": fitted.model.rationality,
        "lambda_se": fitted.standard_errors.rationality,
        "true_lambda": person.model.rationality,
        "fit_s": fitted.timings_s["total"],
    }


def summarise(rows: list[dict]) -> list[dict]:
    """Per (kind, n): means over people of the true cost, its excess over the plan for the true model, the
    improvement over the nominal plan (n = 0), and the recovery errors, with 95 % confidence half-widths."""
    summary = []
    for kind in KINDS:
        for n in sorted({r["n"] for r in rows}):
            group = [r for r in rows if r["kind"] == kind and r["n"] == n]
            if not group:
                continue

            def mean_ci(key: str, chosen: list[dict] = group) -> tuple[float, float]:
                values = torch.tensor([r[key] for r in chosen], dtype=torch.float64)
                values = values[~values.isnan()]
                spread = float(values.std()) if values.numel() > 1 else 0.0
                return float(values.mean()), 1.96 * spread / math.sqrt(max(values.numel(), 1))

            excess, excess_ci = mean_ci("excess_over_oracle")
            gain, gain_ci = mean_ci("gain_over_nominal")
            summary.append(
                {
                    "kind": kind,
                    "n": n,
                    "people": len(group),
                    "true_cost": mean_ci("expected_total_cost")[0],
                    "excess_over_oracle": excess,
                    "excess_ci95": excess_ci,
                    "gain_over_nominal": gain,
                    "gain_ci95": gain_ci,
                    "lambda_log_error": mean_ci("lambda_log_error")[0],
                    "weights_log_rms": mean_ci("weights_log_rms")[0],
                    "rest_rms_rad": mean_ci("rest_rms_rad")[0],
                }
            )
    return summary


def run_personalization_study(
    folder: Path,
    request: PlanRequest | None = None,
    count: int = 4,
    sizes: tuple[int, ...] = SIZES,
    progress: bool = True,
) -> Path:
    """Write the personalisation study's report into `folder`: `count` people, every observation kind, each
    number of observed handovers in `sizes` (0 first: the nominal model)."""
    request = request or PlanRequest(object="mug", goals=["shelf_right_upright"], region=RegionSpec(orientations=8))
    parameters = {
        "request": request.model_dump(mode="json"),
        "people": count,
        "sizes": list(sizes),
        "kinds": list(KINDS),
        "ranges": RANGES,
    }
    report = Report(folder, "Personalisation study", parameters)
    crowd = people(request, count, max(sizes))
    rows = []
    with Progress(disable=not progress, transient=True) as bar:
        task = bar.add_task("personalisation study", total=count * (1 + len(KINDS) * len(sizes)))
        for index, person in enumerate(crowd):
            oracle = true_cost(request, person.model, person.model)
            bar.advance(task)
            nominal = None
            for kind in KINDS:
                for n in sizes:
                    row = run_condition(request, person, kind, n)
                    nominal = row["expected_total_cost"] if n == 0 else nominal
                    row.update(
                        person=index,
                        oracle_cost=oracle,
                        excess_over_oracle=row["expected_total_cost"] - oracle,
                        gain_over_nominal=(nominal or math.nan) - row["expected_total_cost"],
                    )
                    rows.append(row)
                    bar.advance(task)
    summary = summarise(rows)
    report.text(
        f"{count} simulated people (lambda log-uniform on {RATIONALITY_RANGE}, weights x exp(U[-0.7, 0.7]) "
        "renormalised, rest + U[-0.3, 0.3] rad), each offered 20 random candidates; for each number n of observed "
        "handovers the person's model is fitted (MAP, the nominal model as the prior), the request planned for the "
        "fit, and the plan's expected total cost evaluated under the person's true model. `excess_over_oracle`: "
        "above the plan for the true model; `gain_over_nominal`: below the plan for the nominal model (n = 0); "
        "95 % confidence half-widths over people."
    )
    report.table(summary, "summary")
    report.table(rows, "conditions", show=False)
    _figures(report, summary)
    (folder / "summary.json").write_text(json.dumps(summary, indent=2))
    return report.write()


def _figures(report: Report, summary: list[dict]) -> None:
    figure = Figure(figsize=(6.5, 3.6), layout="constrained")
    ax = figure.add_subplot(1, 1, 1)
    for kind in KINDS:
        group = [s for s in summary if s["kind"] == kind]
        n = [s["n"] for s in group]
        mean = torch.tensor([s["excess_over_oracle"] for s in group])
        ci = torch.tensor([s["excess_ci95"] for s in group])
        ax.plot(n, mean.tolist(), marker="o", label=f"observed: {kind}")
        ax.fill_between(n, (mean - ci).tolist(), (mean + ci).tolist(), alpha=0.2)
    ax.axhline(0.0, color="grey", linewidth=0.8)
    ax.set_xlabel("observed handovers n (n = 0: the nominal model)", fontsize=8)
    ax.set_ylabel("true expected total cost above the\nplan for the true model", fontsize=8)
    ax.legend(fontsize=7)
    report.figure(figure, "learning_curve", "Excess true cost of the plan for the fitted model, mean and 95 % CI")
    figure = Figure(figsize=(9, 3.0), layout="constrained")
    for i, (key, label) in enumerate(
        (
            ("lambda_log_error", "|log lambda error|"),
            ("weights_log_rms", "RMS log w error"),
            ("rest_rms_rad", "RMS q* error (rad)"),
        )
    ):
        ax = figure.add_subplot(1, 3, i + 1)
        for kind in KINDS:
            group = [s for s in summary if s["kind"] == kind]
            ax.plot([s["n"] for s in group], [s[key] for s in group], marker="o", label=kind)
        ax.set_xlabel("observed handovers n", fontsize=8)
        ax.set_ylabel(label, fontsize=8)
        ax.legend(fontsize=7)
    report.figure(figure, "recovery", "Parameter recovery error against the number of observed handovers (mean)")
