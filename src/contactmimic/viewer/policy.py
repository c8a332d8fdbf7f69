"""A policy to play, from a checkpoint, an exported ONNX file or a shipped policy's name: its task,
the task overrides it was trained with, and an ``act(obs) -> actions`` for that task's env.

The ONNX path runs the exported module through ONNX Runtime (what ships in the package needs no
training run on disk); the checkpoint path rebuilds the actor with rsl_rl. Both are deterministic
(the Gaussian's mean)."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from contactmimic.errors import ConfigError, reading
from contactmimic.policies import resolve_policy

PLAY_SETS = ("randomize", "augment", "observation_noise", "command_noise", "adaptive")
"""Task overrides the viewer sets itself (or that only shape training): not carried into its env."""


@dataclass(frozen=True)
class PlayPolicy:
    path: Path
    task: str
    task_overrides: dict
    """The run's task overrides that shape the policy's env (observations, actions)."""
    metadata: dict

    @property
    def is_humanoid(self) -> bool:
        return self.task.startswith(("motion-", "track-", "sit-chair"))

    def actor(self, env) -> Callable:
        """``act(obs TensorDict) -> (N, A) actions`` for ``env`` (the task's env, built by the caller)."""
        if self.path.suffix == ".pt":
            from contactmimic.rl.runner import actor_from_checkpoint

            actor = actor_from_checkpoint(self.path, env)
            return lambda obs: actor(obs)
        return _onnx_actor(self.path, self.metadata)


def load_policy(source: str) -> PlayPolicy:
    """The policy of ``source`` (``policies.resolve_policy``: a .pt, an .onnx or a shipped name)."""
    path = resolve_policy(source)
    if path.suffix == ".pt":
        from contactmimic.rl.runner import load_checkpoint

        run = load_checkpoint(path)["run"]
        task, overrides, meta = run["task"], run.get("task_overrides") or {}, {}
    else:
        import onnx

        with reading(path, "ONNX policy exported by `contactmimic export`"):
            meta = {p.key: json.loads(p.value) for p in onnx.load(str(path), load_external_data=False).metadata_props}
        if "task" not in meta:
            raise ConfigError(f"{path} lacks the 'task' metadata; export the policy with `contactmimic export`.")
        task, overrides = meta["task"], meta.get("task_overrides") or {}
    overrides = {k: v for k, v in overrides.items() if k not in PLAY_SETS}
    return PlayPolicy(path=path, task=task, task_overrides=overrides, metadata=meta)


def _onnx_actor(path: Path, meta: dict) -> Callable:
    import onnxruntime as ort

    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    history = meta.get("history_group")
    state_groups = [g for g in meta["state_groups"] if g != history]

    def act(obs) -> torch.Tensor:
        inputs = {"state": torch.cat([obs[g] for g in state_groups], dim=-1).float().numpy()}
        if history:
            inputs["history"] = obs[history].float().numpy()
        return torch.from_numpy(np.asarray(session.run(None, inputs)[0]))

    return act
