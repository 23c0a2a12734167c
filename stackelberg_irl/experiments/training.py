"""Training the IRL controller over episodes: progress log, TensorBoard, checkpoints, resume.

:func:`train_irl` runs ``episodes`` episodes of online learning on a scenario (episode ``i``
on env seed ``usv_envs.seeds.training_seed(seed, i)``, at and above 1,000,000, so no training
episode is an evaluation episode), each starting from the weights the previous one ended with.
After every episode it appends a row to ``progress.csv``, writes TensorBoard scalars
(``train/...``) and an atomic checkpoint (``checkpoints/episode_NNNN.pt`` and ``last.pt``);
``resume`` continues from such a checkpoint and gives the numbers of an uninterrupted run.
``average`` (``train irl --average``) starts each episode from the running mean of the weights the
episodes ended with (a decreasing step 1/(k+1) toward each episode's result), which makes the learned
value settle over randomized episodes (docs/findings.md).

**The held-out check and the guard.** Before the first episode and after each one, the weights the next
episode would start from run ``heldout`` held-out episodes of the same scenario (env seeds
:func:`usv_envs.seeds.heldout_seeds`: training seeds no training episode uses, the same ones every time,
so two checks are paired), as the trained controller is used afterwards (its own settings: it goes on
learning within the episode when ``learning`` is on), except the disturbance split's, which runs the weights
frozen (:func:`checks_frozen`). ``progress.csv`` logs their mean J2
(``heldout_J2``) and position RMSE after 30 s, and the learned leader value's ``value_error`` against its
game's analytic value (:func:`stackelberg_irl.vessel.value_error`; empty for the backstepping split).
With ``guard`` (the default) an episode's result whose held-out J2 is higher than that of the weights it
would replace is rejected: the next episode starts from the weights kept so far (``accepted`` 0; with
``average`` the running mean's step 1/(k+1) counts every episode, kept or not). A run
whose final held-out J2 is above the start's (possible only without the guard) ends with one warning line
(:class:`LearningMadeWorse`).
"""

from __future__ import annotations

import csv
import json
import math
import time
import warnings
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
from torch.utils.tensorboard import SummaryWriter

from usv_envs.files import atomic_write_text
from usv_envs.rollout import rollout, rollouts, run_metrics
from usv_envs.scenario import load_scenario
from usv_envs.seeds import HELDOUT_OFFSET, heldout_seeds, training_seed

from ..vessel import IRLController, USVIRLConfig, read_checkpoint, value_error

__all__ = ["HELDOUT_EPISODES", "PROGRESS_COLUMNS", "LearningMadeWorse", "checkpoint_meta", "train_irl"]

ENV_SEEDS = "training_seed"  # the checkpoints' record of how episodes map to env seeds (usv_envs.seeds)
PROGRESS_COLUMNS = (
    "J2",
    "rmse_position",
    "rmse_position_after_10s",
    "rmse_position_after_30s",
    "rmse_heading",
    "iae",
    "max_position_error",
    "control_energy",
    "saturation_fraction",
    "settling_time",
    "saturated_time",
    "diverged",
    "norm_W1c",
    "norm_W1a",
    "norm_W2c",
    "norm_W2a",
    "value_error",
    "heldout_J2",
    "heldout_rmse_position_after_30s",
    "accepted",
)
HELDOUT_EPISODES = 2  # held-out episodes per check (train irl --heldout)


class LearningMadeWorse(UserWarning):
    """A training run's final weights do worse on its held-out episodes than the weights it started from."""


def heldout_check(ctrl: IRLController, sc, seeds: list[int], on_step=None) -> dict:
    """The held-out check of the weights ``ctrl``'s next episode starts from (module docstring): a copy of
    it (its own settings; the disturbance split's frozen, :func:`checks_frozen`) on the episodes ``seeds``,
    batched. Returns ``heldout_J2`` (the mean; infinite when a run diverged), ``heldout_rmse_position_after_30s``
    (the mean, None without runs that long) and ``value_error`` (None for the backstepping split); all None
    without seeds."""
    copy = ctrl.copy(learning=False if checks_frozen(ctrl) else None)
    error = float(value_error(copy)[0]) if copy.split != "backstepping" else None
    if not seeds:
        return {"value_error": error, "heldout_J2": None, "heldout_rmse_position_after_30s": None}
    runs = [run_metrics(t) for t in rollouts(copy, sc, seeds, on_step=on_step)]
    J2 = math.inf if any(r["diverged"] for r in runs) else float(np.mean([r["J2"] for r in runs]))
    late = [r["rmse_position_after_30s"] for r in runs if r["rmse_position_after_30s"] is not None]
    rmse = float(np.mean(late)) if late and len(late) == len(runs) else None
    return {"value_error": error, "heldout_J2": J2, "heldout_rmse_position_after_30s": rmse}


def checks_frozen(ctrl: IRLController) -> bool:
    """Whether the held-out check runs ``ctrl``'s weights frozen: for the disturbance split (it probes while it
    learns, and its in-episode learning moves held-out J2 by more than an episode's improvement: docs/findings.md),
    not for the others (they run as the trained controller is used afterwards)."""
    return ctrl.split == "disturbance"


def checkpoint_meta(path) -> dict:
    """The ``{"episode", "seed"}`` record of a training checkpoint."""
    extra = read_checkpoint(path).get("extra")
    if not isinstance(extra, dict) or "episode" not in extra:
        raise ValueError(f"{path}: not a training checkpoint (no episode number)")
    ep = extra["episode"]
    if not isinstance(ep, int) or isinstance(ep, bool) or ep < 0:
        raise ValueError(f"{path}: its episode number must be an integer >= 0, got {ep!r}")
    return extra


def train_irl(
    scenario="paper",
    episodes: int = 5,
    seed: int = 0,
    out: str | Path = "runs/train",
    leader: str = "stackelberg",
    resume: str | Path | None = None,
    *,
    on_step: Callable[[], object] | None = None,
    probing: float | None = None,
    value_split: str = "learned-feedback",
    on_episode: Callable[[IRLController], object] | None = None,
    config: USVIRLConfig | None = None,
    average: bool = False,
    guard: bool = True,
    heldout: int = HELDOUT_EPISODES,
    prior_gain: float | None = None,
) -> IRLController:
    """Train for ``episodes`` episodes (see the module docstring); returns the trained controller,
    also written to ``out/model.pt``. ``probing`` (N): the exploration amplitude of the training
    episodes (:class:`USVIRLConfig`; None: the split's default, :meth:`USVIRLConfig.for_split`); the saved
    model keeps it, and it acts only while learning. ``on_episode(controller)`` is called after each episode
    (its weights kept). ``config``: the whole
    controller configuration instead of ``leader``, ``probing`` and ``value_split`` (a fresh run only).
    ``average``: each episode starts from the running average of the weights the episodes ended with
    (:meth:`IRLController.end_episode` with step ``1/(k+1)`` after episode ``k``: a decreasing step,
    the average fed back as the next start), so the weights settle as episodes accumulate;
    ``progress.csv`` then logs those averages. ``heldout``: the held-out episodes of each check (0: no
    check, and then no guard); ``guard``: reject an episode's result that does worse on them (module
    docstring). ``prior_gain``: the learned-feedback split's initial theta gain
    (:class:`USVIRLConfig`; None: its default)."""
    sc = load_scenario(scenario)
    if episodes < 1:
        raise ValueError(f"--episodes must be >= 1, got {episodes}")
    training_seed(seed, episodes - 1)  # a bad seed or too many episodes is an error before anything is written
    if episodes > HELDOUT_OFFSET:
        raise ValueError(
            f"--episodes must be <= {HELDOUT_OFFSET} (the held-out episodes' env seeds follow), got {episodes}"
        )
    if prior_gain is not None and value_split == "disturbance":
        raise ValueError(
            "--prior-gain is the learned-feedback split's initial gain; the disturbance split starts from its game's "
            "leader for a stiffer Q (DisturbanceConfig.prior_q_scale, in config)"
        )
    held = heldout_seeds(seed, heldout)
    if not isinstance(guard, bool):
        raise ValueError(f"train_irl: guard must be true or false, got {guard!r}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    start = 0
    if resume:
        if config is not None:
            raise ValueError("train_irl: a resumed run keeps its saved configuration; config is for a fresh run")
        ctrl = IRLController.load(resume, learning=True, scenario=sc)
        meta = checkpoint_meta(resume)
        if meta.get("seed") != seed:
            raise ValueError(f"--resume {resume} was trained with --seed {meta.get('seed')}, not {seed}")
        if meta.get("env_seeds") != ENV_SEEDS:
            raise ValueError(
                f"--resume {resume} was trained on env seeds seed + episode (before 0.4), which overlap "
                f"the evaluation seeds; start a fresh run"
            )
        if "kept_J2" not in meta:
            raise ValueError(
                f"--resume {resume}: a checkpoint of a version before the held-out check; start a fresh run"
            )
        saved = ctrl.config
        for flag, given, kept in (
            ("--leader", leader, saved.learner.leader),
            ("--probing", saved.probing if probing is None else probing, saved.probing),
            ("--value-split", value_split, saved.value_split),
            ("--prior-gain", saved.prior_gain if prior_gain is None else prior_gain, saved.prior_gain),
            ("--average", average, bool(meta.get("average", False))),
            ("--heldout", heldout, meta.get("heldout")),
            ("--guard/--no-guard", guard, meta.get("guard")),
        ):
            if given != kept:
                raise ValueError(f"--resume {resume} trains with {flag} {kept!r} (its saved settings), not {given!r}")
        start = int(meta["episode"]) + 1
        if start >= episodes:
            raise ValueError(
                f"--resume {resume} already holds episode {start - 1}; --episodes {episodes} leaves "
                f"nothing to train (ask for more episodes)"
            )
    else:
        base = USVIRLConfig.for_split(value_split)  # the split's defaults (its learner, its probing)
        if config is None:
            config = replace(
                base,
                learner=replace(base.learner, leader=leader),
                probing=base.probing if probing is None else probing,
                prior_gain=base.prior_gain if prior_gain is None else prior_gain,
            )
        elif (leader, probing, value_split, prior_gain) != ("stackelberg", None, "learned-feedback", None):
            raise ValueError("train_irl: pass leader, probing, value_split and prior_gain inside config, not beside it")
        ctrl = IRLController(sc, config)
    if resume:
        kept_J2, start_J2, last_rmse = meta["kept_J2"], meta["start_J2"], meta["last_rmse"]
    else:  # the starting weights' check: the guard's first reference and the warning's
        first = heldout_check(ctrl, sc, held, on_step)
        kept_J2 = start_J2 = first["heldout_J2"]
        last_rmse = first["heldout_rmse_position_after_30s"]
    run_name = f"{sc.name}__irl__{seed}__{time.strftime('%Y%m%d-%H%M%S')}"
    atomic_write_text(
        out / "config.json",
        json.dumps(
            {
                "scenario": sc.config,
                "irl": ctrl.config.to_dict(),
                "seed": seed,
                "average": average,
                "heldout_seeds": held,
                "guard": guard,
            },
            indent=2,
        )
        + "\n",
    )
    csv_path = out / "progress.csv"
    new_csv = not csv_path.exists() or start == 0
    header = ["episode", "env_seed", *PROGRESS_COLUMNS]
    if not new_csv:
        with open(csv_path, newline="") as f:
            first = next(csv.reader(f), None)
        if first != header:
            raise ValueError(
                f"{csv_path}: its columns are not this version's ({', '.join(header)}); resume into a "
                f"fresh --out folder, or move the old progress.csv away"
            )
        # a row written after the checkpoint it belongs to was lost (a kill in between) would appear twice:
        # keep only the rows of the episodes the checkpoint holds
        with open(csv_path, newline="") as f:
            rows = list(csv.reader(f))
        kept = [rows[0]] + [r for r in rows[1:] if r and r[0].isdigit() and int(r[0]) < start]
        saved = meta.get("progress_row")  # the checkpoint carries its own row: a kill before it was written
        if saved is not None and not any(r[0] == str(start - 1) for r in kept[1:]):
            kept.append([str(x) for x in saved])
        if kept != rows:
            atomic_write_text(csv_path, "".join(",".join(r) + "\n" for r in kept))
    writer = SummaryWriter(log_dir=str(out / "tensorboard" / run_name))
    with open(csv_path, "w" if new_csv else "a", newline="") as f:
        w = csv.writer(f)
        if new_csv:
            w.writerow(header)
        for ep in range(start, episodes):
            ctrl.reset()
            traj = rollout(ctrl, sc, seed=training_seed(seed, ep), on_step=on_step)
            previous = ctrl._initial
            ctrl.end_episode(1.0 / (ep + 1) if average else 1.0)
            check = heldout_check(ctrl, sc, held, on_step)
            accepted = not (guard and held and not check["heldout_J2"] <= kept_J2)
            if accepted:
                kept_J2 = check["heldout_J2"]
            else:  # the episode's result does worse on the held-out episodes: keep the weights it would replace
                ctrl._initial = previous
                check = heldout_check(ctrl, sc, [], None) | {"heldout_J2": kept_J2}
                check["heldout_rmse_position_after_30s"] = last_rmse
            last_rmse = check["heldout_rmse_position_after_30s"]
            if on_episode is not None:
                on_episode(ctrl)
            kept = ctrl._initial[0]  # the weights the next episode starts from (what the checkpoint holds)
            norms = {f"norm_{k}": float(np.linalg.norm(kept[k])) for k in ("W1c", "W1a", "W2c", "W2a")}
            row = {**run_metrics(traj), **norms, **check, "accepted": int(accepted)}
            line = [ep, training_seed(seed, ep), *("" if row[c] is None else row[c] for c in PROGRESS_COLUMNS)]
            record = {
                "episode": ep,
                "seed": seed,
                "env_seeds": ENV_SEEDS,
                "average": average,
                "heldout": heldout,
                "guard": guard,
                "kept_J2": kept_J2,
                "start_J2": start_J2,
                "last_rmse": last_rmse,
                "progress_row": [str(x) for x in line],
            }
            ctrl.save(out / "checkpoints" / f"episode_{ep:04d}.pt", extra=record)  # the checkpoint first, then
            ctrl.save(out / "last.pt", extra=record)  # its row (a resume restores a row a kill left unwritten)
            w.writerow(line)
            f.flush()
            for k, v in row.items():
                if isinstance(v, list):  # per axis (peak_command, peak_force)
                    for axis, x in zip("XYN", v):
                        writer.add_scalar(f"train/{k}_{axis}", float(x), ep)
                elif v is not None:
                    writer.add_scalar(f"train/{k}", float(v), ep)
    writer.close()
    final = {"episode": episodes - 1, "seed": seed, "env_seeds": ENV_SEEDS, "average": average}
    final.update(heldout=heldout, guard=guard, kept_J2=kept_J2, start_J2=start_J2, last_rmse=last_rmse)
    ctrl.save(out / "model.pt", extra=final)
    if held and not kept_J2 <= start_J2:
        warnings.warn(
            f"train irl: the trained weights do worse on the {len(held)} held-out episodes than the starting ones "
            f"(mean J2 {kept_J2:.6g} against {start_J2:.6g}); {out / 'progress.csv'} shows the episodes",
            LearningMadeWorse,
            stacklevel=2,
        )
    return ctrl
