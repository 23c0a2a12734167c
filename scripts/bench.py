"""The speed benchmarks (and the model-file flip count), by name, each writing JSON:

    python scripts/bench.py NAME [options]      (python scripts/bench.py NAME --help for each)

Every timing runs beside Gymnasium's Pendulum-v1 in the same process and is reported as a ratio to
it (this machine's speed drifts); the shared helpers are ``scripts/_bench.py``, one module per
benchmark under ``scripts/benches/``. The research measurements are ``usv-stackelberg study NAME``.
"""

from __future__ import annotations

import sys

from benches import benchmark_grid, cli, env, learner, model_flips, optimum

from stackelberg_irl.experiments.studies.tools import Tool, run_tool

BENCHES = {
    "benchmark": Tool.of(benchmark_grid),
    "cli": Tool.of(cli),
    "env": Tool.of(env),
    "learner": Tool.of(learner),
    "model-flips": Tool.of(model_flips),
    "optimum": Tool.of(optimum),
}


def main(argv=None) -> int:
    return run_tool("scripts/bench.py", __doc__, BENCHES, argv)


if __name__ == "__main__":
    sys.exit(main())
