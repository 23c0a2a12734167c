"""The controllers' compute time (usv_envs.compute_time, evaluate's compute_ms_* keys).

No test here asserts anything about wall-clock durations: the arithmetic is checked with a scripted clock
(exact known answers), the real clock only for the presence and the type of the numbers."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml

from baselines import DOBSMC
from stackelberg_irl.cli import main
from stackelberg_irl.experiments.controllers import make_controller
from stackelberg_irl.experiments.evaluation import evaluate
from usv_envs import load_scenario
from usv_envs.compute_time import COMPUTE_KEYS, compute_stats, compute_time
from usv_envs.rollout import rollout


def _short(horizon: float, name: str = "paper") -> dict:
    cfg = yaml.safe_load(load_scenario(name).to_yaml())
    cfg["horizon"] = horizon
    return cfg


class ScriptedClock:
    """A clock for one act per two readings: act ``k`` lasts ``durations[k]`` s, the acts 1 s apart."""

    def __init__(self, durations, then=()) -> None:
        self.readings = []
        for k, d in enumerate(durations):
            self.readings += [float(k), k + float(d)]
        self.readings += list(then)  # the readings after the episode (the compiled replay's two)
        self.readings.reverse()

    def __call__(self) -> float:
        return self.readings.pop()


class EveryThird:
    """A zero-force controller that performs a control update at every third act (its ``updates``)."""

    name = "every-third"

    def reset(self) -> None:
        self.calls, self.updates = 0, 0

    def act(self, obs, info):
        self.updates += self.calls % 3 == 0
        self.calls += 1
        return np.zeros(3)


def test_compute_stats_are_the_mean_per_step_and_the_median_over_update_steps():
    s = [0.001, 0.002, 0.003, 0.010, 0.004]
    out = compute_stats(s, [True, False, True, True, False])
    assert out["compute_ms_per_step"] == pytest.approx(4.0, rel=1e-12)  # 20 ms over 5 steps
    assert out["compute_ms_per_update"] == pytest.approx(3.0, rel=1e-12)  # median of 1, 3, 10 ms
    assert out["compute_updates"] == 3
    assert compute_stats(s, [False] * 5)["compute_ms_per_update"] is None  # no update step: no median
    with pytest.raises(ValueError, match="one duration and one update flag"):
        compute_stats(s, [True])
    with pytest.raises(ValueError, match="clock that went back"):
        compute_stats([0.001, -0.001], [True, True])


def test_compute_time_reads_the_clock_around_each_act_and_the_update_counter():
    # 7 steps; EveryThird updates at acts 0, 3, 6: median of 5, 2, 9 ms = 5 ms; mean 28 ms / 7 = 4 ms
    durations = [0.005, 0.001, 0.001, 0.002, 0.001, 0.009, 0.009]
    clock = ScriptedClock(durations)
    out = compute_time(EveryThird(), _short(1.0), seed=0, warmup=False, max_steps=7, clock=clock)
    assert out == {
        "compute_ms_per_step": pytest.approx(4.0),
        "compute_ms_per_update": pytest.approx(5.0),
        "compute_updates": 3,
        "compute_ms_per_step_compiled": None,
    }
    assert clock.readings == []  # two readings per act, nothing else timed
    # with the warm-up the timed episode is the second one: its readings are the last half of the script
    clock = ScriptedClock([0.5] * 7 + durations)
    out = compute_time(EveryThird(), _short(1.0), seed=0, max_steps=7, clock=clock)
    assert out["compute_ms_per_step"] == pytest.approx(4.0) and clock.readings == []


def test_a_controller_without_a_counter_updates_every_step_and_a_compiled_one_is_timed_both_ways():
    # DOB-SMC offers a compiled act (a whole episode in one compiled loop); the timing pass calls its act at
    # every step all the same (two clock readings per step), and without an update counter every step counts;
    # then its compiled kernel is replayed over the episode's inputs, the clock read before and after
    steps = 12
    clock = ScriptedClock(np.arange(1, steps + 1) * 1e-3, then=[100.0, 100.006])
    ctrl = DOBSMC(_short(1.0))
    out = compute_time(ctrl, _short(1.0), seed=3, warmup=False, max_steps=steps, clock=clock)
    assert clock.readings == [] and out["compute_updates"] == steps
    assert out["compute_ms_per_step"] == pytest.approx(6.5) and out["compute_ms_per_update"] == pytest.approx(6.5)
    assert out["compute_ms_per_step_compiled"] == pytest.approx(0.5)  # 6 ms over 12 steps
    # the replay made the episode's calls: the observer ends where a rollout of the same steps leaves it
    same = DOBSMC(_short(1.0))
    rollout(same, _short(1.0), seed=3, max_steps=steps)
    assert np.array_equal(ctrl.xi, same.xi) and np.array_equal(ctrl._w, same._w)
    # the scenario with sensors has no compiled episode: no compiled number
    noisy = _short(0.2, "realistic")
    assert compute_time(DOBSMC(noisy), noisy, warmup=False)["compute_ms_per_step_compiled"] is None
    assert compute_time(make_controller("irl", _short(0.2)), _short(0.2))["compute_ms_per_step_compiled"] is None


def test_the_irl_controller_counts_its_weight_updates_and_a_frozen_one_every_act():
    # 850 steps of 0.01 s; the learner closes an interval every 10 steps (act k observes the step k-1 -> k)
    sc = _short(8.5)
    clock = lambda: ScriptedClock([1e-3] * 850)  # noqa: E731
    least_squares = make_controller("irl", sc)  # solves its critics every 40 intervals: at acts 400 and 800
    out = compute_time(least_squares, sc, seed=0, warmup=False, clock=clock())
    assert out["compute_updates"] == 2 and least_squares.updates == 2 and least_squares.learner.iterations == 2
    assert least_squares.learner.intervals == 84
    gradient = make_controller("irl-backstepping", sc)  # the gradient laws update at every close
    assert compute_time(gradient, sc, seed=0, warmup=False, clock=clock())["compute_updates"] == 84
    frozen = make_controller("irl-no-learning", sc)
    assert compute_time(frozen, sc, seed=0, warmup=False, clock=clock())["compute_updates"] == 850


def test_evaluate_times_the_first_seed_by_default_and_leaves_the_metrics_untouched():
    sc = _short(4.1)  # 410 steps: one least-squares solve of the IRL learner (act 400)
    for name in ("irl", "dob-smc"):  # a Python controller and one with a compiled episode
        off = evaluate(make_controller(name, sc), sc, [2, 0], compute="off")
        first = evaluate(make_controller(name, sc), sc, [2, 0])
        assert "compute" not in off and not any(k in run for run in off["runs"] for k in COMPUTE_KEYS)
        assert first["compute"]["seeds"] == [2] and first["compute"]["batch"] == 1
        timed, untimed = first["runs"]
        for key in ("compute_ms_per_step", "compute_ms_per_update"):
            assert isinstance(timed[key], float) and math.isfinite(timed[key]) and timed[key] > 0
            assert untimed[key] is None
        assert timed["compute_updates"] == (410 if name == "dob-smc" else 1)
        compiled = timed["compute_ms_per_step_compiled"]
        assert (compiled > 0 and math.isfinite(compiled)) if name == "dob-smc" else compiled is None
        assert first["summary"]["compute_ms_per_step"]["mean"] == timed["compute_ms_per_step"]
        # the timing pass runs before the batch and does not change its numbers (the same bits)
        strip = [{k: v for k, v in r.items() if k not in COMPUTE_KEYS} for r in first["runs"]]
        assert json.dumps(strip) == json.dumps(off["runs"])
    every = evaluate(make_controller("dob-smc", sc), sc, [0, 1, 0], compute="all")  # a seed again: timed once
    assert every["compute"]["seeds"] == [0, 1] and all(r["compute_ms_per_step"] > 0 for r in every["runs"])
    assert every["runs"][0]["compute_ms_per_step"] == every["runs"][2]["compute_ms_per_step"]
    again = evaluate(make_controller("dob-smc", sc), sc, [0, 0])["runs"]
    assert again[0]["compute_ms_per_step"] > 0 and again[1]["compute_ms_per_step"] is None
    with pytest.raises(ValueError, match="compute must be one of"):
        evaluate(make_controller("dob-smc", sc), sc, [0], compute="yes")


def test_the_evaluate_command_writes_the_compute_keys(tmp_path):
    sc = tmp_path / "short.yaml"
    sc.write_text(yaml.safe_dump(_short(0.3)))
    out = tmp_path / "eval.json"
    args = ["evaluate", "--controller", "dob-smc", "--scenario", str(sc), "--seeds", "0-1", "--json", str(out)]
    assert main(args) == 0
    runs = json.loads(out.read_text())["runs"]
    assert runs[0]["compute_ms_per_step"] > 0 and runs[1]["compute_ms_per_step"] is None
    assert main([*args, "--compute-time", "off"]) == 0
    assert "compute_ms_per_step" not in json.loads(out.read_text())["runs"][0]


def test_a_benchmark_with_compute_time_times_the_first_seed_of_each_cell_and_reports_it(tmp_path):
    from stackelberg_irl.experiments.benchmark import batch_key, batches, make_cells, report_markdown, run_benchmark
    from stackelberg_irl.experiments.benchmark.stats import results_summary

    sc = tmp_path / "short.yaml"
    sc.write_text(yaml.safe_dump(_short(0.3)))
    cells = make_cells(["dob-smc", "irl-no-learning"], [str(sc)], [1, 0, 2], compute_time=True)
    assert [c.seed for c in cells if c.compute_time] == [0, 0]  # the lowest seed of each table cell
    rows = run_benchmark(cells, workers=1)
    for row in rows:
        value = row["compute_ms_per_step"]
        assert (value > 0 and math.isfinite(value)) if row["seed"] == 0 else value is None
        assert "compute_time" not in row  # a cell's setting, not a result
    untimed = run_benchmark(make_cells(["dob-smc", "irl-no-learning"], [str(sc)], [1, 0, 2]), workers=1)
    assert not any("compute_ms_per_step" in r for r in untimed)
    strip = [{k: v for k, v in r.items() if k not in COMPUTE_KEYS} for r in rows]
    assert json.dumps(strip) == json.dumps(untimed)  # the timing pass leaves the metrics as they were
    summary = results_summary(rows)
    cell = summary["paper"]["nominal"]["dob-smc"]
    assert cell["compute_ms_per_step"]["n"] == 1 and cell["compute_ms_per_step"]["seeds"] == [0]
    assert "compute_ms_per_step_compiled" not in summary["paper"]["nominal"]["irl-no-learning"]
    md = report_markdown(summary, "cmd")
    assert "controller's compute per step, its act on one vessel (ms)" in md
    assert "Compute rows (--compute-time)" in md
    per_step = f"{cell['compute_ms_per_step']['mean']:.4g} (seed 0)"
    assert per_step in md  # one timed seed per table cell: its value, no interval
    assert "Compute rows" not in report_markdown(results_summary(untimed), "cmd")
    # a timed batch is another batch on disk (resume), an untimed one keeps its identity
    assert batch_key(batches(cells)[0]) != batch_key(batches(make_cells(["dob-smc"], [str(sc)], [1, 0, 2]))[0])
