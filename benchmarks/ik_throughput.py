"""Human-arm IK throughput: the closed form beside pytorch-kinematics' PseudoInverseIK on the same targets, and
beside the previous implementation's closed form (a `git worktree` of `--baseline`, main by default).

Each (tree, solver, batch size) runs in a fresh process so that its peak RSS is its own, the trees alternately.
Prints one JSON document; `cpu_median_s` is a call's process CPU time (all threads), which moves less than its
latency on a busy machine.

    .venv/bin/python benchmarks/ik_throughput.py [--sizes 1 1000 100000] [--repeats 5] [--baseline main]
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from pathlib import Path

import torch
from baseline import TREE, baseline_tree, run_in
from memory import peak_rss_kib, reset_peak_rss


def measure(solver: str, size: int, repeats: int) -> dict:
    from kinematics import HumanArm, solve_numeric

    arm = HumanArm()
    generator = torch.Generator().manual_seed(size)
    limits = arm.joint_limits
    q = limits[:, 0] + torch.rand(size, 7, generator=generator, dtype=torch.float64) * (limits[:, 1] - limits[:, 0])
    targets = arm.forward(q)
    if solver == "closed_form_float32":
        targets = targets.float()

        def run():
            return arm.inverse(targets, swivel_samples=16)
    elif solver == "closed_form_float64":

        def run():
            return arm.inverse(targets, swivel_samples=16)
    else:

        def run():
            return solve_numeric(arm, targets, seed=0, retries=10, early_stop=True)

    run_small = arm.inverse if solver.startswith("closed") else None
    if run_small is not None:
        run_small(targets[:1])  # first-call set-up outside the timing
    baseline_rss = reset_peak_rss()
    seconds, cpu, solution = [], [], None
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        solution = run()
        seconds.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    assert solution is not None
    median = statistics.median(seconds)
    return {
        "solver": solver,
        "targets": size,
        "repeats": repeats,
        "median_s": median,
        "per_call_ms": 1e3 * median,
        "cpu_median_s": statistics.median(cpu),
        "targets_per_s": size / median,
        "solutions_per_s": float(solution.valid.sum()) / median,
        "success_rate": float(solution.valid.any(-1).float().mean()),
        "solutions_per_target": float(solution.valid.sum()) / size,
        "rss_before_mb": baseline_rss / 1024,
        "peak_rss_mb": peak_rss_kib() / 1024,
        "peak_rss_increase_mb": (peak_rss_kib() - baseline_rss) / 1024,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 1000, 100_000])
    parser.add_argument("--repeats", type=int, default=5, help="timed runs per closed-form case (median)")
    parser.add_argument("--numeric-repeats", type=int, default=1, help="timed runs per numeric case")
    parser.add_argument("--baseline", default="main", help="git revision of the previous implementation")
    parser.add_argument("--measure", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.measure:
        print(json.dumps(measure(**json.loads(args.measure))))
        return
    here = Path(__file__)
    rows = []
    with baseline_tree(args.baseline) as (baseline, revision):
        for size in args.sizes:
            for solver in ("closed_form_float32", "closed_form_float64", "pytorch_kinematics_pseudo_inverse"):
                closed = solver.startswith("closed")
                repeats = max(args.repeats if closed else args.numeric_repeats, 20 if size == 1 else 1)
                job = {"solver": solver, "size": size, "repeats": repeats}
                for name, tree in (("baseline", baseline), ("now", TREE)) if closed else (("now", TREE),):
                    rows.append({"tree": name} | run_in(tree, here, job))
    for size in args.sizes:
        numeric = next(r for r in rows if r["targets"] == size and not r["solver"].startswith("closed"))
        for row in rows:
            if row["targets"] == size:
                row["speedup_vs_numeric"] = row["targets_per_s"] / numeric["targets_per_s"]
    print(
        json.dumps(
            {
                "benchmark": "human_ik_throughput",
                "baseline": f"{args.baseline} ({revision})",
                "machine": {
                    "cpu_threads": torch.get_num_threads(),
                    "torch": torch.__version__,
                    "python": platform.python_version(),
                },
                "settings": {"swivel_samples": 16, "numeric_retries": 10, "numeric_dtype": "float64"},
                "results": rows,
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
