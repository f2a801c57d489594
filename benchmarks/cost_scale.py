"""The cost scale's derivation (docs/studies.md#cost-units) rerun on this tree: the user study at scale 1 (the
weighted distance in radians, the regrasp penalty 3), its 8 lambda = 0 cells (OM2 and OM4, min |Q| and min E[C],
people unaware and aware of the goal) beside the paper's, and the geometric mean of paper / ours, the scale the
method gives. Prints JSON.

    .venv/bin/python benchmarks/cost_scale.py [--resolution 0.04 0.3927] [--people 12]

`--resolution` is the person's grasp grid (the request's default otherwise). In one process, the goals one
after another (about 10 s each).
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import statistics

import torch

import service.runtime.problems as problems
from service.core.costs import PAPER_SCALE, WeightedDistance
from service.runtime.catalog import builtin_object
from service.studies import users
from service.wire import PlanRequest

CELLS = ("OM2", "OM4")  # the lambda = 0 measures: their magnitude is the cost's scale, not the choice's sharpness


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--resolution", nargs=2, type=float, metavar=("METRES", "RADIANS"))
    parser.add_argument("--people", type=int, default=12)
    args = parser.parse_args()
    grid = (
        {"human_resolution": {"metres": args.resolution[0], "radians": args.resolution[1]}} if args.resolution else {}
    )
    request = PlanRequest.model_validate({"object": "mug", "regrasp_penalty": 3.0, **grid})
    problems.WeightedDistance = functools.partial(WeightedDistance, scale=1.0)  # the problems the study builds
    goals = [g.name for g in builtin_object("mug").user_study_goals]
    rows = [row for index, goal in enumerate(goals) for row in users.goal_rows((request, goal, index, args.people))]
    cells = []
    for knowledge in users.KNOWLEDGE:
        for measure in CELLS:
            for column, metric in enumerate(users.METRICS):
                values = [r[measure] for r in rows if r["knowledge"] == knowledge and r["metric"] == metric]
                ours = float(torch.tensor(values, dtype=torch.float64).nanmean())
                paper = users.PAPER[knowledge][measure][column]
                cells.append(
                    {"knowledge": knowledge, "measure": measure, "metric": metric, "ours": ours, "paper": paper}
                )
    scale = math.exp(statistics.mean(math.log(c["paper"] / c["ours"]) for c in cells))
    print(
        json.dumps(
            {
                "benchmark": "cost_scale",
                "human_resolution": request.human_resolution.model_dump(),
                "people": args.people,
                "cells": cells,
                "derived_scale": scale,
                "paper_scale_in_use": PAPER_SCALE,
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
