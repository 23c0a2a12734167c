import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def rollout_gym(env, actions, seed):
    """Observations, rewards and infos of a rollout with fixed actions."""
    obs, info = env.reset(seed=seed)
    out = [(obs.copy(), 0.0, info)]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append((obs.copy(), r, info))
        if term or trunc:
            break
    return out


def write_short_scenarios(folder, names, horizon: float) -> list[str]:
    """Copies of built-in scenarios ``names`` with a shorter ``horizon`` (s), as YAML files in ``folder``."""
    import yaml

    from usv_envs import load_scenario

    paths = []
    for name in names:
        cfg = yaml.safe_load(load_scenario(name).to_yaml())
        cfg["horizon"] = horizon
        path = folder / f"{name}.yaml"
        path.write_text(yaml.safe_dump(cfg))
        paths.append(str(path))
    return paths


@pytest.fixture(autouse=True)
def _optimum_cache(tmp_path_factory, monkeypatch):
    """The oracle's cache in a folder of this test session (never the user's), its programs in CasADi's
    virtual machine (a compiled program costs a C compilation per structure; tests/test_optimum.py compiles one)."""
    monkeypatch.setenv("USV_STACKELBERG_CACHE", str(tmp_path_factory.getbasetemp() / "optimum-cache"))
    monkeypatch.setenv("USV_STACKELBERG_COMPILE", "0")
