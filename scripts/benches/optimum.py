"""Speed of the oracle and every controller's compute time, beside Pendulum-v1, as JSON.

The oracle: one episode of the paper's exact experiment (seed 0, 100 s, forces on 0.1 s) solved without
the result cache, from a fresh process's state: the program built (and compiled to C when a compiler
is found, cached by digest: ``cold`` includes that, ``warm`` reads the compiled program from the
program cache) and IPOPT's solve. The controllers: :func:`usv_envs.compute_time.compute_time` on the
same episode (one vessel, ``act`` timed step by step after a warm-up episode): ``compute_ms_per_step``
and the median ``compute_ms_per_update``. Gymnasium's Pendulum-v1 is timed in the same process before
and after; times are also given scaled to Pendulum at 60k steps/s (the targets' scale: the oracle
within 20 s there, an NMPC update within 5 ms).

    python scripts/bench.py optimum --out results/bench_optimum.json
"""

from __future__ import annotations

import os
import tempfile
import time

from _bench import machine, pendulum_rate, write_json

from stackelberg_irl.experiments.controllers import REGISTRY, make_controller
from stackelberg_irl.experiments.optimum import optimum
from stackelberg_irl.experiments.optimum import problem as problem_mod
from usv_envs.compute_time import compute_time
from usv_envs.scenario import load_scenario


def add_arguments(p) -> None:
    p.add_argument("--controllers", default=",".join(sorted(REGISTRY)), help="comma-separated ('' for none)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="results/bench_optimum.json")


def _oracle(sc, seed: int) -> dict:
    """Solve times: cold (an empty program cache: build, compile, solve), then warm (the compiled program
    read back), both without the result cache."""
    saved = os.environ.get("USV_STACKELBERG_CACHE")
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["USV_STACKELBERG_CACHE"] = tmp
        try:
            for label in ("cold", "warm"):
                problem_mod._PROGRAMS.clear()  # a fresh process's state (the compiled library stays on disk)
                t0 = time.perf_counter()
                opt = optimum(sc, seed, cache=False)
                out[label] = {
                    "wall_s": time.perf_counter() - t0,
                    "solve_s": opt.solve_s,
                    "iterations": opt.iterations,
                    "J2_optimal": opt.J2_optimal,
                    "compiled": opt.compiled,
                }
        finally:
            if saved is None:
                os.environ.pop("USV_STACKELBERG_CACHE", None)
            else:
                os.environ["USV_STACKELBERG_CACHE"] = saved
    return out


def run(args) -> None:
    sc = load_scenario("paper").without_randomization()
    before = pendulum_rate()
    oracle = _oracle(sc, args.seed)
    compute = {}
    for name in [c for c in args.controllers.split(",") if c]:
        spec = REGISTRY[name]  # PPO and SAC: the leaders shipped for the built-in paper
        model = spec.shipped_model(load_scenario("paper")) if spec.needs_model else None
        compute[name] = compute_time(make_controller(name, sc, model), sc, args.seed)
        print(f"{name:18s} {compute[name]['compute_ms_per_step']:.4f} ms/step")
    after = pendulum_rate()
    scale = 0.5 * (before + after) / 60_000
    result = {
        "scenario": "paper (randomization off)",
        "seed": args.seed,
        "machine": machine(),
        "pendulum_v1_steps_per_s": {"before": before, "after": after},
        "oracle": oracle,
        "oracle_at_pendulum_60k_s": {k: v["wall_s"] * scale for k, v in oracle.items()},
        "oracle_target_s_at_pendulum_60k": 20.0,
        "compute": compute,
        "compute_at_pendulum_60k_ms": {
            n: {k: None if c[k] is None else c[k] * scale for k in ("compute_ms_per_step", "compute_ms_per_update")}
            for n, c in compute.items()
        },
    }
    out = write_json(args.out, result)
    print(
        f"Pendulum-v1 {0.5 * (before + after):,.0f} steps/s; oracle cold {oracle['cold']['wall_s']:.1f} s, warm "
        f"{oracle['warm']['wall_s']:.1f} s (at 60k: {oracle['warm']['wall_s'] * scale:.1f} s); wrote {out}"
    )
