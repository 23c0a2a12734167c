"""Long jobs: the benchmark keeps finished cells through SIGINT/SIGTERM, resumes to the same numbers, and
leaves no worker process behind after SIGKILL of its main process."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import write_short_scenarios

from stackelberg_irl.experiments import benchmark as bm
from stackelberg_irl.experiments.benchmark import BenchmarkInterrupted, BenchmarkSpec, make_cells, run_benchmark
from stackelberg_irl.experiments.benchmark import run as bm_run
from stackelberg_irl.experiments.executors import HOLD_ENV


@pytest.fixture(scope="module")
def short_scenarios(tmp_path_factory):
    return write_short_scenarios(tmp_path_factory.mktemp("sc"), ("paper", "calm"), horizon=2.0)


def test_an_interrupted_grid_keeps_its_finished_batches_and_resumes_to_the_same_numbers(tmp_path, short_scenarios):
    cells = make_cells(["dob-smc", "irl-no-learning"], short_scenarios, [0, 1])
    full = run_benchmark(cells, workers=1)
    seen = []

    def stop_after_first_batch():
        seen.append(1)
        if len(seen) == 2:  # the first batch (two seeds) is done and written
            raise KeyboardInterrupt

    with pytest.raises(bm.BatchesInterrupted) as stop:
        run_benchmark(cells, workers=1, on_result=stop_after_first_batch, cells_dir=tmp_path / "cells")
    assert len(stop.value.rows) == 2 and stop.value.rows == full[:2]
    assert len(list((tmp_path / "cells").glob("*.json"))) == 1
    resumed = run_benchmark(cells, workers=1, cells_dir=tmp_path / "cells", resume=True)
    assert json.dumps(resumed) == json.dumps(full)
    # resuming another grid into the same folder keeps this grid's files; a fresh run removes them
    other = make_cells(["dob-smc"], short_scenarios[:1], [5])
    run_benchmark(other, workers=1, cells_dir=tmp_path / "cells", resume=True)
    assert len(list((tmp_path / "cells").glob("*.json"))) == 5
    run_benchmark(other, workers=1, cells_dir=tmp_path / "cells")
    assert len(list((tmp_path / "cells").glob("*.json"))) == 1


def test_a_model_retrained_in_place_is_another_batch(tmp_path):
    from stackelberg_irl.experiments.benchmark import batch_key, batches

    model = tmp_path / "m.json"
    model.write_text("{}")
    job = batches(make_cells(["dob-smc"], ["paper"], [0], models={"dob-smc": str(model)}))[0]
    before = batch_key(job)
    model.write_text('{"changed": 1}')
    assert batch_key(job) != before


def test_benchmark_writes_partial_results_on_interrupt(tmp_path, short_scenarios, monkeypatch):
    calls = []
    real = bm_run.run_cells

    def interrupt_second(job):
        calls.append(job)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(job)

    monkeypatch.setattr(bm_run, "run_cells", interrupt_second)
    with pytest.raises(BenchmarkInterrupted, match="2 of 8 runs finished") as stop:
        bm.benchmark(BenchmarkSpec(["dob-smc", "irl-no-learning"], short_scenarios, [0, 1], out=tmp_path, workers=1))
    payload = json.loads((tmp_path / "results.json").read_text())
    assert payload["settings"]["complete"] is False and payload["settings"]["finished_cells"] == 2
    assert len(payload["runs"]) == 2 and stop.value.path == tmp_path / "results.json"


def _cli(args, out, hold: Path | None = None):
    """The CLI benchmark in a subprocess; with ``hold``, it stops after its first finished batch, creates the
    file ``hold`` and waits for a signal (:data:`executors.HOLD_ENV`), so a signal finds it unfinished."""
    cmd = [sys.executable, "-m", "stackelberg_irl.cli", "benchmark", *args, "--workers", "2", "--out", str(out)]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    env.pop(HOLD_ENV, None)
    if hold is not None:
        env[HOLD_ENV] = f"1:{hold}"
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def _wait_until_held(hold: Path, proc, timeout=600.0):
    """Wait for the held benchmark's marker. It holds until signalled, so the wait is for it to get there (the
    timeout only ends a test whose benchmark broke, on however slow a machine)."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if hold.is_file():
            return
        if proc.poll() is not None:
            pytest.fail(f"the benchmark ended before it held: {proc.communicate()}")
        time.sleep(0.05)
    proc.kill()
    pytest.fail(f"the benchmark did not reach its first finished batch in {timeout} s")


def _children(pid: int) -> list[int]:
    kids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            kids.append(int(stat.parent.name))
    return kids


def _state(pid: int) -> str | None:
    """The process state letter (R, S, Z, ...), or None when the process is gone."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return None


GRID = [
    "--controllers",
    "irl,dob-smc,irl-nash,irl-no-learning",
    "--scenarios",
    "paper,calm,waves,gusts",
    "--seeds",
    "0-1",
]


def _interrupt_after_the_first_cell(out: Path, sig: int) -> tuple[int, str]:
    """Start the CLI benchmark of GRID, send ``sig`` once a cell is written; ``(exit status, stderr)``."""
    hold = out.parent / "held"
    proc = _cli(GRID, out, hold)
    _wait_until_held(hold, proc)
    assert len(list((out / "cells").glob("*.json"))) == 1  # held after its first batch: certainly unfinished
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    return proc.returncode, err


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="signals and /proc")
def test_sigint_to_the_cli_keeps_finished_cells_and_resume_completes_them(tmp_path):
    out = tmp_path / "bench"
    status, err = _interrupt_after_the_first_cell(out, signal.SIGINT)
    assert status == 130, err
    assert "Traceback" not in err and "benchmark interrupted:" in err and "--resume" in err
    partial = json.loads((out / "results.json").read_text())
    assert partial["settings"]["complete"] is False and 0 < len(partial["runs"]) < 32
    resumed = _cli([*GRID, "--resume"], out)
    _, err = resumed.communicate(timeout=300)
    assert resumed.returncode == 0, err
    final = json.loads((out / "results.json").read_text())
    assert final["settings"]["complete"] is True and len(final["runs"]) == 32
    # the finished cells kept through the interrupt are the resumed run's, number for number
    by_key = {(r["controller"], r["scenario"], r["seed"]): r for r in final["runs"]}
    for r in partial["runs"]:
        assert by_key[r["controller"], r["scenario"], r["seed"]] == r
    fresh = bm.run_benchmark(
        make_cells(["irl", "dob-smc", "irl-nash", "irl-no-learning"], ["paper", "calm", "waves", "gusts"], [0, 1]),
        workers=2,
    )
    assert json.dumps([{k: v for k, v in r.items() if k != "path"} for r in fresh]) == json.dumps(final["runs"])


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="signals and /proc")
def test_sigkill_of_the_main_process_leaves_no_worker_behind(tmp_path):
    out = tmp_path / "bench"
    hold = tmp_path / "held"
    proc = _cli(GRID, out, hold)
    _wait_until_held(hold, proc)
    kids = _children(proc.pid)
    assert len(kids) >= 2  # the pool's workers (and the resource tracker)
    proc.kill()
    proc.communicate(timeout=30)
    t0 = time.monotonic()  # the workers die with it (PR_SET_PDEATHSIG): the bound is for a broken run only
    while time.monotonic() - t0 < 300 and any(_state(k) not in (None, "Z") for k in kids):
        time.sleep(0.1)
    alive = [k for k in kids if _state(k) not in (None, "Z")]  # a zombie has exited (its parent reaps it)
    assert not alive, f"processes of the killed benchmark still running: {alive}"


def test_an_interrupted_local_sweep_keeps_its_finished_trials_and_resumes_to_the_same_numbers(
    tmp_path, short_scenarios
):
    from stackelberg_irl.experiments.sweep import SweepInterrupted, SweepSpec, execute_sweep, plan_sweep

    def plan(out):
        return plan_sweep(SweepSpec("dob-smc", short_scenarios[0], samples=4, eval_seeds=(1000, 1001), out=out))

    full = execute_sweep(plan(tmp_path / "full"), workers=1)
    seen = []

    def stop_after_two():
        seen.append(1)
        if len(seen) == 2:
            raise KeyboardInterrupt

    with pytest.raises(SweepInterrupted, match="2 of 4 trials finished") as stop:
        execute_sweep(plan(tmp_path / "part"), workers=1, on_result=stop_after_two)
    partial = json.loads(stop.value.path.read_text())
    assert partial["complete"] is False and partial["trials"] == json.loads(json.dumps(full["trials"][:2]))
    resumed = execute_sweep(plan(tmp_path / "part"), workers=1, resume=True)
    assert json.dumps(resumed) == json.dumps(full)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="signals and /proc")
def test_sigterm_stops_the_cli_with_status_143_and_keeps_finished_cells(tmp_path):
    out = tmp_path / "bench"
    status, err = _interrupt_after_the_first_cell(out, signal.SIGTERM)
    assert status == 143, err
    assert "Traceback" not in err and "benchmark interrupted:" in err
    assert json.loads((out / "results.json").read_text())["settings"]["complete"] is False
