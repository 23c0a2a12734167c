"""Environment speed benchmark: steps per second and peak memory, written as JSON.

Measures, in one process and one run: Gymnasium's Pendulum-v1 (the reference, timed
before and after the others because this machine's speed drifts), USVStackelberg-v0
as one env (``gym.make``), the PettingZoo parallel env, and the batched vector env at
several sizes (float64), and ``rgb_array`` rendering (frames/s of a step and a frame, and
the wall time that makes for a whole 100 s episode at 100 Hz). Each figure is reported with its
ratio to the Pendulum-v1 rate of the same run. Peak memory of the vector env is measured separately with
tracemalloc (numpy reports its buffers to it), so it does not slow the timings.

    python scripts/bench.py env --out results/bench_env.json
"""

from __future__ import annotations

import resource
import tracemalloc

import gymnasium as gym
import numpy as np
from _bench import gym_rate, machine, timed, write_json

import usv_envs


def pettingzoo_rate(scenario: str, n: int) -> float:
    env = usv_envs.parallel_env(scenario)
    env.reset(seed=0)
    acts = {"leader": np.array([1.0, 0.5, 0.1]), "follower": np.array([0.2, 0.0, 0.0])}

    def step():
        env.step(acts)
        if not env.agents:
            env.reset()

    return 1.0 / timed(step, n, 0.5)


def _vector(scenario: str, num_envs: int):
    """The batched vector env of ``num_envs`` vessels, reset (seed 0), and its constant action."""
    env = gym.make_vec(
        "USVStackelberg-v0", num_envs=num_envs, vectorization_mode="vector_entry_point", scenario=scenario
    )
    env.reset(seed=0)
    return env, np.tile([1.0, 0.5, 0.1], (num_envs, 1))


def vector_rate(scenario: str, num_envs: int, n: int) -> float:
    env, a = _vector(scenario, num_envs)
    env.step(a)
    return num_envs / timed(lambda: env.step(a), n, 0.5)


def render_rate(scenario: str, n: int) -> float:
    """Frames/s of ``rgb_array`` rendering, one frame after every step (the step included)."""
    env = gym.make("USVStackelberg-v0", scenario=scenario, render_mode="rgb_array")
    env.reset(seed=0)
    env.render()
    a = np.array([5.0, 1.0, 0.1])

    def frame():
        env.step(a)
        env.render()

    return 1.0 / timed(frame, n, 0.5)


def vector_peak_memory(scenario: str, num_envs: int, steps: int = 20) -> float:
    tracemalloc.start()
    env, a = _vector(scenario, num_envs)
    for _ in range(steps):
        env.step(a)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    del env
    return peak / 2**20


def add_arguments(p) -> None:
    p.add_argument("--scenario", default="paper")
    p.add_argument("--sizes", default="1,64,1024,8192")
    p.add_argument("--steps", type=int, default=20000, help="steps for the single envs")
    p.add_argument("--out", default="results/bench_env.json")


def _print(result: dict) -> None:
    ref = result["pendulum_v1_steps_per_s"]
    single, pz = result["usv_single_env"]["steps_per_s"], result["usv_pettingzoo_env"]["steps_per_s"]
    frames = result["rgb_array_frames_per_s"]
    print(
        f"Pendulum-v1            {ref['mean']:12,.0f} steps/s (before {ref['before']:,.0f}, after {ref['after']:,.0f})"
    )
    print(f"USVStackelberg-v0      {single:12,.0f} steps/s   {single / ref['mean']:5.2f}x Pendulum")
    print(f"PettingZoo parallel    {pz:12,.0f} steps/s   {pz / ref['mean']:5.2f}x Pendulum")
    for n, v in result["usv_vector_env"].items():
        print(
            f"vector N={int(n):<6d}        {v['vessel_steps_per_s']:12,.0f} vessel-steps/s   "
            f"{v['vessel_steps_per_s'] / ref['mean']:7.1f}x Pendulum   peak {v['peak_traced_memory_mb']:.1f} MB"
        )
    print(
        f"rgb_array rendering    {frames:12,.0f} frames/s (step + frame): a 100 s episode at 100 Hz in "
        f"{10_000 / frames:.0f} s"
    )


def run(args) -> None:
    sizes = [int(s) for s in args.sizes.split(",")]
    pend = np.array([0.5], dtype=np.float32)
    usv = np.array([1.0, 0.5, 0.1])
    pend_before = gym_rate("Pendulum-v1", pend, args.steps)
    single = gym_rate("USVStackelberg-v0", usv, args.steps, scenario=args.scenario)
    pz = pettingzoo_rate(args.scenario, args.steps)
    vec = {}
    for n in sizes:
        steps = max(50, min(args.steps, 2_000_000 // n))  # about a second per timing
        vec[n] = {"vessel_steps_per_s": vector_rate(args.scenario, n, steps)}
    frames = render_rate(args.scenario, 1000)
    pend_after = gym_rate("Pendulum-v1", pend, args.steps)
    for n in sizes:
        vec[n]["peak_traced_memory_mb"] = vector_peak_memory(args.scenario, n)
    ref = 0.5 * (pend_before + pend_after)
    targets = {
        "single_env_ratio_to_pendulum": 0.5,
        "vector_8192_vessel_steps_per_s": 2_000_000,
        "vector_8192_memory_mb": 500,
        "rendered_episode_s": 60,
    }
    result = {
        "scenario": args.scenario,
        "dtype": "float64",
        "machine": machine(),
        "pendulum_v1_steps_per_s": {"before": pend_before, "after": pend_after, "mean": ref},
        "usv_single_env": {"steps_per_s": single, "ratio_to_pendulum": single / ref},
        "usv_pettingzoo_env": {"steps_per_s": pz, "ratio_to_pendulum": pz / ref},
        "usv_vector_env": {str(n): {**v, "ratio_to_pendulum": v["vessel_steps_per_s"] / ref} for n, v in vec.items()},
        "rgb_array_frames_per_s": frames,
        "rendered_100s_episode_at_100hz_s": 10_000 / frames,
        "process_max_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "targets": targets,
    }
    out = write_json(args.out, result)
    _print(result)
    print(f"wrote {out}")
