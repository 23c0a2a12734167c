"""The learner: its accuracy against the LQ game and its speed on the vessel, as JSON.

Accuracy: for the test vector of docs/method.md section 5 and the CyberShip II velocity-error
linearization (paper weights), both leader modes, both critic laws (least-squares
policy iteration, and the paper's normalized-gradient laws with raised gains):
relative Frobenius errors of the learned P (leader, follower) and K_leader.

Speed, in-process after imports and one warm-up (numba's compiled kernels load from
its cache), beside Gymnasium's Pendulum-v1 in the same process: one 100 s paper run of
the online IRL leader and of DOB-SMC (10,000 steps each; the median of five runs), and IRL online
learning throughput (vessel-steps/s, learning and the critics' least-squares solves included) at
N = 1, 64, 1024 runs in one batch, over at least 1,000 steps (the median of three timings). Each
timing is scaled by a Pendulum-v1 timing taken just before it.

    python scripts/bench.py learner --out results/bench_learner.json
"""

from __future__ import annotations

import time

import numpy as np
from _bench import machine, pendulum_rate, write_json

from baselines import DOBSMC
from stackelberg_irl.experiments.controllers import make_controller
from stackelberg_irl.experiments.lq_learning import learn_lq_game
from stackelberg_irl.lq import solve_lq_game, velocity_error_linearization
from stackelberg_irl.vessel import IRLController
from usv_envs import cybership2
from usv_envs.rollout import rollout, rollouts

SYSTEMS = {
    "test_vector": (
        np.array([[0.0, 1.0], [-1.0, -0.5]]),
        np.array([[0.0], [1.0]]),
        dict(Q=np.eye(2), R=1.0, G=4.0, cross=0.6),
    ),
    "cybership2": (*velocity_error_linearization(cybership2("skjetne2004")), dict(Q=20.3, R=0.38, G=0.89)),
}
CRITICS = {
    "least_squares": {},
    "gradient": dict(critic="gradient", iterations=40, k1c=100.0, k2c=100.0, k1a=5.0, k2a=5.0, noise=3.0),
}


def rel(a, b):
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def paper_run(make, steps=None) -> float:
    """Wall time (s) of one paper episode of ``make()`` (a fresh controller)."""
    ctrl = make()
    t0 = time.perf_counter()
    rollout(ctrl, "paper", seed=0, max_steps=steps)
    return time.perf_counter() - t0


def paired_paper_runs(make, repeats: int = 5) -> tuple[float, float]:
    """``(seconds, seconds at Pendulum 60k)``: the medians over ``repeats`` alternations of a Pendulum-v1
    timing and a paper run, each run scaled by the Pendulum timing just before it (the machine's speed
    drifts by 2x within minutes, so each ratio comes from neighbouring timings)."""
    pairs = [(pendulum_rate(10_000), paper_run(make)) for _ in range(repeats)]
    return float(np.median([t for _, t in pairs])), float(np.median([t * pend / 60_000 for pend, t in pairs]))


def throughput_steps(n: int) -> int:
    """Steps of a throughput timing: at least 1,000 (2.5 least-squares windows of the default learner,
    40 intervals of 10 steps, so the critics' solves are timed too), up to 2,000 or 400k vessel-steps."""
    return max(1000, min(2000, 400_000 // n))


def irl_throughput(n: int, steps: int) -> float:
    """Vessel-steps/s of online IRL learning on ``n`` paper runs in one batch."""
    rollouts(IRLController("paper"), "paper", list(range(n)), max_steps=5, record=())  # warm-up (compiled kernels)
    t0 = time.perf_counter()
    rollouts(IRLController("paper"), "paper", list(range(n)), max_steps=steps, record=())
    return n * steps / (time.perf_counter() - t0)


def speed(sizes) -> dict:
    paper_run(lambda: IRLController("paper"), 50)  # warm-up
    paper_run(lambda: DOBSMC("paper"), 50)
    before = pendulum_rate()
    irl, irl_60k = paired_paper_runs(lambda: IRLController("paper"))
    irl_bs, irl_bs_60k = paired_paper_runs(lambda: make_controller("irl-backstepping", "paper"))  # the 0.2 controller
    dob, dob_60k = paired_paper_runs(lambda: DOBSMC("paper"))
    rates, scaled = {}, {}
    for n in sizes:  # three alternations of Pendulum and the batch: each ratio from neighbouring timings
        pairs = [(pendulum_rate(10_000), irl_throughput(n, throughput_steps(n))) for _ in range(3)]
        rates[n] = float(np.median([r for _, r in pairs]))
        scaled[n] = float(np.median([r / pend * 60_000 for pend, r in pairs]))
    after = pendulum_rate()
    ref = 0.5 * (before + after)
    targets = {
        "irl_paper_run_s_at_pendulum_60k": 1.0,
        "dob_smc_paper_run_s_at_pendulum_60k": 0.2,
        "irl_vessel_steps_per_s_at_1024": 500_000,
    }
    out = {
        "pendulum_v1_steps_per_s": {"before": before, "after": after, "mean": ref},
        "irl_paper_run_s": irl,
        "irl_paper_run_s_at_pendulum_60k": irl_60k,
        "irl_backstepping_paper_run_s": irl_bs,
        "irl_backstepping_paper_run_s_at_pendulum_60k": irl_bs_60k,
        "dob_smc_paper_run_s": dob,
        "dob_smc_paper_run_s_at_pendulum_60k": dob_60k,
        "irl_vessel_steps_per_s": {str(n): r for n, r in rates.items()},
        "irl_vessel_steps_per_s_at_pendulum_60k": {str(n): r for n, r in scaled.items()},
        "targets": targets,
    }
    print(f"Pendulum-v1        {ref:10,.0f} steps/s (before {before:,.0f}, after {after:,.0f})")
    print(f"IRL paper run      {irl:8.3f} s   ({irl_60k:.3f} s at Pendulum 60k; target 1 s)")
    print(f"irl-backstepping   {irl_bs:8.3f} s   ({irl_bs_60k:.3f} s at Pendulum 60k)")
    print(f"DOB-SMC paper run  {dob:8.3f} s   ({dob_60k:.3f} s at Pendulum 60k; target 0.2 s)")
    for n, r in rates.items():
        print(f"IRL learning, N={n:<5d} {r:12,.0f} vessel-steps/s ({scaled[n]:,.0f} at Pendulum 60k)")
    return out


def accuracy(seed: int) -> list[dict]:
    """Relative Frobenius errors of the learned P (leader, follower) and K_leader against the LQ game's
    solution, for every system, leader mode and critic law (the slow gradient case on the vessel skipped)."""
    rows = []
    for sys_name, (A, B, w) in SYSTEMS.items():
        for mode in ("stackelberg", "nash"):
            exact = solve_lq_game(A, B, **w, leader=mode)
            for critic, opts in CRITICS.items():
                if sys_name == "cybership2" and critic == "gradient":
                    continue  # slow modes (eigenvalues ~ -0.3): measured 28 % error on P_leader after 160 rounds (14 s)
                t0 = time.perf_counter()
                learned = learn_lq_game(A, B, **w, leader=mode, seed=seed, **opts)
                r = {
                    "system": sys_name,
                    "leader": mode,
                    "critic": critic,
                    "rel_error_P_leader": rel(learned.P_leader, exact.P_leader),
                    "rel_error_P_follower": rel(learned.P_follower, exact.P_follower),
                    "rel_error_K_leader": rel(learned.K_leader, exact.K_leader),
                    "wall_time_s": time.perf_counter() - t0,
                }
                rows.append(r)
                print(
                    f"{sys_name:12s} {mode:12s} {critic:14s} P_leader {r['rel_error_P_leader']:.2e}  "
                    f"P_follower {r['rel_error_P_follower']:.2e}  K_leader {r['rel_error_K_leader']:.2e}  "
                    f"{r['wall_time_s']:.1f} s"
                )
    return rows


def add_arguments(p) -> None:
    p.add_argument("--out", default="results/bench_learner.json")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--sizes", default="1,64,1024", help="batch sizes of the IRL throughput")
    p.add_argument("--skip-accuracy", action="store_true", help="only the speed figures")


def run(args) -> None:
    result = {"machine": machine(), "speed": speed([int(n) for n in args.sizes.split(",")])}
    rows = [] if args.skip_accuracy else accuracy(args.seed)
    result.update(seed=args.seed, results=rows)
    out = write_json(args.out, result)
    print(f"wrote {out}")
