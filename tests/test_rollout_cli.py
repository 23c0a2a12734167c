"""Metrics on hand-made trajectories, and the command line."""

import json
import shutil

import numpy as np
import pytest

from stackelberg_irl.cli import main
from stackelberg_irl.experiments.controllers import CONTROLLERS, make_controller
from usv_envs.rollout import tracking_metrics


def _traj(n=101, dt=0.1):
    t = np.arange(n) * dt
    e = np.zeros((n, 3))
    e[:, 0] = 3.0
    e[:, 1] = 4.0  # |e_xy| = 5 everywhere
    e[:, 2] = np.where(t < 5.0, 0.2, -0.2)
    tau = np.zeros((n, 3))
    tau[1:] = [1.0, 2.0, 2.0]  # |tau|^2 = 9
    sat = np.zeros((n, 3), bool)
    sat[1:26, 0] = True
    return {"t": t, "e": e, "tau": tau, "leader_saturated": sat, "diverged": np.asarray(False)}


def test_run_metrics_transient_on_known_signals():
    from usv_envs.rollout import run_metrics, settling_time

    traj = _traj()
    n = len(traj["t"])
    traj["r2"] = np.full(n, 2.0)  # J2 = 2 * 10 s
    traj["tau_command"] = np.zeros((n, 3))
    traj["tau_command"][1:, 0] = 1.0
    traj["tau_command"][5, :] = [50.0, -60.0, 3.0]  # a command far above the force applied
    pos = np.hypot(traj["e"][:, 0], traj["e"][:, 1])
    m = run_metrics(traj)
    assert m["J2"] == pytest.approx(20.0)
    assert m["peak_command"] == [50.0, 60.0, 3.0] and m["peak_force"] == [1.0, 2.0, 2.0]
    assert m["saturated_time"] == pytest.approx(25 * 0.1)  # 25 saturated steps of dt = 0.1 s
    assert m["settling_time"] is None and settling_time(traj, threshold=6.0) == 0.0  # 5 m throughout
    e = traj["e"].copy()
    e[:, 0], e[:, 1] = np.where(traj["t"] < 4.0, 1.0, 0.05), 0.0  # 1 m, then 5 cm from t = 4 s on
    e[62, 0] = 0.2  # one excursion above 0.1 m at t = 6.2 s: settled from 6.3 s
    assert settling_time({**traj, "e": e}) == pytest.approx(6.3)
    assert m["rmse_position_after_30s"] is None  # a 10 s run has no steady state after 30 s
    assert pos.max() == pytest.approx(5.0)


def test_tracking_metrics_on_known_signals():
    m = tracking_metrics(_traj())
    assert m["rmse_position"] == pytest.approx(5.0)
    assert m["rmse_heading"] == pytest.approx(0.2)
    assert m["iae"] == pytest.approx(5.0 * 10.0)
    assert m["max_position_error"] == pytest.approx(5.0)
    assert m["control_energy"] == pytest.approx(9.0 * 10.0)
    assert m["saturation_fraction"] == pytest.approx(0.25)
    assert m["diverged"] is False
    late = tracking_metrics(_traj(), after=5.0)
    assert late["iae"] == pytest.approx(25.0)


def test_cli_scenarios(capsys):
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    assert "paper" in out and "waves" in out
    assert main(["scenarios", "current"]) == 0
    assert "type: current" in capsys.readouterr().out


def test_cli_simulate_writes_outputs(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", "--scenario", "calm", "--controller", "dob-smc", "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["controller"] == "dob-smc" and metrics["rmse_position_after_10s"] < 0.5
    assert (out / "trajectory.png").stat().st_size > 10_000
    rows = (out / "trajectory.csv").read_text().splitlines()
    assert len(rows) == 10_002


def test_cli_bad_input_is_a_one_line_error(tmp_path, capsys):
    assert main(["simulate", "--scenario", "nowhere", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("usv-stackelberg: error:") and "\n" not in err
    assert main(["simulate", "--controller", "pid"]) == 2  # a name that is none of what --controller takes
    err = capsys.readouterr().err.strip()
    assert "controller must be one of ['irl'," in err and "got 'pid'" in err and "\n" not in err
    assert main(["simulate", "--scenario", "stormy"]) == 2  # argparse's usage errors are one line too
    assert "\n" not in capsys.readouterr().err.strip()


@pytest.mark.slow
def test_reproduce_paper_writes_figures_and_metrics(tmp_path, capsys):
    out = tmp_path / "paper"
    assert main(["reproduce-paper", "--out", str(out)]) == 0
    for i, name in enumerate(("trajectories", "errors", "weights", "identifier", "inputs"), start=2):
        assert (out / f"fig{i}_{name}.png").stat().st_size > 20_000
    metrics = json.loads((out / "metrics.json").read_text())
    keys = {
        "J2",
        "rmse_position",
        "rmse_heading",
        "iae",
        "max_position_error",
        "control_energy",
        "saturation_fraction",
        "diverged",
        "rmse_position_after_10s",
        "rmse_position_after_30s",
    }
    for ctrl in (
        "irl",
        "dob-smc-paper",
        "irl-no-learning",
        "irl-nash",
        "irl-commitment",
        "irl-backstepping",
        "dob-smc",
    ):
        assert keys <= set(metrics[ctrl]) and metrics[ctrl]["diverged"] is False
    # the paper's claim holds against its own comparison (docs/method.md's gains), not against the matched DOB-SMC
    assert metrics["irl"]["rmse_position_after_10s"] < metrics["dob-smc-paper"]["rmse_position_after_10s"]
    assert metrics["dob-smc"]["rmse_position_after_30s"] < metrics["irl"]["rmse_position_after_30s"]
    # the perfect-knowledge optimum of this episode: the independent value 3761.7 (0.1 s forces) within 0.5 %
    assert metrics["optimum"]["J2_optimal"] == pytest.approx(3761.7, rel=5e-3)
    for ctrl in ("irl", "dob-smc-paper", "dob-smc"):
        m = metrics[ctrl]
        assert m["regret"] == pytest.approx(m["J2"] / metrics["optimum"]["J2_optimal"] - 1.0) and m["regret"] > 0.2
    md = (out / "metrics.md").read_text()
    assert "| position RMSE after 10 s (m) |" in md and "dob-smc" in md and "| regret to the optimum" in md


def _short_yaml(tmp_path, horizon=4.0, exact=False):
    import yaml

    from usv_envs import load_scenario

    cfg = yaml.safe_load(load_scenario("paper").to_yaml())
    cfg["horizon"] = horizon
    if exact:  # the paper's exact experiment (what nmpc-oracle can know)
        cfg["randomize"] = {}
    path = tmp_path / "short.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return str(path)


def test_train_resume_is_bit_identical_to_an_uninterrupted_run(tmp_path):
    import torch

    sc = _short_yaml(tmp_path)
    full, part = tmp_path / "full", tmp_path / "part"
    assert main(["train", "irl", "--scenario", sc, "--seed", "3", "--episodes", "3", "--out", str(full)]) == 0
    assert main(["train", "irl", "--scenario", sc, "--seed", "3", "--episodes", "2", "--out", str(part)]) == 0
    args = ["train", "irl", "--scenario", sc, "--seed", "3", "--episodes", "3", "--out", str(part)]
    assert main([*args, "--resume", str(part / "last.pt")]) == 0
    a = torch.load(full / "model.pt", weights_only=True)
    b = torch.load(part / "model.pt", weights_only=True)
    for k in ("W1c", "W1a", "W2c", "W2a"):
        assert torch.equal(a["weights"][k], b["weights"][k])
    assert torch.equal(a["identifier"], b["identifier"])
    rows = (part / "progress.csv").read_text().splitlines()
    assert len(rows) == 4 and rows[0].startswith("episode,env_seed")
    # the training episodes' env seeds are usv_envs.seeds.training_seed(3, episode): never an evaluation seed
    assert [int(r.split(",")[1]) for r in rows[1:]] == [1_300_000, 1_300_001, 1_300_002]
    assert (full / "checkpoints" / "episode_0002.pt").is_file()
    assert any((full / "tensorboard").rglob("events.out.tfevents.*"))
    # resuming with another seed is refused
    assert main([*args[:5], "4", *args[6:], "--resume", str(part / "last.pt")]) == 2
    # a kill between the checkpoint and its CSV row (the row lost), or a row beyond the checkpoint (a kill
    # before the checkpoint, in older versions): after --resume every episode has exactly one row
    text = (part / "progress.csv").read_text().splitlines()
    (part / "progress.csv").write_text("\n".join(text[:-1]) + "\n")  # episode 2's row lost
    shutil.copy(part / "checkpoints" / "episode_0002.pt", part / "resume.pt")
    args4 = ["train", "irl", "--scenario", sc, "--seed", "3", "--episodes", "4", "--out", str(part)]
    assert main([*args4, "--resume", str(part / "resume.pt")]) == 0
    eps = [r.split(",")[0] for r in (part / "progress.csv").read_text().splitlines()[1:]]
    assert eps == ["0", "1", "2", "3"]
    with open(part / "progress.csv", "a") as f:
        f.write(text[-1].replace("2,", "4,", 1) + "\n")  # a stray row of an episode the checkpoint lacks
    args5 = ["train", "irl", "--scenario", sc, "--seed", "3", "--episodes", "5", "--out", str(part)]
    assert main([*args5, "--resume", str(part / "last.pt")]) == 0
    eps = [r.split(",")[0] for r in (part / "progress.csv").read_text().splitlines()[1:]]
    assert eps == ["0", "1", "2", "3", "4"]


def test_evaluate_writes_the_documented_json(tmp_path, capsys):
    sc = _short_yaml(tmp_path)
    out = tmp_path / "eval.json"
    assert main(["evaluate", "--controller", "dob-smc", "--scenario", sc, "--seeds", "0-2", "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    assert res["controller"] == "dob-smc" and [r["seed"] for r in res["runs"]] == [0, 1, 2]
    run_keys = {
        "seed",
        "rmse_position",
        "rmse_heading",
        "iae",
        "max_position_error",
        "control_energy",
        "saturation_fraction",
        "diverged",
    }
    assert run_keys <= set(res["runs"][0])
    assert res["summary"]["rmse_position"]["mean"] == pytest.approx(np.mean([r["rmse_position"] for r in res["runs"]]))
    model = tmp_path / "m"
    assert main(["train", "irl", "--scenario", sc, "--episodes", "1", "--out", str(model)]) == 0
    assert (
        main(
            [
                "evaluate",
                "--controller",
                "irl",
                "--model",
                str(model / "model.pt"),
                "--scenario",
                sc,
                "--seeds",
                "0,1",
                "--json",
                str(out),
            ]
        )
        == 0
    )
    assert len(json.loads(out.read_text())["runs"]) == 2


@pytest.mark.parametrize("name", [c for c in CONTROLLERS if c not in ("ppo", "sac")])
def test_every_controller_name_evaluates_with_j2_and_simulates(name, tmp_path):
    # J2 of each run is the leader's game cost int r2 dt of that run (checked against the trajectory)
    from usv_envs.rollout import leader_cost, rollout

    sc = _short_yaml(tmp_path, exact=name == "nmpc-oracle")
    out = tmp_path / "eval.json"
    assert main(["evaluate", "--controller", name, "--scenario", sc, "--seeds", "0", "--json", str(out)]) == 0
    run = json.loads(out.read_text())["runs"][0]
    assert run["J2"] == pytest.approx(leader_cost(rollout(make_controller(name, sc), sc, seed=0)), rel=1e-12)
    assert main(["simulate", "--controller", name, "--scenario", sc, "--out", str(tmp_path / "sim")]) == 0
    assert "J2" in json.loads((tmp_path / "sim" / "metrics.json").read_text())


def test_train_progress_has_j2_and_the_commitment_leader_trains(tmp_path):
    import csv

    sc = _short_yaml(tmp_path)
    out = tmp_path / "c"
    assert (
        main(
            [
                "train",
                "irl",
                "--scenario",
                sc,
                "--episodes",
                "2",
                "--leader",
                "commitment",
                "--probing",
                "1.0",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    rows = list(csv.DictReader(open(out / "progress.csv")))
    assert len(rows) == 2 and all(float(r["J2"]) > 0 for r in rows)
    from stackelberg_irl.vessel import IRLController

    ctrl = IRLController.load(out / "model.pt")
    assert ctrl.config.learner.leader == "commitment" and ctrl.config.probing == 1.0


@pytest.mark.parametrize(
    "argv, message",
    [
        (["evaluate", "--controller", "irl", "--seeds", "0-x"], "--seeds"),
        (["evaluate", "--controller", "irl", "--model", "/nonexistent.pt"], "no such file"),
        (["evaluate", "--controller", "dob-smc", "--scenario", "stormy"], "built-in name"),
        (["train", "dqn", "--episodes", "1"], "train: argument {irl,ppo,sac}: invalid choice: 'dqn'"),
        (["train", "irl", "--steps", "100"], "unrecognized arguments: --steps 100"),
        (["train", "ppo", "--episodes", "3"], "unrecognized arguments: --episodes 3"),
        (["train", "ppo", "--resume", "/nonexistent"], "not a training state folder"),
        (["train", "sac", "--leader", "nash"], "unrecognized arguments: --leader nash"),
        (["evaluate", "--controller", "pid"], "a reference 'module:factory' or an installed plugin"),
        (["benchmark", "--seeds"], "benchmark: argument --seeds: expected one argument"),
        (["train", "irl", "--seed", "-1"], "argument --seed: expected an integer >= 0, got -1"),
        (["simulate", "--seed", "-1"], "argument --seed: expected an integer >= 0, got -1"),
        (["train", "irl", "--episodes", "0"], "argument --episodes: expected an integer >= 1, got 0"),
        (["train", "irl", "--episodes", "100001"], "offset must be an integer in [0, 100000)"),
        (["evaluate", "--controller", "dob-smc", "--seeds", "0-100000000"], "asks for more than 100,000 seeds"),
        (["benchmark", "--controllers", ","], "--controllers must name at least one"),
        (["simulate", "--out", "/etc/hostname"], "is a file, not a folder"),
        (["simulate", "--out", "/etc/hostname/sub"], "/etc/hostname is a file, not a folder"),
        (["evaluate", "--controller", "dob-smc", "--json", "/tmp"], "--json /tmp: is a folder, not a file"),
        (["train", "ppo", "--hyperparams", "/nonexistent.yml"], "/nonexistent.yml"),
    ],
)
def test_bad_cli_input_is_a_one_line_error_with_status_2(argv, message, capsys):
    # argparse's own usage errors too: one line, status 2, no usage dump
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("usv-stackelberg: error:") and message in err and "\n" not in err


def test_cli_version_and_per_algorithm_train_help(capsys):
    import usv_envs

    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0 and capsys.readouterr().out.strip() == f"usv-stackelberg {usv_envs.__version__}"
    with pytest.raises(SystemExit):
        main(["train", "irl", "--help"])
    text = capsys.readouterr().out
    assert "--episodes" in text and "--hyperparams" not in text  # each algorithm lists its own flags
    with pytest.raises(SystemExit):
        main(["train", "ppo", "--help"])
    text = capsys.readouterr().out
    assert "--hyperparams" in text and "--episodes" not in text


@pytest.mark.filterwarnings("ignore::stackelberg_irl.experiments.training.LearningMadeWorse")  # no guard here
def test_averaged_training_starts_each_episode_from_the_running_mean_and_resumes_bit_identically(tmp_path):
    # the running mean (a decreasing step): after episode k the next start is start + (end - start) / (k + 1);
    # checked exactly: the update rule, the checkpoint and the resume
    import torch

    from stackelberg_irl.experiments.training import train_irl
    from stackelberg_irl.vessel import IRLController

    sc = _short_yaml(tmp_path, horizon=20.0)
    starts, ends = [], []

    def record(ctrl):
        ends.append({k: v.copy() for k, v in ctrl.learner.state_dict().items() if k.startswith("W")})
        starts.append({k: v.copy() for k, v in ctrl._initial[0].items() if k.startswith("W")})

    cfg = IRLController(sc).config.__class__(probing=1.0)
    train_irl(sc, 3, 5, tmp_path / "avg", on_episode=record, config=cfg, average=True, guard=False)  # every result kept
    prior = IRLController(sc, cfg)._initial[0]
    previous = {k: prior[k] for k in ends[0]}
    for k_ep, (start, end) in enumerate(zip(starts, ends)):
        for name in end:
            np.testing.assert_allclose(
                start[name], previous[name] + (end[name] - previous[name]) / (k_ep + 1), rtol=0, atol=1e-12
            )
        previous = start
    # the average lags the episodes' ends (the learning moved the weights in a later episode)
    assert any(not np.allclose(e[k], s[k]) for e, s in zip(ends[1:], starts[1:]) for k in e)
    saved = torch.load(tmp_path / "avg" / "model.pt", weights_only=True)
    np.testing.assert_array_equal(saved["weights"]["W2c"].numpy(), starts[-1]["W2c"])
    # a resumed averaged run continues bit for bit; resuming without --average is refused
    part = tmp_path / "part"
    base = ["train", "irl", "--scenario", sc, "--seed", "5", "--probing", "1", "--no-guard", "--out", str(part)]
    assert main([*base, "--episodes", "2", "--average"]) == 0
    assert main([*base, "--episodes", "3", "--resume", str(part / "last.pt")]) == 2
    assert main([*base, "--episodes", "3", "--average", "--resume", str(part / "last.pt")]) == 0
    b = torch.load(part / "model.pt", weights_only=True)
    for k in ("W1c", "W1a", "W2c", "W2a"):
        assert torch.equal(saved["weights"][k], b["weights"][k])


def test_end_episode_step_is_checked():
    from stackelberg_irl.vessel import IRLController

    ctrl = IRLController()
    for bad in (0.0, -0.5, 1.5, float("nan")):
        with pytest.raises(ValueError, match="step"):
            ctrl.end_episode(bad)
