"""The benchmark grid end to end, its report, model mismatch, and the Ray executor."""

import json

import numpy as np
import pytest
import yaml
from conftest import write_short_scenarios

from stackelberg_irl.cli import main
from stackelberg_irl.experiments.benchmark import Cell, make_cells, report_markdown, run_benchmark, variant_scenario
from usv_envs import load_scenario


@pytest.fixture(scope="module")
def scenarios(tmp_path_factory):
    return write_short_scenarios(tmp_path_factory.mktemp("sc"), ("paper", "gusts"), horizon=3.0)


def test_benchmark_2x2x2_end_to_end(tmp_path, scenarios, capsys):
    out = tmp_path / "bench"
    argv = [
        "benchmark",
        "--controllers",
        "irl,dob-smc",
        "--scenarios",
        ",".join(scenarios),
        "--seeds",
        "0,1",
        "--workers",
        "2",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    res = json.loads((out / "results.json").read_text())
    assert len(res["runs"]) == 8
    assert {(r["controller"], r["scenario_name"], r["seed"]) for r in res["runs"]} == {
        (c, s, k) for c in ("irl", "dob-smc") for s in ("paper", "gusts") for k in (0, 1)
    }
    gusts = [r for r in res["runs"] if r["scenario_name"] == "gusts" and r["controller"] == "dob-smc"]
    assert gusts[0]["rmse_position"] != gusts[1]["rmse_position"]  # the seeds differ
    s = res["summary"]["paper"]["nominal"]["dob-smc"]["rmse_position"]
    vals = [r["rmse_position"] for r in res["runs"] if r["scenario_name"] == "paper" and r["controller"] == "dob-smc"]
    assert s["mean"] == pytest.approx(np.mean(vals)) and s["worst"] == max(vals)
    md = (out / "report.md").read_text()
    assert "## paper / nominal" in md and "## gusts / nominal" in md and "**" in md
    for png in ("error_distributions.png", "trajectories.png"):
        assert (out / png).stat().st_size > 10_000


def test_report_marks_the_best_mean_and_what_is_significant():
    # five paired seeds: b is worse than a by 1.0 on every seed (p = 1/32, significant); c differs from a by
    # +-0.5 (not significant: a dagger). A sixth seed only b has must not be paired with anything.
    from stackelberg_irl.experiments.benchmark import bootstrap_ci, paired_p_value, results_summary, significantly_worse

    runs = []
    rows = [(1.0, 2.0, 1.5), (2.0, 3.0, 1.5), (3.0, 4.0, 3.5), (4.0, 5.0, 3.5), (5.0, 6.0, 5.0)]
    for seed, (a, b, c) in enumerate(rows):
        for name, v in (("a", a), ("b", b), ("c", c)):
            runs.append(
                {
                    "scenario_name": "s",
                    "variant": "nominal",
                    "controller": name,
                    "seed": seed,
                    "rmse_position": v,
                    "diverged": False,
                    "peak_command": [v, 2 * v, 3 * v],
                }
            )
    summary = results_summary(runs)
    cell = summary["s"]["nominal"]["a"]["rmse_position"]
    assert cell["mean"] == pytest.approx(3.0) and cell["values"] == [1.0, 2.0, 3.0, 4.0, 5.0]
    assert cell["ci95"] == list(bootstrap_ci(cell["values"])) and 1.0 <= cell["ci95"][0] < 3.0 < cell["ci95"][1] <= 5
    assert summary["s"]["nominal"]["b"]["peak_command_Y"]["mean"] == pytest.approx(8.0)
    md = report_markdown(summary, "cmd")
    row = next(line for line in md.splitlines() if line.startswith("| position RMSE (m) |"))
    a, b, c = (x.strip() for x in row.strip("|").split("|")[1:])
    assert a.startswith("**3 [") and "†" not in b and c.endswith("†")
    assert "| peak commanded sway force (N) |" in md and "## What this shows" in md
    # the exact sign-flip test: all-positive differences on n seeds have p = 2^-n
    assert paired_p_value([1.0, 1.0, 1.0]) == pytest.approx(1 / 8) and paired_p_value([1.0] * 5) == pytest.approx(
        1 / 32
    )
    assert paired_p_value([1.0, -1.0, 1.0, -1.0]) > 0.5
    # pairing by seed: values on different seeds are not paired
    x = {"values": [1.0, 2.0, 3.0], "seeds": [0, 1, 2]}
    y = {"values": [9.0, 9.0, 9.0], "seeds": [3, 4, 5]}
    assert significantly_worse(x, y) is None
    assert bootstrap_ci([4.0, 4.0]) == (4.0, 4.0)


def test_settling_time_of_a_diverged_run_is_none():
    from usv_envs.rollout import settling_time

    t = np.arange(5) * 0.1
    e = np.zeros((5, 3))
    e[-1, 0] = np.nan
    assert settling_time({"t": t, "e": e, "diverged": np.asarray(True)}) is None
    assert settling_time({"t": t, "e": e, "diverged": np.asarray(False)}) is None  # NaN is not "below"


def test_mismatch_scales_the_plant_not_the_nominal_model():
    base = load_scenario("paper")
    heavy = variant_scenario("paper", "mass+20%")
    np.testing.assert_allclose(heavy.vessel.mass_matrix, 1.2 * base.vessel.mass_matrix)
    np.testing.assert_allclose(heavy.nominal.mass_matrix, base.nominal.mass_matrix)
    assert heavy.nominal.damping_name == "none"
    soft = variant_scenario("paper", "damping-20%")
    assert soft.vessel.damping_scale == pytest.approx(0.8) and soft.nominal.damping_scale == 1.0
    cells = make_cells(["dob-smc"], ["paper"], [0, 1], mismatch=True)
    assert len(cells) == 10 and sum(c.keep_path for c in cells) == 1


def test_bad_grids_are_clear_errors(scenarios):
    with pytest.raises(ValueError, match="needs a trained model"):
        make_cells(["ppo"], [scenarios[0]], [0])  # a file reusing the name 'paper' gets no shipped model
    with pytest.raises(ValueError, match="^--controllers: controller must be one of .*, got 'pid'"):
        make_cells(["pid"], ["paper"], [0])
    with pytest.raises(ValueError, match="built-in name"):
        make_cells(["irl"], ["stormy"], [0])
    with pytest.raises(ValueError, match="executor"):
        run_benchmark([], executor="dask")


@pytest.mark.slow
def test_ray_executor_gives_the_same_numbers_as_the_local_one(scenarios):
    pytest.importorskip("ray")
    cells = [Cell(c, s, k) for c in ("irl", "dob-smc") for s in scenarios for k in (0, 1)]
    local = run_benchmark(cells, "local", workers=1)
    ray_results = run_benchmark(cells, "ray", workers=2)
    assert ray_results == local


def test_adversarial_robustness_cells(tmp_path, scenarios):
    from usv_envs.rollout import leader_cost, rollout

    out = tmp_path / "adv"
    argv = [
        "benchmark",
        "--controllers",
        "dob-smc",
        "--scenarios",
        scenarios[0],
        "--seeds",
        "0",
        "--adversary-steps",
        "600",
        "--workers",
        "1",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    res = json.loads((out / "results.json").read_text())
    adv = [r for r in res["runs"] if "adversarial" in r]
    assert len(adv) == 1 and len(res["runs"]) == 2
    a = adv[0]["adversarial"]
    assert a["cost_ratio"] == pytest.approx(a["leader_cost_adversarial"] / a["leader_cost"])
    assert a["follower_energy"] > 0  # the adversary pushed
    assert a["objective"] == "leader-cost"  # the default: it maximizes the leader's J2
    # the adversary trains on its own episodes, never on the evaluation episode (seed 0)
    from baselines.sb3 import ADVERSARY_ENVS
    from usv_envs.seeds import TRAINING_SEEDS_FROM, training_seed

    assert a["adversary_training_env_seed"] == training_seed(0, ADVERSARY_ENVS) >= TRAINING_SEEDS_FROM
    # the unattacked cost is the tracking run's J2
    from baselines import DOBSMC

    traj = rollout(DOBSMC(scenarios[0]), scenarios[0], seed=0)
    assert a["leader_cost"] == pytest.approx(leader_cost(traj), rel=1e-12)
    assert "## Adversarial robustness" in (out / "report.md").read_text()


def test_steps_to_target_on_a_known_signal():
    from stackelberg_irl.experiments.benchmark import steps_to_target

    t = np.arange(3001) * 0.01
    e = np.zeros((3001, 3))
    e[t < 5.0, 0] = 1.0  # 1 m for the first 500 steps, then 0
    # the trailing 1000-step window is at most 0.1 m RMS once it holds at most 10 of those steps:
    # the window [490, 1489] is the first, so the target is reached at step 1489
    assert steps_to_target({"t": t, "e": e}, target=0.1, window=10.0) == 1489
    assert steps_to_target({"t": t, "e": np.ones((3001, 3))}, target=0.1) is None


def test_sample_efficiency_reads_the_learning_curve(tmp_path):
    from baselines.sb3 import load_hyperparams, train_sb3
    from stackelberg_irl.experiments.benchmark import sample_efficiency

    hp = load_hyperparams("ppo")
    hp.update(n_envs=2, n_steps=64, batch_size=64, n_epochs=1)
    cfg = yaml.safe_load(load_scenario("paper").to_yaml())
    cfg["horizon"] = 11.0  # the measure's window is 10 s
    train_sb3("ppo", cfg, steps=256, out=tmp_path, hyperparams=hp, eval_every=128)
    rows = sample_efficiency(["ppo", "dob-smc"], {"ppo": str(tmp_path / "model")}, target=100.0, scenario=cfg)
    ppo, dob = rows
    assert ppo["budget"] >= 256 and ppo["steps"] == 128  # any RMSE is under 100 m: the first evaluation hits
    assert dob["steps"] == 999 and dob["note"] == "steps within one online episode"  # the first full window


def test_the_worst_case_follower_is_rewarded_with_the_leaders_cost():
    from baselines import DOBSMC
    from stackelberg_irl.experiments.adversarial import LeaderCostReward, adversarial_robustness
    from usv_envs.gym_env import USVStackelbergEnv

    sc = load_scenario("paper")
    env = LeaderCostReward(USVStackelbergEnv(sc, agent="follower", leader=DOBSMC(sc)), sc.dt)
    env.reset(seed=0)
    for action in ([5.0, -5.0, 1.0], [0.0, 0.0, 0.0]):
        _, reward, _, _, info = env.step(np.array(action))
        assert reward == pytest.approx(info["r2"] * sc.dt) and reward > 0  # +r2 dt, not the follower's -r1 dt
    with pytest.raises(ValueError, match="adversary objective"):
        adversarial_robustness(lambda: DOBSMC(sc), sc, steps=1, objective="chaos")
