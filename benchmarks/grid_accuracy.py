"""What the search grids cost in accuracy: the default plan (mug, one goal; or `--object` and `--goal`) at several
human grasp grids, swivel samples and handover orientations, each variant's best plans re-evaluated on a fine
reference grid. Prints JSON.

    .venv/bin/python benchmarks/grid_accuracy.py [--top-k 5] [--object glass --goal table_front_upright]
        [--variants "human 0.04 m / pi/8" ...]

For each variant: its human IK targets, its scoring time (process CPU seconds, one torch thread, so that other
work on the machine does not move it), its best plan's expected cost as the variant computes it and as the
reference grid computes it for the same candidate (`metric_error`), and `regret`, the reference expected cost
of the variant's best plan less the least reference expected cost of any variant's best plan (what the grid
loses in the plan it chooses; the orientation grids are not nested, so the best known plan stands in for the
optimum). `same_top` counts the variant's top plans that are among the default grid's top plans.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time
from typing import Any

import torch

from service.core import planner
from service.runtime.problems import build_problem, region
from service.wire import PlanRequest

BASE: dict[str, Any] = {"object": "mug", "goals": ["shelf_right_upright"]}
REFERENCE: dict[str, Any] = {"human_resolution": {"metres": 0.01, "radians": math.pi / 16}, "swivel_samples": 32}


def human(metres: float, radians: float, **more: Any) -> dict[str, Any]:
    return {"human_resolution": {"metres": metres, "radians": radians}} | more


VARIANTS: dict[str, dict[str, Any]] = {
    "human 0.02 m / pi/8 (the default before 2026-12-19)": human(0.02, math.pi / 8),
    "human 0.04 m / pi/8": human(0.04, math.pi / 8),
    "human 0.02 m / pi/6": human(0.02, math.pi / 6),
    "human 0.02 m / pi/7": human(0.02, math.pi / 7),
    "human 0.04 m / pi/6": human(0.04, math.pi / 6),
    "human 0.04 m / pi/4": human(0.04, math.pi / 4),
    "human 0.04 m / pi/6, 8 swivel samples": human(0.04, math.pi / 6, swivel_samples=8),
    "human 0.04 m / pi/6, 16 orientations": human(0.04, math.pi / 6, region={"orientations": 16}),
    "human 0.04 m / pi/6, 64 orientations": human(0.04, math.pi / 6, region={"orientations": 64}),
    "defaults": {},
    "reference": REFERENCE,
}


def chosen(base: dict[str, Any], body: dict[str, Any], top_k: int) -> dict[str, Any]:
    """Plan `body` on `base`; its best plans as (world_T_object, object_T_tool) with the variant's own expected
    cost."""
    request = PlanRequest.model_validate(base | body | {"top_k": top_k})
    problem = build_problem(request)
    cpu = time.process_time()
    scored = planner.search(problem, region(request.region))
    score_cpu = time.process_time() - cpu
    selection = planner.select(problem, scored, "expected", top_k)
    plans = [
        (scored.poses[r.pose_index], scored.grasps.robot.object_T_grasp[r.robot_grasp_index], r.detail.metrics)
        for r in selection.ranked
    ]
    return {
        "human_grasps": len(scored.grasps.human),
        "orientations": request.region.orientations,
        "swivel_samples": request.swivel_samples,
        "human_ik_targets": scored.poses.shape[0] * len(scored.grasps.human),
        "score_cpu_s": score_cpu,
        "plans": plans,
    }


def reference_expected(reference: Any, world_T_object: torch.Tensor, object_T_tool: torch.Tensor) -> float:
    evaluation = planner.evaluate(reference, world_T_object, object_T_tool)
    assert evaluation.detail is not None, evaluation.reason
    return float(evaluation.detail.metrics.expected[0, 0])


def same_candidate(a: tuple, b: tuple) -> bool:
    return bool(torch.allclose(a[0], b[0]) and torch.allclose(a[1], b[1]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--top-k", type=int, default=5)
    parser.add_argument("--object", default=BASE["object"])
    parser.add_argument("--goal", default=BASE["goals"][0])
    parser.add_argument(
        "--variants", nargs="+", choices=list(VARIANTS), help="a subset (the defaults and the reference always)"
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    base = {"object": args.object, "goals": [args.goal]}
    reference = build_problem(PlanRequest.model_validate(base | REFERENCE))
    names = [name for name in VARIANTS if args.variants is None or name in {*args.variants, "defaults", "reference"}]
    results = {name: chosen(base, VARIANTS[name], args.top_k) for name in names}
    default_plans = results["defaults"]["plans"]
    rechecked_all = {
        name: [reference_expected(reference, pose, tool) for pose, tool, _ in result["plans"]]
        for name, result in results.items()
    }
    best_reference = min(values[0] for values in rechecked_all.values())
    rows = []
    for name, result in results.items():
        own = [float(metrics.expected[0, 0]) for _, _, metrics in result["plans"]]
        rechecked = rechecked_all[name]
        errors = [abs(a - b) / b for a, b in zip(own, rechecked, strict=True)]
        rows.append(
            {"variant": name}
            | {k: v for k, v in result.items() if k != "plans"}
            | {
                "best_expected_own": own[0],
                "best_expected_reference": rechecked[0],
                "metric_error_best": errors[0],
                "metric_error_median_top": statistics.median(errors),
                "regret": rechecked[0] - best_reference,
                "regret_relative": (rechecked[0] - best_reference) / best_reference,
                "same_top_as_defaults": sum(any(same_candidate(p, d) for d in default_plans) for p in result["plans"]),
            }
        )
    print(
        json.dumps(
            {
                "benchmark": "grid_accuracy",
                "request": base,
                "top_k": args.top_k,
                "reference": REFERENCE,
                "variants": rows,
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
