"""``train irl``'s held-out check and its guard: the logged numbers are the checkpoints' own, and the guard never
keeps weights that do worse on the held-out episodes."""

import csv
import warnings

import numpy as np
import pytest
import torch
import yaml

from stackelberg_irl.cli import main
from stackelberg_irl.experiments.evaluation import evaluate
from stackelberg_irl.experiments.training import LearningMadeWorse, checkpoint_meta, train_irl
from stackelberg_irl.vessel import IRLController, USVIRLConfig, value_error
from usv_envs import load_scenario
from usv_envs.seeds import heldout_seeds, training_seed


def _scenario(horizon=20.0) -> dict:
    cfg = yaml.safe_load(load_scenario("paper").to_yaml())
    cfg["horizon"] = horizon  # 20 s: three default episodes without the guard end worse than they started
    return cfg


def _heldout_J2(ctrl, sc, seed=0) -> float:
    runs = evaluate(ctrl, sc, heldout_seeds(seed, 2), compute="off")["runs"]
    return float(np.mean([r["J2"] for r in runs]))


def _rows(out):
    return list(csv.DictReader(open(out / "progress.csv")))


def test_heldout_seeds_are_training_seeds_no_episode_uses():
    assert heldout_seeds(2, 3) == [training_seed(2, 90_000 + i) for i in range(3)]
    with pytest.raises(ValueError, match="held-out episodes must be an integer in"):
        heldout_seeds(0, -1)
    with pytest.raises(ValueError, match="--episodes must be <= 90000"):
        train_irl(_scenario(), 90_001, out="unused")


def test_the_guard_keeps_the_best_weights_and_logs_their_own_heldout_numbers(tmp_path):
    sc = _scenario()
    out = tmp_path / "g"
    with warnings.catch_warnings():
        warnings.simplefilter("error", LearningMadeWorse)  # with the guard the result is never worse: no warning
        train_irl(sc, 3, 0, out, prior_gain=0.02)  # from this weak prior an episode is kept, another rejected
    rows = _rows(out)
    prior = IRLController(sc, USVIRLConfig(prior_gain=0.02))
    start = _heldout_J2(prior.copy(), sc)  # the prior's, evaluated independently
    assert checkpoint_meta(out / "model.pt")["start_J2"] == start
    previous = {"weights": prior.state()["weights"]}  # the prior: what episode 0 would replace
    kept = start
    for ep, row in enumerate(rows):
        path = out / "checkpoints" / f"episode_{ep:04d}.pt"
        ckpt = IRLController.load(path)
        # the logged value error and held-out J2 are those of the weights the checkpoint holds (the value error
        # first: the evaluation goes on learning, as the trained controller does)
        assert float(row["value_error"]) == pytest.approx(float(value_error(ckpt)[0]), rel=1e-12)
        assert float(row["heldout_J2"]) == pytest.approx(_heldout_J2(ckpt, sc), rel=1e-12)
        assert float(row["heldout_J2"]) <= kept  # never above the weights it replaced
        weights = torch.load(path, weights_only=True)["weights"]
        if row["accepted"] == "0":  # a rejected episode leaves the weights as they were
            assert float(row["heldout_J2"]) == kept
            for k in ("W1c", "W1a", "W2c", "W2a"):
                assert torch.equal(weights[k], previous["weights"][k])
        kept = float(row["heldout_J2"])
        previous = {"weights": weights}
    assert {r["accepted"] for r in rows} == {"0", "1"}  # both branches ran


def test_without_the_guard_a_run_that_ends_worse_warns_in_one_line(tmp_path, capsys):
    sc = _scenario()
    with pytest.warns(LearningMadeWorse) as caught:
        train_irl(sc, 3, 0, tmp_path / "n", guard=False)
    rows = _rows(tmp_path / "n")
    assert all(r["accepted"] == "1" for r in rows)
    assert float(rows[-1]["heldout_J2"]) > checkpoint_meta(tmp_path / "n" / "model.pt")["start_J2"]
    assert len(caught) == 1 and "\n" not in str(caught[0].message)
    path = tmp_path / "short.yaml"
    path.write_text(yaml.safe_dump(sc))
    argv = ["train", "irl", "--scenario", str(path), "--episodes", "3", "--no-guard", "--out", str(tmp_path / "c")]
    assert main(argv) == 0
    err = [line for line in capsys.readouterr().err.splitlines() if "warning" in line]
    assert len(err) == 1 and err[0].startswith("usv-stackelberg: warning: train irl: the trained weights do worse")


def test_no_heldout_episodes_means_no_check_and_no_guard(tmp_path):
    sc = _scenario(horizon=4.0)
    train_irl(sc, 2, 0, tmp_path / "z", heldout=0, prior_gain=0.3)
    rows = _rows(tmp_path / "z")
    assert [r["heldout_J2"] for r in rows] == ["", ""] and [r["accepted"] for r in rows] == ["1", "1"]
    assert all(float(r["value_error"]) > 0 for r in rows)
    assert IRLController.load(tmp_path / "z" / "model.pt").config.prior_gain == 0.3
    with pytest.raises(ValueError, match="trains with --heldout 0"):
        train_irl(sc, 3, 0, tmp_path / "z", resume=tmp_path / "z" / "last.pt", prior_gain=0.3)
    with pytest.raises(ValueError, match="trains with --prior-gain 0.3"):
        train_irl(sc, 3, 0, tmp_path / "z", resume=tmp_path / "z" / "last.pt", heldout=0, prior_gain=0.5)


def test_ls_monotone_reverts_exactly_the_runs_whose_new_value_is_higher_on_the_window():
    # policy iteration never raises the value: a run whose evaluation of its improved actor is higher, on
    # average over the window's interval starts, than the kept policy's value goes back to the kept policy
    from stackelberg_irl.laws import matrix_to_weights, monotone
    from stackelberg_irl.learner import IRLConfig

    kept = np.repeat(matrix_to_weights(np.diag([2.0, 1.0]))[None], 3, axis=0)
    phi = np.random.default_rng(0).normal(size=(3, 8, 3)) ** 2  # nonnegative squares: x1^2, x1 x2, x2^2 alike
    actor = np.repeat(matrix_to_weights(np.diag([1.5, 0.8]))[None], 3, axis=0)  # the improved actors
    first, reverted, state = monotone(kept, kept, None, phi, np.ones(3, bool))
    assert not reverted.any() and np.array_equal(first, kept)  # nothing to compare with yet
    new = np.stack([kept[0] * 1.1, kept[1] * 0.9, kept[2] * 1.1])  # runs 0 and 2 evaluate higher, run 1 lower
    W2c, reverted, state = monotone(new, actor, state, phi, np.array([True, True, False]))  # run 2 not solved
    assert reverted.tolist() == [True, False, False]
    np.testing.assert_array_equal(W2c[0], kept[0])  # run 0: the kept value again
    np.testing.assert_array_equal(W2c[1:], new[1:])
    np.testing.assert_array_equal(state[0][1], new[1])  # run 1's new value and actor are now the kept ones
    np.testing.assert_array_equal(state[1][1], actor[1])
    np.testing.assert_array_equal(state[1][0], kept[0])  # run 0 keeps the actor it reverts to
    with pytest.raises(ValueError, match="IRLConfig.ls_monotone must be true or false"):
        IRLConfig(ls_monotone=1)


def test_the_disturbance_splits_check_runs_the_kept_weights_frozen_and_logs_its_games_value_error(tmp_path):
    sc = _scenario(horizon=45.0)  # two 20 s windows; the first holds the transient and is left out
    out = tmp_path / "d"
    train_irl(sc, 2, 0, out, value_split="disturbance")
    rows = _rows(out)
    for ep, row in enumerate(rows):
        ckpt = IRLController.load(out / "checkpoints" / f"episode_{ep:04d}.pt")
        assert ckpt.split == "disturbance" and ckpt.config.probing == 0.3  # the split's defaults
        assert float(row["value_error"]) == pytest.approx(float(value_error(ckpt)[0]), rel=1e-12)
        assert float(row["heldout_J2"]) == pytest.approx(_heldout_J2(ckpt.copy(learning=False), sc), rel=1e-12)
    prior = float(value_error(IRLController(sc, ckpt.config))[0])
    assert rows[0]["accepted"] == "1" and float(rows[0]["value_error"]) != pytest.approx(prior)  # it learned


def test_the_learned_feedback_splits_prior_gain_is_refused_with_the_disturbance_split(tmp_path):
    with pytest.raises(ValueError, match=r"^--prior-gain is the learned-feedback split's initial gain"):
        train_irl("paper", 1, 0, tmp_path, value_split="disturbance", prior_gain=0.02)
    assert not (tmp_path / "progress.csv").exists()
