"""How far a G1 policy is from its own mirror: over a kicked rollout (32 worlds, 60 steps), the mean of
(actor(M obs) - M actor(obs))^2 against the mean of actor(obs)^2, with M the task's left-right mirror
(``env.mirror``). A policy trained with mirror augmentation should sit well below an untrained one's ratio;
one that drifts from its mirror gets no gradient from the mirrored samples (docs/humanoid.md, mirror symmetry).

    .venv/bin/python scripts/mirror_asymmetry.py RUN/model_999.pt [RUN2/model_N.pt ...]
"""

from __future__ import annotations

import json
import sys

import torch

from contactmimic.eval.contact_eval import condition_env


def asymmetry(checkpoint: str, worlds: int = 32, steps: int = 60) -> dict:
    _, env, actor = condition_env(checkpoint, "original-on", episodes=worlds, num_threads=1, start="kicked")
    obs = env.get_observations()
    gap, power = [], []
    with torch.no_grad():
        for _ in range(steps):
            action = actor(obs)
            mirrored = obs.clone()
            for group in obs.keys():  # noqa: SIM118 (a TensorDict)
                mirrored[group] = env.mirror.observations(group, obs[group])
            gap.append(((actor(mirrored) - env.mirror.actions.apply(action)) ** 2).mean().item())
            power.append((action**2).mean().item())
            obs, *_ = env.step(action)
    env.close()
    g, p = sum(gap) / len(gap), sum(power) / len(power)
    return {
        "checkpoint": checkpoint,
        "asymmetry_mse": round(g, 4),
        "action_power": round(p, 4),
        "ratio": round(g / p, 3),
    }


if __name__ == "__main__":
    for path in sys.argv[1:]:
        print(json.dumps(asymmetry(path)))
