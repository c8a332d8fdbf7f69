"""A policy to play, from a checkpoint, an exported ONNX file or a shipped policy's name: its task,
the task overrides it was trained with, and an ``actor(env)`` for that task's env
(``runs.policy_file``: ONNX Runtime for ONNX files, rsl_rl's actor for checkpoints; both
deterministic, the Gaussian's mean)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from contactmimic.policies import resolve_policy
from contactmimic.runs.policy_file import policy_actor, policy_task, replay_overrides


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
        return policy_actor(self.path, env)


def load_policy(source: str) -> PlayPolicy:
    """The policy of ``source`` (``policies.resolve_policy``: a .pt, an .onnx or a shipped name)."""
    path = resolve_policy(source)
    task, overrides, meta = policy_task(path)
    overrides = replay_overrides(overrides)
    return PlayPolicy(path=path, task=task, task_overrides=overrides, metadata=meta)
