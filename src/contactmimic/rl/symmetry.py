"""The data augmentation function of rsl_rl's ``Symmetry`` extension, from the env's own mirror.

rsl_rl calls ``augment(env=..., obs=..., actions=...)`` on every minibatch and expects the originals
followed by their mirrors (twice the rows); it repeats the old log-probabilities, values, advantages and
returns itself, so a mirrored transition is credited with the original's advantage (the mirror of an
optimal action is optimal in the mirrored state when the task is symmetric). The mirror itself is the
task's (``envs.symmetry``: ``env.mirror``), so this module knows no robot. ``SharedPassSymmetry`` is the
mirror loss without its second actor pass (what the runner uses).
"""

from __future__ import annotations

from typing import Any

import torch
from rsl_rl.extensions import Symmetry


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


class SharedPassSymmetry(Symmetry):
    """rsl_rl's ``Symmetry`` whose mirror loss reads the action means of PPO's own actor pass.

    With the augmentation on, PPO's update has just run the actor on the doubled minibatch (the
    originals, then their mirrors) to get the new log-probabilities, and the Gaussian's mean of that
    pass is the actor's deterministic output. rsl_rl's ``compute_loss`` runs the actor a second time
    on the same observations for the mirror loss, a forward and backward pass over twice the
    minibatch that computes the same function: at 256 worlds it is about a third of the update's
    network work. This subclass takes the mean from ``actor.output_distribution_params`` instead, so
    the loss and its gradient are the same (the gradient summed at the mean before the backward pass
    rather than at the weights after two, so equal to floating-point rounding, not bit for bit).

    Written here because rsl_rl has no switch for it. Where the shortcut does not apply (no
    augmentation, a recurrent actor, or a cached mean of another batch size) it falls back to
    rsl_rl's own pass.
    """

    def compute_loss(self, actor, batch, original_batch_size: int) -> torch.Tensor:
        mean_actions = _cached_mean(actor, batch, original_batch_size) if self.use_data_augmentation else None
        if mean_actions is None:
            return super().compute_loss(actor, batch, original_batch_size)
        _, mean_actions_symm = self.data_augmentation_func(
            env=self.env, obs=None, actions=mean_actions[:original_batch_size]
        )
        loss = torch.nn.functional.mse_loss(
            mean_actions[original_batch_size:], mean_actions_symm.detach()[original_batch_size:]
        )
        return loss if self.use_mirror_loss else loss.detach()


def _cached_mean(actor, batch, original_batch_size: int) -> torch.Tensor | None:
    """The actor's Gaussian mean from its last stochastic pass, if that pass was over this augmented batch."""
    if getattr(actor, "is_recurrent", False) or getattr(actor, "distribution", None) is None:
        return None
    try:
        mean = actor.output_distribution_params[0]
    except (AttributeError, TypeError):  # no pass yet (torch's Normal not built)
        return None
    rows = batch.observations.batch_size[0]
    if mean.dim() != 2 or mean.shape[0] != rows or rows != 2 * original_batch_size or not mean.requires_grad:
        return None
    return mean


def share_the_actor_pass(alg) -> None:
    """Swap a PPO algorithm's rsl_rl ``Symmetry`` for ``SharedPassSymmetry`` with the same settings."""
    sym = getattr(alg, "symmetry", None)
    if sym is None or isinstance(sym, SharedPassSymmetry):
        return
    shared = SharedPassSymmetry.__new__(SharedPassSymmetry)
    shared.__dict__.update(sym.__dict__)
    alg.symmetry = shared
