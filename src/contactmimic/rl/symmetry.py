"""The data augmentation function of rsl_rl's ``Symmetry`` extension, from the env's own mirror.

rsl_rl calls ``augment(env=..., obs=..., actions=...)`` on every minibatch and expects the originals
followed by their mirrors (twice the rows); it repeats the old log-probabilities, values, advantages and
returns itself, so a mirrored transition is credited with the original's advantage (the mirror of an
optimal action is optimal in the mirrored state when the task is symmetric). The mirror itself is the
task's (``envs.symmetry``: ``env.mirror``), so this module knows no robot.
"""

from __future__ import annotations

from typing import Any

import torch


def augment(env: Any, obs=None, actions: torch.Tensor | None = None):
    """(obs, actions), each the input followed by its mirror (None stays None)."""
    mirror = env.mirror
    if obs is not None:
        mirrored = obs.clone()
        for group in obs.keys():  # noqa: SIM118 (a TensorDict)
            mirrored[group] = mirror.observations(group, obs[group])
        obs = torch.cat([obs, mirrored], dim=0)
    if actions is not None:
        actions = torch.cat([actions, mirror.actions.apply(actions)], dim=0)
    return obs, actions
