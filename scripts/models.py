"""Tools for the model files and training runs, by name:

    python scripts/models.py index [--check]          evaluate the shipped leaders, write (or check) their index
    python scripts/models.py tb-scalars RUN --out F   a training run's TensorBoard scalars as JSON

(``python scripts/models.py NAME --help`` for each. Model files of an older format version are upgraded
by ``usv-stackelberg upgrade-model PATH``.)
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from importlib import resources
from pathlib import Path

from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from baselines.sb3 import SB3Leader
from stackelberg_irl.experiments.studies.tools import Tool, run_tool
from usv_envs.files import write_json
from usv_envs.rollout import rollout, run_metrics

# --- index --------------------------------------------------------------------------------------------

INDEX = """Evaluate every shipped pre-trained leader on its own scenario and write the index.

For each folder ``baselines/pretrained/ALGO_SCENARIO`` this runs one deterministic
episode (seed 0) and records the command that made the model (from its config.json)
and its metrics in ``baselines/pretrained/index.json``; ``tests/test_pretrained.py``
checks that the shipped models still give these numbers.

    python scripts/models.py index            # rewrite the index
    python scripts/models.py index --check    # compare with it, exit 1 on a difference
"""

KEYS = ("rmse_position", "rmse_position_after_10s", "rmse_heading", "control_energy", "saturation_fraction")


def training_command(meta: dict) -> str:
    cmd = f"usv-stackelberg train {meta['algo']} --scenario {meta['scenario']['name']} --seed {meta['seed']}"
    if meta.get("torch_threads") == 1:  # recorded since the SAC leaders; the first PPO ones used 2 threads
        cmd = "OMP_NUM_THREADS=1 " + cmd
    curve = meta.get("eval_curve")
    if curve:
        cmd += f" --eval-every {int(curve[0][0])}"
    return cmd


def entry(path: Path) -> dict:
    meta = json.loads((path / "config.json").read_text())
    leader = SB3Leader.load(path)
    m = run_metrics(rollout(leader, leader.scenario, seed=0))
    return {
        "algo": meta["algo"],
        "scenario": meta["scenario"]["name"],
        "steps": meta["steps"],
        "command": training_command(meta),
        "eval_seed": 0,
        "diverged": m["diverged"],
        **{k: m[k] for k in KEYS},
    }


def _index_arguments(p) -> None:
    p.add_argument("--check", action="store_true", help="compare with the index instead of writing it")


def _differences(index: dict, old: dict) -> list[str]:
    """The leaders whose metrics differ from ``old``'s (relative tolerance 1e-6) or that it lacks."""
    close = math.isclose
    return [n for n in index if n not in old or any(not close(index[n][k], old[n][k], rel_tol=1e-6) for k in KEYS)]


def _index(args) -> int:
    root = Path(str(resources.files("baselines").joinpath("pretrained")))
    index = {p.name: entry(p) for p in sorted(root.iterdir()) if (p / "config.json").is_file()}
    target = root / "index.json"
    if args.check:
        old = json.loads(target.read_text())
        bad = _differences(index, old)
        print("index matches" if not bad and set(old) == set(index) else f"differences: {bad or set(old) ^ set(index)}")
        return 0 if not bad and set(old) == set(index) else 1
    write_json(target, index)
    for name, e in index.items():
        print(f"{name:12s} RMSE after 10 s {e['rmse_position_after_10s']:.4f} m   {e['command']}")
    print(f"wrote {target}")
    return 0


# --- tb-scalars ---------------------------------------------------------------------------------------

TB_SCALARS = r"""A training run's TensorBoard scalars as JSON (SB3's own logs: entropy coefficient, losses, returns).

``usv-stackelberg train ppo|sac --out RUN`` logs to ``RUN/tensorboard``; this reads the event files of
its one log folder (``--log NAME`` where there are several: an adversarial or resumed run; TensorBoard's
own reader) and writes ``{tag: [[step, value], ...]}`` for the tags asked for
(default: all), thinned to at most ``--points`` per tag (evenly, the first and last kept):

    python scripts/models.py tb-scalars runs/sac_100k_s0 --tags train/ent_coef,rollout/ep_rew_mean \
        --out results/sac_100k_s0_scalars.json
"""


def _log_folder(run: Path, log: str | None) -> Path:
    """The one TensorBoard log folder under ``RUN/tensorboard`` (named by ``log`` where there are several)."""
    logs = sorted({p.parent for p in (run / "tensorboard").rglob("events.out.tfevents.*")})
    if not logs:
        raise SystemExit(f"{run}: no TensorBoard event files under {run / 'tensorboard'}")
    if log is not None:
        logs = [d for d in logs if d.name == log]
    if len(logs) != 1:  # an adversarial run logs the adversary apart; a resumed run logs again
        names = sorted(d.name for d in (run / "tensorboard").iterdir() if d.is_dir())
        which = "no" if not logs else "several"
        raise SystemExit(f"{run}: {which} TensorBoard logs to read ({names}); name one with --log")
    return logs[0]


def scalars(run: Path, tags: list[str] | None, points: int, log: str | None = None) -> dict:
    """``{tag: [[step, value], ...]}`` of ``run``'s log (``tags``, or every scalar), at most ``points`` per tag."""
    acc = EventAccumulator(str(_log_folder(run, log)), size_guidance={"scalars": 0})  # 0: keep every point
    acc.Reload()
    out: dict[str, list] = {}
    for tag in acc.Tags()["scalars"]:
        if tags is None or tag in tags:
            out.setdefault(tag, []).extend([e.step, e.value] for e in acc.Scalars(tag))
    missing = sorted(set(tags or ()) - set(out))
    if missing:
        raise SystemExit(f"{run}: no scalars {missing} (it has {sorted(out)})")
    for tag, rows in out.items():
        rows.sort()
        if len(rows) > points:
            idx = sorted({round(i * (len(rows) - 1) / (points - 1)) for i in range(points)})
            out[tag] = [rows[i] for i in idx]
    return out


def _points(text: str) -> int:
    n = int(text)
    if n < 2:
        raise argparse.ArgumentTypeError("must be >= 2")
    return n


def _tb_arguments(p) -> None:
    p.add_argument("run", type=Path, help="a training run's --out folder")
    p.add_argument("--tags", default=None, help="comma list (default: every scalar)")
    p.add_argument("--points", type=_points, default=50, help="at most this many points per tag")
    p.add_argument("--log", default=None, help="the log folder under RUN/tensorboard, where there are several")
    p.add_argument("--out", required=True)


def _tb_scalars(args) -> None:
    tags = [t for t in args.tags.split(",") if t] if args.tags else None
    data = {"run": str(args.run), "scalars": scalars(args.run, tags, args.points, args.log)}
    write_json(args.out, data, indent=1)
    for tag, rows in data["scalars"].items():
        print(f"{tag}: {len(rows)} points, first {rows[0]}, last {rows[-1]}")
    print(f"wrote {args.out}")


TOOLS = {
    "index": Tool(INDEX, _index_arguments, _index),
    "tb-scalars": Tool(TB_SCALARS, _tb_arguments, _tb_scalars),
}


def main(argv=None) -> int:
    return run_tool("scripts/models.py", __doc__, TOOLS, argv)


if __name__ == "__main__":
    sys.exit(main())
