"""Coupling overhead: a run through libsumo against the plain ``sumo`` binary on the same files.

    python benchmarks/bench_sim.py [--scenario 2C] [--duration 7200] [--repeat 3]

Both run the same ``run.sumocfg`` (same network, routes, detectors and outputs) to the same
end time; the ratio of the medians is what the target (<= 1.3x the binary) is about.
Prints a markdown table.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

from comc_sumo.run import RunSpec, prepare_run_files, simulate
from comc_sumo.scenario import load_scenario
from comc_sumo.session import sumo_binary


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="2C")
    ap.add_argument("--duration", type=float, default=7200.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    spec = RunSpec(load_scenario(args.scenario), "base", args.seed, args.duration)
    with tempfile.TemporaryDirectory() as tmp:
        cfg, _ = prepare_run_files(spec, Path(tmp))
        lib_s, bin_s = [], []
        for _ in range(args.repeat):
            result = simulate(spec, cfg)
            lib_s.append(result.wall_s)
            t0 = time.perf_counter()
            subprocess.run(
                [str(sumo_binary()), "-c", str(cfg), "--end", str(result.end_s)],
                check=True,
                capture_output=True,
            )
            bin_s.append(time.perf_counter() - t0)
    lib, binary = statistics.median(lib_s), statistics.median(bin_s)
    print(
        f"{args.scenario} base, {args.duration:g} s demand + drain, 0.1 s steps, "
        f"median of {args.repeat}, {time.strftime('%Y-%m-%d')}"
    )
    print("| how | wall s | vs plain binary |")
    print("|---|---|---|")
    print(f"| plain `sumo` binary | {binary:.2f} | 1.00 |")
    print(f"| base run through libsumo | {lib:.2f} | {lib / binary:.2f} |")


if __name__ == "__main__":
    main()
