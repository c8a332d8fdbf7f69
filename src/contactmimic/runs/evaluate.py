"""Episode statistics of a checkpoint's policy on its task (the CLI's ``eval``)."""

from __future__ import annotations

import time
from pathlib import Path

import mujoco
import numpy as np
import torch

from contactmimic.runs.train import policy_from_checkpoint


def _termination_values(env) -> dict[str, torch.Tensor]:
    envs = getattr(env, "envs", [env])
    names = envs[0].termination_manager.names
    return {n: torch.cat([e.termination_manager.value(n) for e in envs]) for n in names}


def evaluate(
    checkpoint: str | Path,
    *,
    episodes: int = 20,
    num_envs: int = 16,
    stochastic: bool = False,
    task: str | None = None,
    seed: int = 1000,
) -> dict:
    """Episode statistics of the checkpoint's policy (mean action, or sampled with ``stochastic``)."""
    env, runner, data = policy_from_checkpoint(checkpoint, num_envs=num_envs, task=task)
    torch.manual_seed(seed)
    policy = runner.alg.get_policy()
    runner.alg.eval_mode()
    obs = env.get_observations()
    returns = torch.zeros(env.num_envs)
    lengths = torch.zeros(env.num_envs)
    finished: list[dict] = []
    start = time.perf_counter()
    with torch.inference_mode():
        while len(finished) < episodes:
            actions = policy(obs, stochastic_output=stochastic)
            obs, rewards, dones, _ = env.step(actions)
            returns += rewards
            lengths += 1
            ends = _termination_values(env)
            for i in torch.nonzero(dones).flatten().tolist():
                finished.append(
                    {
                        "return": float(returns[i]),
                        "length": int(lengths[i]),
                        **{f"ended_by_{n}": bool(v[i]) for n, v in ends.items()},
                    }
                )
            returns[dones] = 0.0
            lengths[dones] = 0.0
    env.close()
    finished = finished[:episodes]
    keys = [k for k in finished[0] if k.startswith("ended_by_")]
    return {
        "task": task or data["run"]["task"],
        "checkpoint": str(checkpoint),
        "iteration": int(data["iter"]),
        "method": data["run"]["train_cfg"]["method"],
        "episodes": len(finished),
        "stochastic": stochastic,
        "mean_return": float(np.mean([e["return"] for e in finished])),
        "mean_length": float(np.mean([e["length"] for e in finished])),
        **{k.replace("ended_by_", "rate_"): float(np.mean([e[k] for e in finished])) for k in keys},
        "seed": seed,
        "mujoco_version": mujoco.__version__,
        "backend": "cpu",
        "wall_s": time.perf_counter() - start,
    }
