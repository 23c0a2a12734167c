"""A training run's TensorBoard scalars as JSON (SB3's own logs: entropy coefficient, losses, returns).

``usv-stackelberg train ppo|sac --out RUN`` logs to ``RUN/tensorboard``; this reads the event files of
its one log folder (``--log NAME`` where there are several: an adversarial or resumed run; TensorBoard's
own reader) and writes ``{tag: [[step, value], ...]}`` for the tags asked for
(default: all), thinned to at most ``--points`` per tag (evenly, the first and last kept):

    python scripts/tb_scalars.py runs/sac_100k_s0 --tags train/ent_coef,rollout/ep_rew_mean \\
        --out results/sac_100k_s0_scalars.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from usv_envs.files import atomic_write_text


def scalars(run: Path, tags: list[str] | None, points: int, log: str | None = None) -> dict:
    logs = sorted({p.parent for p in (run / "tensorboard").rglob("events.out.tfevents.*")})
    if not logs:
        raise SystemExit(f"{run}: no TensorBoard event files under {run / 'tensorboard'}")
    if log is not None:
        logs = [d for d in logs if d.name == log]
    if len(logs) != 1:  # an adversarial run logs the adversary apart; a resumed run logs again
        names = sorted(d.name for d in (run / "tensorboard").iterdir() if d.is_dir())
        raise SystemExit(f"{run}: {'no' if not logs else 'several'} TensorBoard logs to read ({names}); "
                         f"name one with --log")  # fmt: skip
    out: dict[str, list] = {}
    for log in logs:
        acc = EventAccumulator(str(log), size_guidance={"scalars": 0})  # 0: keep every point
        acc.Reload()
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


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run", type=Path, help="a training run's --out folder")
    p.add_argument("--tags", default=None, help="comma list (default: every scalar)")
    p.add_argument("--points", type=int, default=50, help="at most this many points per tag")
    p.add_argument("--log", default=None, help="the log folder under RUN/tensorboard, where there are several")
    p.add_argument("--out", required=True)
    args = p.parse_args()
    if args.points < 2:
        p.error("--points must be >= 2")
    tags = [t for t in args.tags.split(",") if t] if args.tags else None
    data = {"run": str(args.run), "scalars": scalars(args.run, tags, args.points, args.log)}
    atomic_write_text(Path(args.out), json.dumps(data, indent=1) + "\n")
    for tag, rows in data["scalars"].items():
        print(f"{tag}: {len(rows)} points, first {rows[0]}, last {rows[-1]}")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
