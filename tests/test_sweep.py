"""Hyperparameter and seed sweeps: the sampler, the space's validation, local vs Ray Tune, ASHA, the CLI."""

import json
import math

import numpy as np
import pytest
import yaml

from baselines.sb3 import load_hyperparams
from stackelberg_irl.cli import main
from stackelberg_irl.experiments.sweep import (
    SweepSpec,
    apply_overrides,
    load_space,
    run_sweep,
    sample_configs,
    write_sweep,
)
from usv_envs import load_scenario

pytestmark = [pytest.mark.slow, pytest.mark.filterwarnings("ignore::UserWarning", "ignore::DeprecationWarning")]


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    cfg = yaml.safe_load(load_scenario("paper").without_randomization().to_yaml())  # a fixed task for the schedulers
    cfg["horizon"] = 2.0
    path = tmp_path_factory.mktemp("sc") / "short.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return str(path)


def tiny_ppo():
    hp = load_hyperparams("ppo")
    hp.update(n_envs=2, n_steps=32, batch_size=64, n_epochs=1)
    return hp


def test_sampler_draws_each_distribution_correctly():
    space = load_space(
        "ppo",
        {
            "learning_rate": {"loguniform": [1e-4, 1e-2]},
            "gamma": {"uniform": [0.9, 0.99]},
            "n_steps": {"randint": [16, 20]},
            "policy_kwargs.net_arch": {"choice": [[8], [16, 16]]},
        },
    )
    configs = sample_configs(space, 4000, seed=7)
    assert configs == sample_configs(space, 4000, seed=7) and configs != sample_configs(space, 4000, seed=8)
    lr = np.log10([c["learning_rate"] for c in configs])
    gamma = np.array([c["gamma"] for c in configs])
    # log10(lr) ~ U(-4, -2): mean -3, variance 4/12; gamma ~ U(0.9, 0.99): mean 0.945
    assert lr.min() >= -4 and lr.max() <= -2 and abs(lr.mean() + 3) < 0.03 and abs(lr.var() - 1 / 3) < 0.02
    assert gamma.min() >= 0.9 and gamma.max() <= 0.99 and abs(gamma.mean() - 0.945) < 0.002
    counts = np.bincount([c["n_steps"] for c in configs])[16:]
    assert len(counts) == 4 and counts.min() > 900  # 16..19, high excluded, about 1000 each
    assert {tuple(c["policy_kwargs.net_arch"]) for c in configs} == {(8,), (16, 16)}


def test_overrides_reach_into_policy_kwargs_without_touching_the_base():
    import copy

    base = tiny_ppo()
    before = copy.deepcopy(base)
    hp = apply_overrides(base, {"gamma": 0.9, "policy_kwargs.net_arch": [8]})
    assert hp["gamma"] == 0.9 and hp["policy_kwargs"] == {**before["policy_kwargs"], "net_arch": [8]}
    assert len(hp["policy_kwargs"]) > 1  # the other policy_kwargs (log_std_init) kept
    assert base == before and base["policy_kwargs"]["net_arch"] == [64, 64]


@pytest.mark.parametrize(
    "space, match",
    [
        ({"learnin_rate": {"uniform": [0, 1]}}, "'learnin_rate' is not a hyperparameter of ppo"),
        ({"gamma": [0.9, 0.99]}, "gamma: expected one of"),
        ({"gamma": {"normal": [0.9, 0.99]}}, "gamma: expected one of"),
        ({"gamma": {"uniform": [0.99, 0.9]}}, "low < high"),
        ({"learning_rate": {"loguniform": [0.0, 1e-3]}}, "loguniform needs low > 0"),
        ({"n_steps": {"randint": [16.5, 20]}}, "randint needs integer bounds"),
        ({"ent_coef": {"choice": []}}, "non-empty list"),
        ({}, "non-empty mapping"),
    ],
)
def test_bad_search_spaces_are_named(space, match):
    with pytest.raises(ValueError, match=match):
        load_space("ppo", space)


def test_the_shipped_spaces_are_valid():
    from baselines.sb3 import OWN_KEYS, VecRescaleAction, algorithm
    from usv_envs.sb3 import USVStackelbergSB3VecEnv

    env = VecRescaleAction(USVStackelbergSB3VecEnv(1, "paper"))
    for algo in ("ppo", "sac"):
        for cfg in sample_configs(load_space(algo), 3, seed=0):  # every drawn configuration builds the algorithm
            hp = apply_overrides(load_hyperparams(algo), cfg)
            kwargs = {k: v for k, v in hp.items() if k not in OWN_KEYS}
            model = algorithm(algo)(hp["policy"], env, device="cpu", **kwargs)
            for key, value in cfg.items():
                if not key.startswith("policy_kwargs."):
                    assert getattr(model, key) == value, key


def test_ray_tune_gives_the_same_trials_as_the_local_pool(tmp_path, short):
    pytest.importorskip("ray.tune")
    kw = dict(samples=2, steps=128, train_seeds=[0], eval_seeds=[5], hyperparams=tiny_ppo())
    space = {"learning_rate": {"loguniform": [1e-4, 1e-2]}, "gamma": {"uniform": [0.95, 0.99]}}
    local = run_sweep(SweepSpec("ppo", short, space, executor="local", out=tmp_path / "local", **kw), workers=2)
    ray = run_sweep(SweepSpec("ppo", short, space, executor="ray", out=tmp_path / "ray", **kw), workers=2)
    assert ray["trials"] == local["trials"] and ray["ranking"] == local["ranking"]
    objs = [t["objective"] for t in local["trials"]]
    assert all(math.isfinite(o) for o in objs) and objs[0] != objs[1]  # the configurations differ
    assert [r["objective"] for r in local["ranking"]] == sorted(objs)
    paths = write_sweep(local, tmp_path / "out", "cmd")
    assert [p.name for p in paths] == ["sweep.json", "report.md", "best.yml"]
    best = load_hyperparams("ppo", tmp_path / "out" / "best.yml")  # a valid rl-zoo3 file for train --hyperparams
    assert best == apply_overrides(tiny_ppo(), local["ranking"][0]["overrides"])
    assert json.loads((tmp_path / "out" / "sweep.json").read_text())["trials"] == local["trials"]
    assert "| 1 | " in (tmp_path / "out" / "report.md").read_text()


def test_asha_stops_poor_trials_and_ranks_them_last(tmp_path, short):
    pytest.importorskip("ray.tune")
    # lr 3e-2 is worse than 1e-4 at the 128-step rung here; serial trials (workers=1) so the scheduler sees
    # them in a fixed order, and a draw whose first two trials are the good ones and which has bad ones later
    space = {"learning_rate": {"choice": [1e-4, 3e-2]}}
    seed = next(
        k
        for k in range(100)
        if [c["learning_rate"] for c in sample_configs(load_space("ppo", space), 5, k)]
        in ([1e-4, 1e-4, 1e-4, 3e-2, 3e-2], [1e-4, 1e-4, 3e-2, 1e-4, 3e-2])
    )
    spec = SweepSpec(
        "ppo",
        short,
        space,
        samples=5,
        steps=256,
        seed=seed,
        train_seeds=[0],
        eval_seeds=[5],
        eval_every=64,
        hyperparams=tiny_ppo(),
        executor="ray",
        scheduler="asha",
        out=tmp_path,
    )
    sweep = run_sweep(spec, workers=1)
    assert {t["overrides"]["learning_rate"] for t in sweep["trials"] if t["stopped_early"]} == {3e-2}
    stopped = [t for t in sweep["trials"] if t["stopped_early"]]
    done = [t for t in sweep["trials"] if not t["stopped_early"]]
    assert stopped and done
    for t in stopped:
        assert t["objective"] is None and t["stopped_at_steps"] < 256 and math.isfinite(t["last_eval_rmse"])
    assert all(math.isfinite(t["objective"]) for t in done)
    n = len(done)
    assert all(r["objective"] is not None for r in sweep["ranking"][:n])
    assert all(r["objective"] is None for r in sweep["ranking"][n:])


def test_cli_seed_sweep_of_the_base_hyperparameters(tmp_path, short, capsys):
    hp = tmp_path / "hp.yml"
    hp.write_text(yaml.safe_dump({"USVStackelberg-v0": tiny_ppo()}))
    argv = [
        "sweep",
        "ppo",
        "--scenario",
        short,
        "--samples",
        "0",
        "--seeds",
        "0,1",
        "--eval-seeds",
        "7",
        "--hyperparams",
        str(hp),
        "--steps",
        "64",
        "--workers",
        "1",
        "--keep-models",
        "--out",
        str(tmp_path / "o"),
    ]
    assert main(argv) == 0
    res = json.loads((tmp_path / "o" / "sweep.json").read_text())
    assert [(t["config"], t["seed"]) for t in res["trials"]] == [(0, 0), (0, 1)]
    assert res["configs"] == [{}] and res["ranking"][0]["objective"] == pytest.approx(
        np.mean([t["objective"] for t in res["trials"]])
    )
    for t in res["trials"]:
        assert (tmp_path / "o" / "trials" / f"000_seed{t['seed']}" / "model" / "policy.pt").exists()


@pytest.mark.parametrize(
    "extra, match",
    [
        (["--scheduler", "asha"], "--scheduler asha needs --executor ray"),
        (["--space", "/nonexistent.yml"], "no such file"),
        (["--seeds", "0", "--eval-seeds", "1000000"], r"in the training episodes' env seeds"),
        (["--seeds", "x"], "--seeds must look like"),
        (["--address", "ray://h:1"], "--address is for --executor ray"),
        (
            ["--objective", "J2", "--scheduler", "asha", "--executor", "ray", "--eval-every", "5"],
            "needs --objective rmse",
        ),
    ],
)
def test_cli_sweep_bad_input_is_one_line_and_exit_2(tmp_path, capsys, extra, match):
    assert main(["sweep", "ppo", "--out", str(tmp_path), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert match in err and "\n" not in err


@pytest.mark.parametrize("algo, objective", [("dob-smc", "rmse"), ("dob-smc", "J2"), ("irl", "J2")])
def test_untrained_controller_sweeps_score_each_configuration_by_a_direct_evaluation(tmp_path, algo, objective):
    # DOB-SMC and IRL are tuned by the same machinery (sampler, evaluation seeds, objective) as the SB3
    # leaders; a trial's number is the evaluation of the controller its overrides build, and the best
    # file is that controller
    from baselines.dob_smc import DOBSMC, DOBSMCGains
    from stackelberg_irl.experiments.controllers import REGISTRY
    from stackelberg_irl.experiments.evaluation import evaluate
    from stackelberg_irl.vessel import IRLController
    from usv_envs.rollout import late_rmse

    out = tmp_path / "sw"
    args = ["sweep", algo, "--samples", "3", "--eval-seeds", "0,5", "--objective", objective, "--out", str(out)]
    assert main(args) == 0
    sweep = json.loads((out / "sweep.json").read_text())
    assert sweep["settings"]["steps"] == 0 and len(sweep["trials"]) == 3
    assert all(set(c) == set(load_space(algo)) for c in sweep["configs"])
    sc = load_scenario("paper")
    build = REGISTRY[algo].configure
    for t in sweep["trials"]:
        runs = evaluate(build(sc, t["overrides"]), sc, [0, 5])["runs"]
        direct = np.mean([late_rmse(r) if objective == "rmse" else r["J2"] for r in runs])
        assert t["objective"] == pytest.approx(direct, rel=1e-12)
    best = sweep["ranking"][0]
    assert best["objective"] == min(t["objective"] for t in sweep["trials"])
    if algo == "dob-smc":
        assert DOBSMC.load(out / "best.json").gains == DOBSMCGains.matched(sc, **best["overrides"])
    else:
        loaded = IRLController.load(out / "best.pt", learning=True)
        assert loaded.config == build(sc, best["overrides"]).config
    assert ("(J2)" if objective == "J2" else "(m)") in (out / "report.md").read_text()


@pytest.mark.parametrize(
    "extra, match",
    [
        (["--steps", "100"], "sweep dob-smc trains nothing"),
        (["--seeds", "0,1"], "has no training seeds"),
        (["--hyperparams", "x.yml"], "sweep dob-smc trains nothing"),
    ],
)
def test_dob_smc_sweep_bad_input_is_one_line_and_exit_2(tmp_path, capsys, extra, match):
    assert main(["sweep", "dob-smc", "--out", str(tmp_path), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert match in err and "\n" not in err


def test_dob_smc_and_irl_spaces_name_their_controllers_settings():
    space = load_space("dob-smc")
    assert set(space) == {"theta_gain", "observer_gain", "gamma1", "eps_scale", "phi"}
    from stackelberg_irl.experiments.controllers import REGISTRY

    for algo in ("dob-smc", "irl"):  # every drawn configuration builds the controller
        for cfg in sample_configs(load_space(algo), 4, seed=1):
            REGISTRY[algo].configure(load_scenario("paper"), cfg)
    with pytest.raises(ValueError, match="'gamma1' is not a hyperparameter of irl"):
        load_space("irl", {"gamma1": {"uniform": [0.1, 0.2]}})
    with pytest.raises(ValueError, match="'learning_rate' is not a hyperparameter of dob-smc"):
        load_space("dob-smc", {"learning_rate": {"uniform": [0.1, 0.2]}})
    with pytest.raises(ValueError, match="is not a hyperparameter of dob-smc"):
        load_space("dob-smc", {"policy_kwargs.net_arch": {"choice": [[8]]}})
