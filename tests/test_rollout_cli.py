"""Metrics on hand-made trajectories, and the command line."""

import json

import numpy as np
import pytest

from stackelberg_irl.cli import main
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
    with pytest.raises(SystemExit):
        main(["simulate", "--controller", "pid"])
