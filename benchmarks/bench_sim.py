"""Coupling overhead: base and CoMC runs through libsumo against the plain ``sumo`` binary.

    python benchmarks/bench_sim.py [--scenario 2C] [--duration 7200] [--repeat 3]

All three run the same ``run.sumocfg`` (network, routes, detectors, outputs); the binary runs
it with no Python and no controller, to the end time of the libsumo base run. Ratios of the
medians are what the target (at most 1.3x the binary) is about. Prints a markdown table.
"""

from __future__ import annotations

import argparse
import platform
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
    scenario = load_scenario(args.scenario)
    walls: dict[str, list[float]] = {"binary": [], "base": [], "comc": []}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeat):
            for case in ("base", "comc"):
                spec = RunSpec(scenario, case, args.seed, args.duration)
                folder = Path(tmp) / case
                cfg, _ = prepare_run_files(spec, folder)
                result = simulate(spec, cfg)
                walls[case].append(result.wall_s)
                if case == "base":
                    t0 = time.perf_counter()
                    subprocess.run(
                        [str(sumo_binary()), "-c", str(cfg), "--end", str(result.end_s)],
                        check=True,
                        capture_output=True,
                    )
                    walls["binary"].append(time.perf_counter() - t0)
    med = {k: statistics.median(v) for k, v in walls.items()}
    print(
        f"{args.scenario}, {args.duration:g} s demand + drain, 0.1 s steps, median of "
        f"{args.repeat}, {time.strftime('%Y-%m-%d')}, {platform.machine()}, "
        f"{platform.python_implementation()} {platform.python_version()}"
    )
    print("| how | wall s | vs plain binary |")
    print("|---|---|---|")
    labels = {
        "binary": "plain `sumo` binary (no Python)",
        "base": "base run through libsumo",
        "comc": "CoMC run through libsumo (controller every step)",
    }
    for key, label in labels.items():
        print(f"| {label} | {med[key]:.2f} | {med[key] / med['binary']:.2f} |")


if __name__ == "__main__":
    main()
