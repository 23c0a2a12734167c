"""A model path that is not what the controller loads gets a one-line error saying what it probably was:
a train output folder (its model inside), rl-zoo3's zip (a pickle: not loaded), the other kind of model."""

import pytest

from stackelberg_irl.cli import main


def layout(root):
    irl_run = root / "irl_run"
    irl_run.mkdir()
    (irl_run / "model.pt").write_bytes(b"")
    sb3_run = root / "ppo_run"
    (sb3_run / "model").mkdir(parents=True)
    (sb3_run / "model" / "config.json").write_text("{}")
    (root / "agent.zip").write_bytes(b"PK")
    (root / "leader.pt").write_bytes(b"")
    (root / "empty").mkdir()
    return root


@pytest.mark.parametrize(
    "controller, model, says",
    [
        ("irl", "irl_run", "a folder; the model a 'train irl' run writes is {root}/irl_run/model.pt"),
        ("irl", "ppo_run/model", "an SB3 leader's folder, not an IRL model (it loads as --controller ppo or sac)"),
        ("irl", "empty", "a folder, not an IRL model file"),
        ("ppo", "ppo_run", "it is a 'train' output folder, whose leader is {root}/ppo_run/model"),
        ("sac", "agent.zip", "an SB3 zip (rl-zoo3's layout) is a pickle and is not loaded"),
        ("ppo", "leader.pt", "a .pt file is an IRL model (it loads as --controller irl)"),
    ],
)
def test_a_wrong_model_path_says_what_it_was(controller, model, says, tmp_path, capsys):
    root = layout(tmp_path)
    argv = ["evaluate", "--controller", controller, "--model", str(root / model), "--scenario", "calm"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and says.format(root=root) in err
