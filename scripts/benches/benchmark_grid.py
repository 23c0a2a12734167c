"""Wall time of the benchmark grid on this machine, local process pool vs Ray, as JSON.

The default grid is the benchmark's: irl, dob-smc and the shipped pre-trained PPO and SAC
leaders on the four disturbed scenarios with seeds 0-9 (160 full episodes, run as 16
batches of 10 seeds); both executors must return the same numbers, which this benchmark
checks too. Gymnasium's Pendulum-v1 is timed in the same process before and after (this
machine's speed drifts), and the wall times are also given scaled to Pendulum at 60k
steps/s, the scale of the targets.

    python scripts/bench.py benchmark --out results/bench_benchmark.json
"""

from __future__ import annotations

import json
import os
import time

from _bench import machine, pendulum_rate, write_json

from stackelberg_irl.experiments.benchmark import batches, make_cells, run_benchmark
from stackelberg_irl.experiments.evaluation import parse_seeds


def add_arguments(p) -> None:
    p.add_argument("--controllers", default="irl,dob-smc,ppo,sac")
    p.add_argument("--scenarios", default="paper,waves,current,gusts")
    p.add_argument("--seeds", default="0-9")
    p.add_argument("--executors", default="local,ray")
    p.add_argument("--out", default="results/bench_benchmark.json")


def run(args) -> None:
    cells = make_cells(args.controllers.split(","), args.scenarios.split(","), parse_seeds(args.seeds))
    timings, results = {}, {}
    before = pendulum_rate()
    for ex in args.executors.split(","):
        t0 = time.perf_counter()
        results[ex] = run_benchmark(cells, ex)
        timings[ex] = time.perf_counter() - t0
        print(f"{ex:6s} {len(cells)} runs in {timings[ex]:.1f} s on {os.cpu_count()} CPUs")
    after = pendulum_rate()
    scale = 0.5 * (before + after) / 60_000
    same = len({json.dumps(r, sort_keys=True) for r in results.values()}) == 1
    grid = {"controllers": args.controllers, "scenarios": args.scenarios, "seeds": args.seeds, "runs": len(cells)}
    result = {
        "grid": {**grid, "batches": len(batches(cells))},
        "machine": machine(),
        "pendulum_v1_steps_per_s": {"before": before, "after": after},
        "wall_time_s": timings,
        "wall_time_s_at_pendulum_60k": {k: v * scale for k, v in timings.items()},
        "target_s_at_pendulum_60k": 30.0,
        "executors_agree": same,
    }
    out = write_json(args.out, result)
    scaled = ", ".join(f"{k} {v * scale:.1f} s" for k, v in timings.items())
    print(f"Pendulum-v1 {0.5 * (before + after):,.0f} steps/s; scaled to 60k: {scaled}")
    print(f"executors agree: {same}; wrote {out}")
