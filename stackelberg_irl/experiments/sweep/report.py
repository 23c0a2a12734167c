"""A sweep's outputs: ``sweep.json``, ``report.md`` (the configurations ranked) and the best
configuration (``best.yml`` for an SB3 leader, the controller's own file for a configurable one)."""

from __future__ import annotations

import json
from pathlib import Path

import yaml

from baselines.sb3 import ENV_ID
from usv_envs.files import atomic_write_text
from usv_envs.scenario import load_scenario

from ..report import fmt, markdown_table
from .space import apply_overrides, sweep_target, untrained

__all__ = ["report_markdown", "write_sweep"]


def report_markdown(sweep: dict) -> str:
    """The sweep's configurations ranked, one table row each (lower objective first)."""
    s = sweep["settings"]
    rows = []
    for rank, r in enumerate(sweep["ranking"], 1):
        obj = "-" if r["objective"] is None else fmt(r["objective"])
        per = ", ".join("-" if o is None else fmt(o) for o in r["per_seed"])
        over = ", ".join(f"{k}={fmt(v) if isinstance(v, float) else v}" for k, v in r["overrides"].items())
        over = over or "(base hyperparameters)"
        rows.append([str(rank), str(r["config"]), obj, per, over])
    trained = (
        "nothing trained offline (the configuration is the controller)"
        if untrained(s["algo"])
        else f"{s['steps']:,} env steps each"
    )
    head = [
        f"# {s['algo'].upper()} sweep on {s['scenario']}",
        "",
        f"{len(sweep['configs'])} configuration(s) x training seeds {s['train_seeds']}, "
        + trained
        + f", scored on evaluation seeds {s['eval_seeds']} ({s['executor']} executor, {s['scheduler']} scheduler).",
        f"Objective: {s['objective']}; lower is better; '-' is a diverged or early-stopped run.",
        "",
    ]
    unit = "(m)" if s.get("objective_key", "rmse") == "rmse" else "(J2)"
    table = markdown_table(["rank", "config", f"objective {unit}", "per training seed", "overrides"], rows)
    return "\n".join(head) + table + "\n"


def _best_yml(sweep: dict, best: dict, command: str) -> str:
    """The best configuration as an rl-zoo3 file for ``usv-stackelberg train ALGO --hyperparams``."""
    hp = apply_overrides(sweep["settings"]["base_hyperparams"], best["overrides"])
    unit = " m" if sweep["settings"].get("objective_key", "rmse") == "rmse" else " (J2)"
    header = (
        f"# best of the sweep: config {best['config']}, objective {best['objective']:.4g}{unit} after "
        f"{sweep['settings']['steps']:,} training steps (n_timesteps below is the base file's)\n"
        + (f"# {command}\n" if command else "")
    )
    return header + yaml.safe_dump({ENV_ID: hp}, sort_keys=False)


def write_sweep(sweep: dict, out: str | Path, command: str = "") -> list[Path]:
    """Write ``sweep.json``, ``report.md`` and the best configuration (if any configuration has an
    objective): ``best.yml``, or the controller's own file (its registry entry's ``best_file``)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    data = {**sweep, "command": command}
    paths = [out / "sweep.json", out / "report.md"]
    atomic_write_text(paths[0], json.dumps(data, indent=2) + "\n")
    atomic_write_text(paths[1], report_markdown(sweep) + (f"\nCommand: `{command}`\n" if command else ""))
    best = sweep["ranking"][0]
    algo = sweep["settings"]["algo"]
    if best["objective"] is not None and untrained(algo):
        spec = sweep_target(algo)
        spec.configure(load_scenario(sweep["settings"]["scenario_config"]), best["overrides"]).save(
            out / spec.best_file
        )
        paths.append(out / spec.best_file)
    elif best["objective"] is not None:
        atomic_write_text(out / "best.yml", _best_yml(sweep, best, command))
        paths.append(out / "best.yml")
    return paths
