"""Plain-text tables of the CLI (pure: wire models in, text out)."""

from __future__ import annotations

from collections.abc import Sequence

from service.wire import ObjectSummary, PlanResponse
from service.wire.fit import FitResponse


def table(headers: Sequence[str], rows: Sequence[Sequence[str]], right: Sequence[bool]) -> str:
    """Columns padded to their widest cell, right-aligned where `right` says so."""
    widths = [max(len(str(cell)) for cell in column) for column in zip(headers, *rows, strict=True)]

    def line(cells: Sequence[str]) -> str:
        padded = (c.rjust(w) if r else c.ljust(w) for c, w, r in zip(cells, widths, right, strict=True))
        return "  ".join(padded).rstrip()

    return "\n".join([line(headers), line(["-" * w for w in widths]), *(line(row) for row in rows)])


def plan_table(response: PlanResponse, goals: Sequence[str]) -> str:
    """A summary line of the search, then one row per ranked plan (or the reason there is none)."""
    summary = (
        f"{response.object} -> {', '.join(goals) or 'no goal'}, ranked by {response.metric} cost: "
        f"{response.candidates:,} candidates ({response.handover_poses:,} handover poses x "
        f"{response.robot_grasps:,} robot grasps, {response.human_grasps:,} human grasps), "
        f"{response.available_candidates:,} leave the person a grasp, {response.checked_for_reach:,} checked for "
        f"reach, {response.timings_s['total']:.2f} s"
    )
    if not response.plans:
        return f"{summary}\nno plan: {response.reason}"
    headers = ["rank", "robot grasp", "handover x y z (m)", "expected", "average", "feasible", "likely human grasp"]
    rows = []
    for p in response.plans:
        position = p.world_T_object.position
        likely = p.grasp_distribution[0]
        rows.append(
            [
                str(p.rank),
                p.robot_grasp if p.robot_grasp_index is None else f"{p.robot_grasp} #{p.robot_grasp_index}",
                f"{position.x:5.2f} {position.y:5.2f} {position.z:5.2f}",
                f"{p.scores.expected_cost:.3f}",
                f"{p.scores.average_cost:.3f}",
                f"{p.scores.feasibility:,.0f}",
                f"{likely.grasp} (P {likely.probability:.2f})",
            ]
        )
    right = [True, False, True, True, True, True, False]
    return f"{summary}\n\n{table(headers, rows, right)}"


def objects_table(summaries: Sequence[ObjectSummary]) -> str:
    rows = [[s.name, str(len(s.goals)), s.description] for s in summaries]
    return table(["object", "goals", "description"], rows, [False, True, False])


def fit_table(response: FitResponse) -> str:
    """A summary line of the fit, one row per parameter (value and standard error), then the warnings."""
    summary = (
        f"{response.observations} observation(s), log-likelihood {response.log_likelihood:.3f}, "
        f"{'converged' if response.converged else 'not converged'}, {response.timings_s['total']:.2f} s"
    )
    model, errors = response.model, response.standard_errors
    rows = [["lambda", f"{model.rationality:.3f}", f"{errors.rationality:.3f}"]]
    for name, values, spreads in (("w", model.weights, errors.weights), ("q*", model.rest, errors.rest)):
        rows += [[f"{name}[{i}]", f"{v:.3f}", f"{e:.3f}"] for i, (v, e) in enumerate(zip(values, spreads, strict=True))]
    warnings = [f"warning: {w}" for w in response.warnings]
    return "\n".join([summary, "", table(["parameter", "value", "s.e."], rows, [False, True, True]), *warnings])
