"""Optimiser timing: one plan solve and the whole Fig. 3 sweep (median of repeated runs).

    python benchmarks/bench_plan.py [--repeat 7]

Targets of issue 2 on the 2-core reference machine: one plan < 1 ms, the sweep < 2 s.
Prints a markdown table.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

from comc_sumo.plan import solve_plan
from comc_sumo.plan_cli import max_ramp_flow_sweep


def median_s(fn, repeat: int, number: int = 1) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t0) / number)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    plan_s = median_s(lambda: solve_plan(2200, 500), args.repeat, number=200)
    sweep_s = median_s(lambda: max_ramp_flow_sweep([0.2, 0.5, 0.8]), args.repeat)
    print(
        f"machine: {platform.machine()}, {platform.python_implementation()} "
        f"{platform.python_version()}, {time.strftime('%Y-%m-%d')}"
    )
    print("| what | median | target |")
    print("|---|---|---|")
    print(f"| one plan solve (2C demand, 450 x 20 grid) | {plan_s * 1e3:.3f} ms | < 1 ms |")
    print(f"| Fig. 3 sweep (101 q_m x 3 rho) | {sweep_s:.3f} s | < 2 s |")


if __name__ == "__main__":
    main()
