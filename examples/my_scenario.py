"""Your own scenario: load a YAML file, see what it resolved to, and score two controllers on it.

    python examples/my_scenario.py                       # examples/my_scenario.yaml, seeds 0-4
    python examples/my_scenario.py --seeds 0-1 --horizon 5

A scenario is a YAML file (or a dict) of the fields in docs/guides/scenarios.md; anything it leaves out
comes from the defaults, and a wrong field is a one-line error naming it. The same file works everywhere a
built-in name does: usv-stackelberg evaluate --scenario examples/my_scenario.yaml, gym.make(...,
scenario=...), the benchmark.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from stackelberg_irl.experiments import evaluate, make_controller, parse_seeds
from usv_envs import load_scenario

HERE = Path(__file__).resolve().parent


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default=str(HERE / "my_scenario.yaml"))
    p.add_argument("--seeds", default="0-4")
    p.add_argument("--horizon", type=float, help="s: shorten the episode (a quick look)")
    args = p.parse_args(argv)
    sc = load_scenario(args.scenario)
    if args.horizon is not None:
        sc = load_scenario({**sc.config, "horizon": args.horizon})
    print(f"scenario {sc.name}: {sc.horizon:g} s at dt = {sc.dt:g} s, {len(sc.config['disturbances'])} disturbances")
    seeds = parse_seeds(args.seeds)
    for name in ("dob-smc", "irl-no-learning"):
        result = evaluate(make_controller(name, sc), sc, seeds)
        mean = result["summary"]["J2"]["mean"]
        rmse = result["summary"]["rmse_position"]["mean"]
        print(f"{name:16s} J2 {mean:10.1f}   position RMSE {rmse:.3f} m   ({len(seeds)} seeds)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
