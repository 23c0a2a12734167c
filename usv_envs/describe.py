"""What ``usv-stackelberg scenarios`` prints: the built-ins in a table that shows what sets them apart, and
one scenario as a YAML template with every field's unit beside it (loading it gives the same scenario)."""

from __future__ import annotations

import re

import yaml

from .scenario import BUILTIN_SCENARIOS, Scenario, _builtin_path, load_scenario

__all__ = ["FIELD_NOTES", "annotated_yaml", "describe_builtins"]

# the comment beside each field of the template (units: m, rad, s, N, N m)
FIELD_NOTES = {
    "name": "a label for reports",
    "vessel": "the true plant",
    "vessel.model": "cybership2",
    "vessel.mass_scale": "mass and inertia times this",
    "vessel.damping": "skjetne2004, paper (the paper's Delta(nu)) or none",
    "vessel.damping_scale": "the damping times this",
    "nominal": "what the model-based controllers are told (unset keys: the vessel's)",
    "nominal.mass_scale": "the model's mass and inertia times this",
    "nominal.damping": "the model's damping: skjetne2004, paper or none",
    "nominal.damping_scale": "the model's damping times this",
    "integrator.method": "rk4 or euler",
    "integrator.dt": "s: the environment's step (forces held over it)",
    "integrator.substeps": "integration steps per dt",
    "horizon": "s",
    "initial.eta": "m, m, rad: x, y, psi at t = 0",
    "initial.nu": "m/s, m/s, rad/s: u, v, r at t = 0",
    "randomize": "per seed (a seed of 0 spread is the exact experiment)",
    "randomize.eta": "m, m, rad: the initial pose uniform within +- this",
    "randomize.nu": "m/s, m/s, rad/s: the initial velocity within +- this",
    "randomize.time_offset": "s: the reference and time-only disturbances start at U[0, this]",
    "randomize.disturbance_scale": "every disturbance force times U[1 - this, 1 + this]",
    "disturbances": "summed; types and fields: docs/guides/scenarios.md",
    "sensors": "what the players measure; costs and metrics use the true state",
    "sensors.eta_noise": "m, m, rad: white noise std of the measured pose, each step",
    "sensors.nu_noise": "m/s, m/s, rad/s: of the measured velocity",
    "sensors.eta_bias": "m, m, rad: constant offsets",
    "sensors.nu_bias": "m/s, m/s, rad/s",
    "actuators.time_constant": "s: the thrusters' first-order lag (0: none)",
    "actuators.rate_limits": "N/s, N/s, N m/s: the delivered force's slew rate (null: none)",
    "actuator_limits": "N, N, N m: the leader's force saturates here",
    "follower_limits": "N, N, N m: the follower's",
    "costs": "r2 = theta' Q theta + tau' R tau (+ e' Qe e); r1 = w' G w + tau' R w - theta' Q theta",
    "costs.Q": "on theta; a number (times I), a list of 3 (diagonal) or a 3x3 matrix",
    "costs.R": "on the leader's force (same forms)",
    "costs.G": "on the follower's force (same forms)",
    "costs.Qe": "on the tracking error e (same forms; absent: 0, the paper's r2)",
    "gamma1": "1/s: the virtual control's gain, nu_d = J' (-gamma1 e + eta_d_dot)",
    "reference": "types and fields: docs/guides/scenarios.md",
    "max_position_error": "m: past it an episode ends as diverged (null: never)",
}


class _Flow(yaml.SafeDumper):
    """Lists of numbers on one line (``[0.5, 0.0, 0.0]``), the rest in block style."""


def _list(dumper, data):
    flow = all(isinstance(x, (int, float, bool, str)) or x is None for x in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


_Flow.add_representer(list, _list)
_Flow.add_representer(tuple, _list)


def annotated_yaml(scenario) -> str:
    """``scenario`` (a name, a path, a mapping or a :class:`Scenario`) with every field resolved, as YAML with
    each known field's unit in a comment: a template for a file of your own."""
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    text = yaml.dump(sc.config, Dumper=_Flow, sort_keys=False, width=100)
    out, path = [], []
    for line in text.splitlines():
        stripped = line.lstrip(" ")
        depth = (len(line) - len(stripped)) // 2
        key = stripped.split(":", 1)[0] if ":" in stripped and not stripped.startswith(("-", "'", '"')) else None
        note = None
        if key is not None and key.replace("_", "").isalnum():
            path[depth:] = [key]
            note = FIELD_NOTES.get(".".join(path))
        out.append(f"{line}  # {note}" if note else line)
    head = [
        f"# scenario {sc.name}, every field resolved (usv-stackelberg scenarios {sc.name}); units m, rad, s, N, N m.",
        "# A file of your own sets only what differs from usv_envs/scenarios/defaults.yaml.",
    ]
    return "\n".join([*head, *out]) + "\n"


def _what_else(sc: Scenario) -> str:
    """What sets a scenario apart beyond its disturbances: sensors, thrusters, model errors, costs."""
    notes = []
    if any(sc.sensor_noise) or any(sc.sensor_bias):
        notes.append("sensor noise" + (" and bias" if any(sc.sensor_bias) else ""))
    if sc.thruster_time_constant > 0 or sc.rate_limits is not None:
        lag = f"thruster lag {sc.thruster_time_constant:g} s" if sc.thruster_time_constant > 0 else ""
        slew = "slew limits" if sc.rate_limits is not None else ""
        notes.append(" and ".join(x for x in (lag, slew) if x))
    if sc.nominal.mass_scale != sc.vessel.mass_scale:
        ratio = sc.nominal.mass_scale / sc.vessel.mass_scale - 1
        notes.append(f"nominal mass {abs(100 * ratio):.0f} % {'low' if ratio < 0 else 'high'}")
    return "; ".join(notes) or "-"


def _first_sentence(text: str) -> str:
    """The first sentence of a file's leading comment block (its lines joined)."""
    lines = []
    for line in text.splitlines():
        if not line.startswith("#"):
            break
        lines.append(line[1:].strip())
    words = " ".join(lines)
    for match in re.finditer(r"\. ", words):  # not after an abbreviation ("et al.", "e.g.")
        if not re.search(r"(\bal|\be\.g|\bi\.e|\bcf)$", words[: match.start()]):
            return words[: match.start() + 1]
    return words


def describe_builtins() -> str:
    """A table of the built-in scenarios: name, horizon, the plant's and the model's damping, disturbances, what
    else sets it apart (sensors, thrusters, a model mass error), and the first sentence of its file's description."""
    rows = [("name", "horizon", "damping (plant / model)", "disturbances", "sensors, thrusters, model", "description")]
    for name in BUILTIN_SCENARIOS:
        sc = load_scenario(name)
        kinds = ", ".join(d["type"] for d in sc.disturbances) or "none"
        rows.append(
            (
                name,
                f"{sc.horizon:g} s",
                f"{sc.vessel.damping_name} / {sc.nominal.damping_name}",
                kinds,
                _what_else(sc),
                _first_sentence(_builtin_path(name).read_text()),
            )
        )
    widths = [max(len(r[i]) for r in rows) for i in range(5)]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r[:5], widths)) + "  " + r[5] for r in rows]
    return "\n".join(line.rstrip() for line in lines) + "\n"
