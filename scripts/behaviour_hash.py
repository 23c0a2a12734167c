"""A fingerprint of the project's behaviour: SHA-256 of rollouts through every public path.

Every built-in scenario through the Gymnasium env, the vector env and the PettingZoo parallel env (a
fixed pseudo-random action sequence for both players), and the controllers irl, irl-nash,
irl-no-learning, dob-smc, dob-smc-paper and ppo (the shipped leader) through ``rollouts`` (a batch of
two seeds, and one seed alone). Only public entry points are used, so the same script runs on an
older checkout: a refactoring that claims "behaviour unchanged" compares the two JSON files.

    python scripts/behaviour_hash.py --json new.json [--npz new.npz]
    python scripts/behaviour_hash.py --compare old.json new.json [--npz-old old.npz --npz-new new.npz]

``--npz`` also saves the arrays, so that a difference can be measured (the largest absolute and
relative difference per item), not only detected.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

SCENARIOS = ("calm", "current", "gusts", "paper", "realistic", "waves")
CONTROLLERS = ("irl", "irl-nash", "irl-no-learning", "dob-smc", "dob-smc-paper", "ppo")
ENV_STEPS = 400


def digest(arrays: list[np.ndarray]) -> str:
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(np.asarray(a, dtype=np.float64))
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def actions(seed: int, steps: int, scale) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1.0, 1.0, (steps, 3)) * np.asarray(scale)


def gym_item(scenario: str) -> list[np.ndarray]:
    import gymnasium as gym

    import usv_envs  # noqa: F401

    env = gym.make("USVStackelberg-v0", scenario=scenario)
    obs, info = env.reset(seed=3)
    out = [obs, info["eta"], info["nu"]]
    for a in actions(1, ENV_STEPS, [2.0, 2.0, 1.0]):
        obs, reward, term, trunc, info = env.step(a)
        out += [obs, [reward, term, trunc], info["tau"], info["tau_env"], info["eta"]]
        if term or trunc:
            break
    return out


def vector_item(scenario: str) -> list[np.ndarray]:
    import gymnasium as gym

    import usv_envs  # noqa: F401

    env = gym.make_vec("USVStackelberg-v0", num_envs=3, vectorization_mode="vector_entry_point", scenario=scenario)
    obs, info = env.reset(seed=5)
    out = [obs]
    acts = actions(2, ENV_STEPS * 3, [2.0, 2.0, 1.0]).reshape(ENV_STEPS, 3, 3)
    for a in acts:
        obs, reward, term, trunc, info = env.step(a)
        out += [obs, reward, term, trunc, info["tau"]]
    return out


def parallel_item(scenario: str) -> list[np.ndarray]:
    import usv_envs

    env = usv_envs.parallel_env(scenario=scenario)
    obs, info = env.reset(seed=7)
    out = [obs["leader"], obs["follower"]]
    lead, fol = actions(3, ENV_STEPS, [2.0, 2.0, 1.0]), actions(4, ENV_STEPS, [1.0, 1.0, 0.5])
    for u, w in zip(lead, fol):
        if not env.agents:
            break
        obs, rew, term, trunc, info = env.step({"leader": u, "follower": w})
        out += [obs["leader"], obs["follower"], [rew["leader"], rew["follower"]], info["leader"]["tau"]]
    return out


def controller_item(name: str, scenario: str, single: bool) -> list[np.ndarray]:
    from stackelberg_irl.experiments import make_controller
    from usv_envs.rollout import rollouts

    ctrl = make_controller(name, scenario)
    runs = rollouts(ctrl, scenario, [11] if single else [11, 12], single=single)
    return [run[k] for run in runs for k in sorted(run)]


def items():
    for sc in SCENARIOS:
        yield f"gym/{sc}", lambda sc=sc: gym_item(sc)
        yield f"vector/{sc}", lambda sc=sc: vector_item(sc)
        yield f"parallel/{sc}", lambda sc=sc: parallel_item(sc)
        for name in CONTROLLERS:
            yield f"{name}/{sc}/batch", lambda n=name, sc=sc: controller_item(n, sc, False)
            yield f"{name}/{sc}/single", lambda n=name, sc=sc: controller_item(n, sc, True)


def run(json_path: str, npz_path: str | None) -> None:
    hashes, saved = {}, {}
    for key, make in items():
        arrays = make()
        hashes[key] = digest(arrays)
        if npz_path:
            saved[key] = np.concatenate([np.ravel(np.asarray(a, dtype=np.float64)) for a in arrays])
        print(f"{key:40s} {hashes[key][:16]}", flush=True)
    Path(json_path).write_text(json.dumps(hashes, indent=1) + "\n")
    if npz_path:
        np.savez_compressed(npz_path, **{k.replace("/", "__"): v for k, v in saved.items()})


def compare(old: str, new: str, npz_old: str | None, npz_new: str | None) -> int:
    a, b = json.loads(Path(old).read_text()), json.loads(Path(new).read_text())
    za = np.load(npz_old) if npz_old else None
    zb = np.load(npz_new) if npz_new else None
    differ = 0
    for key in a:
        if key not in b:
            print(f"{key}: missing in {new}")
            differ += 1
        elif a[key] != b[key]:
            differ += 1
            line = f"{key}: differs"
            if za is not None and zb is not None:
                x, y = za[key.replace("/", "__")], zb[key.replace("/", "__")]
                if x.shape == y.shape:
                    d = np.abs(x - y)
                    with np.errstate(invalid="ignore", divide="ignore"):
                        rel = np.nanmax(d / np.maximum(np.abs(x), 1e-300))
                    line += f" (max abs {np.nanmax(d):.3g}, max rel {rel:.3g})"
                else:
                    line += f" (length {x.shape} vs {y.shape})"
            print(line)
    print(f"{len(a) - differ} of {len(a)} items bit-identical")
    return 1 if differ else 0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", help="write the hashes here")
    p.add_argument("--npz", help="also save the arrays here (to measure a difference)")
    p.add_argument("--compare", nargs=2, metavar=("OLD", "NEW"))
    p.add_argument("--npz-old")
    p.add_argument("--npz-new")
    args = p.parse_args()
    if args.compare:
        return compare(*args.compare, args.npz_old, args.npz_new)
    if not args.json:
        p.error("--json or --compare is required")
    run(args.json, args.npz)
    return 0


if __name__ == "__main__":
    sys.exit(main())
