"""The paper reproduction (Meng et al. 2025, section 4, as reconstructed in docs/method.md section 7).

:func:`reproduce_paper` runs the online IRL leader, DOB-SMC, the learning ablation
``irl-no-learning`` (the same IRL controller with its actor-critic learning off), the other
leader modes and the backstepping split (:data:`ABLATIONS`) on the ``paper`` scenario, and
writes the analogues of figures 2-6, ``metrics.json`` and ``metrics.md``. Every setting in
the notes is read from the objects that ran, so the report cannot drift from the code.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path

from baselines import DOBSMC, DOBSMCGains
from usv_envs.files import atomic_write_text
from usv_envs.rollout import rollout, run_metrics
from usv_envs.scenario import load_scenario

from ..vessel import IRLController
from .controllers import make_controller
from .optimum import optimum, regret
from .paper_figures import CAPTIONS, paper_figures
from .report import fmt, markdown_table

__all__ = ["ABLATIONS", "METRIC_LABELS", "metrics_markdown", "reproduce_paper"]

ABLATIONS = ("irl-no-learning", "irl-nash", "irl-commitment", "irl-backstepping", "dob-smc")  # beside the two

METRIC_LABELS = (
    ("J2", "leader's game cost J2 = int r2 dt"),
    ("regret", "regret to the optimum, J2 / J2* - 1"),
    ("rmse_position", "position RMSE (m)"),
    ("rmse_position_after_10s", "position RMSE after 10 s (m)"),
    ("rmse_position_after_30s", "position RMSE after 30 s (m)"),
    ("rmse_heading", "heading RMSE (rad)"),
    ("iae", "IAE of the position error (m s)"),
    ("max_position_error", "maximum position error (m)"),
    ("control_energy", "control energy, int tau' tau dt (N^2 s)"),
    ("saturation_fraction", "fraction of steps saturated"),
    ("diverged", "diverged"),
)


def metrics_markdown(metrics: dict, notes: list[str]) -> str:
    """A metric x controller table, then the notes as a list."""
    names = list(metrics)
    table = markdown_table(
        ["metric", *names], [[label, *(metrics[n][key] for n in names)] for key, label in METRIC_LABELS]
    )
    return table + "\n\n" + "\n".join(f"- {n}" for n in notes) + "\n"


def _settings(obj) -> str:
    return ", ".join(f"{k}={fmt(v) if isinstance(v, float) else v}" for k, v in obj.items())


def reproduce_paper(
    out: str | Path = "results/paper", seed: int = 0, progress: Callable[[str, int], Callable[[], object]] | None = None
) -> tuple[str, list[Path]]:
    """Run the controllers and write the outputs; returns ``(metrics.md text, written paths)``.

    ``progress(label, steps)`` may return a per-step callback (a progress bar) for each run.
    """
    sc = load_scenario("paper").without_randomization()  # the paper's exact experiment (its seeds randomize)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    irl = IRLController(sc, record=True)
    dob = DOBSMC(sc, DOBSMCGains.paper())  # the paper's comparison: docs/method.md section 6's gains
    runs = {"irl": irl, "dob-smc-paper": dob}
    runs.update({name: make_controller(name, sc) for name in ABLATIONS})
    trajs, metrics, wall = {}, {}, {}
    for name, ctrl in runs.items():
        ctrl.reset()
        on_step = progress(f"paper / {name}", sc.horizon_steps) if progress else None
        t0 = time.perf_counter()
        trajs[name] = rollout(ctrl, sc, seed=seed, on_step=on_step)
        wall[name] = time.perf_counter() - t0
        metrics[name] = run_metrics(trajs[name])
    done = progress("paper / optimum (IPOPT; cached after the first solve)", 1) if progress else None
    best = optimum(sc, seed)  # the perfect-knowledge optimum of this episode
    if done is not None:
        done()
    for m in metrics.values():
        m["J2_optimal"] = best.J2_optimal
        m["regret"] = None if m["diverged"] else regret(m["J2"], best.J2_optimal)
    shown = {name: trajs[name] for name in ("irl", "dob-smc-paper", "dob-smc")}  # the paper's and the matched
    figures = paper_figures(shown, irl.history, out, limits=sc.actuator_limits)
    settings = {
        name: ({"gains": asdict(c.gains)} if isinstance(c, DOBSMC) else {"config": c.config.to_dict()})
        for name, c in runs.items()
    }
    result = {
        "scenario": "paper",
        "seed": seed,
        "optimum": best.record(),
        **metrics,
        "settings": {name: {**settings[name], "wall_time_s": wall[name]} for name in runs},
    }
    atomic_write_text(out / "metrics.json", json.dumps(result, indent=2, default=float) + "\n")
    cfg = irl.config
    limits = ", ".join(f"{x:g}" for x in sc.actuator_limits)
    change = metrics["irl"]["J2"] / metrics["irl-no-learning"]["J2"] - 1.0
    notes = [
        f"Paper scenario as reconstructed in docs/method.md section 7 (plant damping = the paper's Delta, nominal "
        f"model M and C only, actuator limits {limits} N, N, N m), with its randomize section off (the paper's initial "
        f"state and disturbance phases), seed {seed}; command: usv-stackelberg reproduce-paper --out {out}.",
        f"IRL: value split {cfg.value_split} (the known part cancels the identified dynamics and the e-theta "
        f"coupling; the feedback on theta is learned, starting from the prior v = -{cfg.prior_gain:g} M theta), "
        f"online on one episode; learner {_settings(asdict(cfg.learner))}; Gamma1 = {sc.config['gamma1']}, "
        f"Gamma_gamma = {cfg.gamma_gamma}, Gamma_h = {cfg.gamma_h}; identifier gain {cfg.identifier_gain}, leak "
        f"{cfg.identifier_leak}, observer gain {cfg.observer_gain}; probing {cfg.probing:g} N (reconstructed).",
        f"dob-smc-paper (the paper's comparison; figures 2, 3 and 6 show it and the matched dob-smc): "
        f"{_settings(asdict(dob.gains))} (docs/method.md section 6). "
        f"dob-smc: the same controller with the IRL loop's gains ({_settings(asdict(runs['dob-smc'].gains))}).",
        f"irl-no-learning: the irl controller with its actor-critic learning off (the prior and the identifier alone). "
        f"J2 with learning differs from it by {100 * change:+.2f} % on this scenario: within one episode and without "
        f"probing the learning changes little (docs/findings.md).",
        "irl-nash, irl-commitment: the other leader modes (the paper's eq. 15; the commitment gain of the canceled "
        "nominal game with critics online). irl-backstepping: the 0.2 value split, whose known part is a complete "
        "backstepping law with the paper's Gamma_theta = "
        f"{runs['irl-backstepping'].config.gamma_theta}.",
        f"regret = J2 / J2* - 1 against the perfect-knowledge optimum of this episode, J2* = {best.J2_optimal:.1f} "
        f"(the true plant, disturbance and initial state known in hindsight, the limits respected, forces "
        f"piecewise constant on {best.interval:g} s; CasADi + IPOPT, {best.iterations} iterations; "
        f"usv-stackelberg optimum --scenario paper --no-randomize --seeds {seed}).",
    ]
    captions = "\n".join(f"- `{p.name}`: {CAPTIONS[p.name]}" for p in figures)
    md = "# Paper reproduction: metrics\n\n" + metrics_markdown(metrics, notes) + "\n## Figures\n\n" + captions + "\n"
    atomic_write_text(out / "metrics.md", md)
    return md, [*figures, out / "metrics.json", out / "metrics.md"]
