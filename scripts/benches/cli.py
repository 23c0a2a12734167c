"""How fast the command line answers, beside Pendulum-v1, as JSON.

Each command runs in a fresh interpreter (``python -m stackelberg_irl.cli ...``, what the
``usv-stackelberg`` script runs), best of ``--repeats``, wall-clock: ``--help``, ``--version``, a usage
error (``evaluate --seeds`` without its value), ``evaluate --help``, ``scenarios``, and ``python -c
pass`` (the interpreter's own start, the floor). Gymnasium's Pendulum-v1 is timed in the same process
before and after; each time is also given scaled to Pendulum at 60k steps/s (the target's scale:
``--help`` within 0.5 s there).

    python scripts/bench.py cli --out results/bench_cli.json
"""

from __future__ import annotations

import subprocess
import sys
import time

from _bench import machine, pendulum_rate, write_json

COMMANDS = {
    "python -c pass": [sys.executable, "-c", "pass"],
    "--help": [sys.executable, "-m", "stackelberg_irl.cli", "--help"],
    "--version": [sys.executable, "-m", "stackelberg_irl.cli", "--version"],
    "usage error": [sys.executable, "-m", "stackelberg_irl.cli", "evaluate", "--seeds"],
    "evaluate --help": [sys.executable, "-m", "stackelberg_irl.cli", "evaluate", "--help"],
    "scenarios": [sys.executable, "-m", "stackelberg_irl.cli", "scenarios"],
}


def add_arguments(p) -> None:
    p.add_argument("--repeats", type=int, default=5, help="runs of each command; the fastest counts")
    p.add_argument("--out", default="results/bench_cli.json")


def _best(argv: list[str], repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
        best = min(best, time.perf_counter() - t0)
    return best


def run(args) -> int:
    before = pendulum_rate()
    seconds = {name: _best(argv, args.repeats) for name, argv in COMMANDS.items()}
    after = pendulum_rate()
    pendulum = (before + after) / 2
    scale = pendulum / 60_000.0  # seconds here x (this machine's Pendulum rate / 60k) = seconds at the target's scale
    rows = {name: {"wall_s": s, "wall_s_at_pendulum_60k": s * scale} for name, s in seconds.items()}
    for name, row in rows.items():
        print(f"{name:18s} {row['wall_s']:.3f} s here, {row['wall_s_at_pendulum_60k']:.3f} s at Pendulum 60k")
    write_json(
        args.out,
        {"pendulum_steps_per_s": {"before": before, "after": after}, "commands": rows, "machine": machine()},
    )
    print(f"wrote {args.out}")
    return 0
