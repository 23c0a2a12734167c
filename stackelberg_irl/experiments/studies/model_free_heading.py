r"""Why a model-free leader does or does not control the heading, as JSON.

For each trained SB3 leader folder (PPO or SAC, read from its ``config.json``), on ``--scenario`` over the
evaluation seeds, after the first 30 s (the steady state):

- J2, position and heading RMSE after 30 s (means over seeds);
- ``heading_share``: the yaw component's share of ``theta' Q theta`` (so of the cost the heading error
  makes through ``theta_r = r + Gamma1 e_psi - psi_d_dot``), and ``theta_share``: the share of
  ``theta' Q theta`` in r2 (the rest is the force cost) -- whether the heading matters to the cost the
  leader was trained on;
- ``yaw_feedback``: the correlation over time between the applied yaw moment N and ``theta_r`` (a heading
  feedback ``N ~ -k theta_r`` gives a value near -1; a moment that does not answer the heading error,
  near 0), and the yaw moment's mean and standard deviation over time;
- the same leader evaluated with its actions held over its training control period (a zero-order
  hold, as in training; the benchmark's evaluation lets it act every ``dt``): whether the 100 Hz
  evaluation is what spoils it.

    usv-stackelberg study model-free-heading --models studies/seeds_paper/sac_seed0,... \\
        --scenario paper --seeds 0-9 --out results/bench_model_free_heading.json
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from baselines.sb3 import SB3Leader
from usv_envs.files import machine, write_json
from usv_envs.rollout import rollouts, run_metrics
from usv_envs.scenario import load_scenario

from ..evaluation import parse_seeds

STEADY_KEYS = ("heading_share", "theta_share", "yaw_feedback", "yaw_moment_mean", "yaw_moment_std")
RMSE_KEYS = ("rmse_position_after_30s", "rmse_heading_after_30s")


class Hold:
    """``leader``'s action recomputed every ``k`` simulator steps and held in between (all runs of a
    batch step together in :func:`usv_envs.rollout.rollouts`)."""

    def __init__(self, leader, k: int) -> None:
        self.leader, self.k, self.i, self.a = leader, k, 0, None

    def reset(self) -> None:
        self.i, self.a = 0, None

    def act(self, obs, info=None):
        if self.i % self.k == 0:
            self.a = self.leader.act(obs, info)
        self.i += 1
        return self.a


def _steady(traj, Q, R) -> dict:
    """The steady-state (t >= 30 s) shares and yaw-moment statistics of one run (diagonal Q, R)."""
    late = traj["t"] >= 30.0
    th, tau = traj["theta"][late], traj["tau"][late]
    q = th**2 * np.diag(Q)
    force = float((tau**2 * np.diag(R)).sum())
    return {
        "heading_share": float(q[:, 2].sum() / q.sum()),
        "theta_share": float(q.sum() / (q.sum() + force)),
        "yaw_feedback": float(np.corrcoef(tau[:, 2], th[:, 2])[0, 1]) if tau[:, 2].std() > 0 else 0.0,
        "yaw_moment_mean": float(tau[:, 2].mean()),
        "yaw_moment_std": float(tau[:, 2].std()),
    }


def _evaluation(leader, sc, seeds: list[int], Q, R) -> dict:
    """Means over ``seeds`` of J2, the RMSEs after 30 s and the steady-state figures of :func:`_steady`."""
    trajs = rollouts(leader, sc, seeds)
    metrics = [run_metrics(t) for t in trajs]
    rows = [_steady(t, Q, R) for t in trajs]
    return {
        "J2": float(np.mean([m["J2"] for m in metrics])),
        **{key: float(np.mean([m[key] for m in metrics])) for key in RMSE_KEYS},
        **{key: float(np.mean([r[key] for r in rows])) for key in STEADY_KEYS},
    }


def leader_study(path: str, sc, seeds: list[int]) -> dict:
    """The heading diagnosis of the SB3 leader folder ``path``: acting every ``dt``, and (when its
    training control period is longer than ``dt``) held over that period."""
    meta = json.loads((Path(path) / "config.json").read_text())
    hp = meta["hyperparams"]
    env_kwargs = hp.get("env_kwargs") or {}
    period = env_kwargs.get("control_period", hp.get("control_period"))  # the latter: < 0.4
    k = 1 if period is None else int(round(period / sc.dt))
    Q, R = np.asarray(sc.Q), np.asarray(sc.R)
    if np.count_nonzero(Q - np.diag(np.diag(Q))) or np.count_nonzero(R - np.diag(np.diag(R))):
        raise ValueError(f"scenario {sc.name!r}: the heading share needs diagonal costs Q and R")
    out = {
        "model": path,
        "algo": meta["algo"],
        "training_seed": meta.get("seed"),
        "control_period": period,
        "obs_frame": env_kwargs.get("obs_frame", "world"),
        "steps": meta.get("steps"),
    }
    for label, hold in (("every_dt", 1), ("held_over_control_period", k))[: 2 if k > 1 else 1]:
        leader = SB3Leader.load(path)
        out[label] = _evaluation(leader if hold == 1 else Hold(leader, hold), sc, seeds, Q, R)
    out.setdefault("held_over_control_period", out["every_dt"])  # a leader acting every dt: the same run
    e, h = out["every_dt"], out["held_over_control_period"]
    print(
        f"{meta['algo']} {path}: heading RMSE after 30 s {e['rmse_heading_after_30s']:.2f} rad "
        f"(held {h['rmse_heading_after_30s']:.2f}), J2 {e['J2']:.0f} (held {h['J2']:.0f}); heading "
        f"{100 * e['heading_share']:.0f} % of theta'Q theta, theta'Q theta {100 * e['theta_share']:.0f} % of r2; "
        f"corr(N, theta_r) {e['yaw_feedback']:+.2f}, N {e['yaw_moment_mean']:+.2f} +- {e['yaw_moment_std']:.2f} N m",
        flush=True,
    )
    return out


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--models", required=True, help="comma list of SB3 leader folders")
    p.add_argument("--scenario", default="paper")
    p.add_argument("--seeds", default="0-9")
    p.add_argument("--out", default="results/bench_model_free_heading.json")


def run(args: argparse.Namespace) -> None:
    sc, seeds = load_scenario(args.scenario), parse_seeds(args.seeds)
    t0 = time.perf_counter()
    models = [leader_study(m.strip(), sc, seeds) for m in args.models.split(",") if m.strip()]
    result = {
        "machine": machine(),
        "scenario": sc.name,
        "seeds": seeds,
        "models": models,
        "wall_time_s": time.perf_counter() - t0,
    }
    out = write_json(args.out, result)
    print(f"wrote {out}")
