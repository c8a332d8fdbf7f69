"""PICA: auxiliary physical predictions on the policy's shared representation, and a saturation
bound, added to PPO's loss.

    L = L_clip + c_v L_value - c_e H + lambda(it) L_PICA + beta L_bound

The env computes the targets over its last K = 5 steps and publishes them as an observation group
(``pica``, never fed to the policy): the recent part-joint response, the largest palm-handle
distance, a detachment indicator (0/1) and the PD tracking-error stress. Two loss modes:

- ``gated`` (ours): the 0/1 indicator is trained with BCE on its raw value; the continuous targets
  are z-scored over the mini-batch and trained with MSE, gated by (1 - indicator), since the
  response and stress of a hand that has let go say nothing about the grip;
- ``zscore`` (the reference's compromise, for ablation parity): every target, the indicator
  included, z-scored and trained with MSE, no gating.

L_bound = mean(relu(|mu| - threshold)^2) over the actor's mean actions discourages saturation.
lambda ramps linearly from 0 at ``warmup_start`` to ``weight`` at ``warmup_end`` (iterations).

Logged per update: ``pica_grad_aux`` and ``pica_grad_ppo``, the norms of the auxiliary and of PPO's
gradient on the actor's representation (the encoder's output): how much PICA shapes the encoder.

How it plugs into rsl_rl: ``PicaPPO`` subclasses rsl_rl's PPO (through ``ContactPPO``) and leaves
its update loop as it is. PPO's update calls ``optimizer.zero_grad()`` right before
``loss.backward()``; PicaPPO wraps that call. After zeroing, it evaluates the auxiliary and bound
losses of the same mini-batch on detached copies of the actor's representation and mean action (so
only the small auxiliary heads are differentiated now), and hooks their gradients onto those two
tensors: when PPO's backward reaches them, the hooks add the auxiliary gradients, and one backward
pass through the encoder carries both. The result is exactly the gradient of the summed loss, and
it goes through rsl_rl's clipping, multi-GPU reduction and step like PPO's own.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass

import torch
import torch.nn.functional as F

from contactmimic.errors import ConfigError, check
from contactmimic.rl.ppo import ContactPPO

PICA_TARGETS = ("joint_response", "max_palm_distance", "detached", "tracking_stress")


@dataclass(frozen=True)
class PicaCfg:
    weight: float = 0.01
    """lambda after warm-up."""
    warmup_start: int = 10
    warmup_end: int = 40
    bound_threshold: float = 0.9
    bound_weight: float = 20.0
    mode: str = "gated"
    """'gated' (BCE on the 0/1 target, gated MSE on the rest) or 'zscore' (the reference's compromise)."""
    binary_index: int = 2
    """Column of the 0/1 detachment target in the ``pica`` group."""
    target_group: str = "pica"
    use_aux: bool = True
    """False: only the bound term (for methods without PICA heads)."""

    def __post_init__(self) -> None:
        check(self.mode in ("gated", "zscore"), f"pica mode must be 'gated' or 'zscore', got {self.mode!r}.")
        check(0 <= self.warmup_start <= self.warmup_end, "pica warm-up needs 0 <= warmup_start <= warmup_end.")
        check(self.weight >= 0 and self.bound_weight >= 0, "pica weights must be >= 0.")
        check(self.bound_threshold > 0, "pica bound_threshold must be > 0.")


def warmup_weight(iteration: int, cfg: PicaCfg) -> float:
    """lambda at ``iteration``: 0 before warm-up, linear during it, ``cfg.weight`` after."""
    if iteration <= cfg.warmup_start:
        return 0.0
    if iteration >= cfg.warmup_end or cfg.warmup_end == cfg.warmup_start:
        return cfg.weight
    return cfg.weight * (iteration - cfg.warmup_start) / (cfg.warmup_end - cfg.warmup_start)


def _zscore(x: torch.Tensor) -> torch.Tensor:
    return (x - x.mean(dim=0)) / (x.std(dim=0, unbiased=False) + 1e-6)


def pica_losses(pred: torch.Tensor, target: torch.Tensor, cfg: PicaCfg) -> dict[str, torch.Tensor]:
    """Per-target auxiliary losses of predictions ``pred`` against ``target``, both (B, T)."""
    if pred.shape != target.shape:
        raise ConfigError(f"PICA predictions {tuple(pred.shape)} and targets {tuple(target.shape)} differ in shape.")
    names = PICA_TARGETS if target.shape[1] == len(PICA_TARGETS) else tuple(f"t{i}" for i in range(target.shape[1]))
    losses = {}
    if cfg.mode == "zscore":
        per = (pred - _zscore(target)).square().mean(dim=0)
        return {name: per[i] for i, name in enumerate(names)}
    b = cfg.binary_index
    indicator = target[:, b]
    gate = 1.0 - indicator
    z = _zscore(target)
    for i, name in enumerate(names):
        if i == b:
            losses[name] = F.binary_cross_entropy_with_logits(pred[:, i], indicator)
        else:
            losses[name] = (gate * (pred[:, i] - z[:, i]).square()).sum() / gate.sum().clamp(min=1.0)
    return losses


def bound_loss(mean_actions: torch.Tensor, threshold: float) -> torch.Tensor:
    """mean(relu(|mu| - threshold)^2): zero while every mean action is inside the threshold."""
    return F.relu(mean_actions.abs() - threshold).square().mean()


class PicaPPO(ContactPPO):
    """rsl_rl PPO with PICA's auxiliary and bound losses (see the module docstring)."""

    def __init__(self, actor, critic, storage, pica_cfg: dict | None = None, **kwargs) -> None:
        super().__init__(actor, critic, storage, **kwargs)
        self.pica = PicaCfg(**(pica_cfg or {}))
        if self.pica.use_aux and getattr(actor, "aux_head", None) is None:
            raise ConfigError("PicaPPO with use_aux needs an actor with auxiliary heads (HistoryModel aux_outputs).")
        self.iteration = 0
        """Updates done so far (set from the checkpoint on resume); drives the warm-up."""
        self._sums: dict[str, float] = defaultdict(float)
        self._count = 0
        self._zero_grad = self.optimizer.zero_grad
        self.optimizer.zero_grad = self._zero_grad_then_aux  # type: ignore[method-assign]

    def aux_loss(self, latent: torch.Tensor, mean_actions: torch.Tensor) -> tuple[torch.Tensor, dict[str, float]]:
        """The weighted PICA + bound loss of a representation and mean actions, and its parts for logging."""
        actor = self._raw_actor
        logs: dict[str, float] = {}
        bound = bound_loss(mean_actions, self.pica.bound_threshold)
        total = self.pica.bound_weight * bound
        logs["pica_bound"] = float(bound.detach())
        if self.pica.use_aux:
            target = actor.last_targets
            if target is None:
                raise ConfigError(f"PicaPPO: the observations have no {self.pica.target_group!r} group.")
            losses = pica_losses(actor.aux_predictions(latent), target.to(total.dtype), self.pica)
            aux = torch.stack(list(losses.values())).sum()
            lam = warmup_weight(self.iteration, self.pica)
            total = total + lam * aux
            logs |= {f"pica_{k}": float(v.detach()) for k, v in losses.items()}
            logs["pica_lambda"] = lam
        return total, logs

    def _zero_grad_then_aux(self, set_to_none: bool = True) -> None:
        self._zero_grad(set_to_none=set_to_none)
        actor = self._raw_actor
        latent = actor.last_latent
        if not torch.is_grad_enabled() or latent is None or not latent.requires_grad:
            return
        mean = actor.distribution.mean
        latent_d = latent.detach().requires_grad_(True)
        mean_d = mean.detach().requires_grad_(True)
        loss, logs = self.aux_loss(latent_d, mean_d)
        loss.backward()  # the auxiliary heads' grads, and d loss / d latent, d loss / d mean
        extra = latent_d.grad
        self._sums["pica_grad_aux"] += float(extra.norm())

        def add_aux(g: torch.Tensor, extra: torch.Tensor = extra) -> torch.Tensor:
            self._sums["pica_grad_ppo"] += float(g.norm())  # PPO's gradient on the representation
            return g + extra

        latent.register_hook(add_aux)
        if mean.requires_grad:
            mean.register_hook(lambda g, extra=mean_d.grad: g + extra)
        for key, value in logs.items():
            self._sums[key] += value
        self._count += 1

    def update(self) -> dict[str, float]:
        self._sums.clear()
        self._count = 0
        loss_dict = super().update()
        for key, value in self._sums.items():
            loss_dict[key] = value / max(self._count, 1)
        self.iteration += 1
        return loss_dict
