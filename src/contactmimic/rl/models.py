"""One model class for every policy of the comparisons, an rsl_rl ``MLPModel`` extension.

    state groups (N, S) -> normalize -> ELU MLP state encoder -> (N, F_s) --+
    history group (N, K, D) -> normalize per feature -> history encoder --> (N, F_h) --+--> ELU MLP head

The encoder is the only thing that differs between methods (``none`` for state-only, ``flat``,
``gru``, ``transformer``, ``gla``), so comparisons are on equal terms. The concatenated features
are the shared representation that PICA's auxiliary heads (``aux_outputs``) read; the model keeps
the last one it computed (``last_latent``) for the algorithm's auxiliary losses.

rsl_rl resolves this class by ``class_name = "contactmimic.rl.models:HistoryModel"``; PPO, storage,
normalization updates and checkpointing work on it unchanged.
"""

from __future__ import annotations

import copy

import torch
from rsl_rl.models import MLPModel
from rsl_rl.modules import MLP, EmpiricalNormalization, HiddenState
from tensordict import TensorDict
from torch import nn

from contactmimic.errors import ConfigError
from contactmimic.rl.encoders import build_encoder


class HistoryModel(MLPModel):
    def __init__(
        self,
        obs: TensorDict,
        obs_groups: dict[str, list[str]],
        obs_set: str,
        output_dim: int,
        hidden_dims: tuple[int, ...] | list[int] = (256, 128),
        activation: str = "elu",
        obs_normalization: bool = True,
        distribution_cfg: dict | None = None,
        history_group: str = "history",
        encoder: str = "none",
        encoder_cfg: dict | None = None,
        state_dims: tuple[int, ...] | list[int] = (256,),
        state_feature_dim: int = 128,
        aux_outputs: int = 0,
        aux_hidden: int = 64,
        aux_target_group: str = "pica",
        output_init_scale: float | None = None,
    ) -> None:
        groups = obs_groups[obs_set]
        self._history_group = history_group if encoder != "none" else None
        if self._history_group is not None:
            if history_group not in obs:
                raise ConfigError(
                    f"encoder {encoder!r} needs the observation group {history_group!r}; "
                    f"the env has {sorted(obs.keys())}."
                )
            if obs[history_group].dim() != 3:
                raise ConfigError(
                    f"observation group {history_group!r} must be (N, K, D), got {tuple(obs[history_group].shape)}."
                )
            steps, feat = obs[history_group].shape[1:]
            encoder_module = build_encoder(encoder, int(steps), int(feat), **(encoder_cfg or {}))
            self._history_dim = int(encoder_module.output_dim)
        else:
            encoder_module, steps, feat, self._history_dim = None, 0, 0, 0
        self._state_feature_dim = state_feature_dim
        self._state_groups = [g for g in groups if g != history_group]
        super().__init__(
            obs,
            {obs_set: self._state_groups},
            obs_set,
            output_dim,
            hidden_dims,
            activation,
            obs_normalization,
            distribution_cfg,
        )
        self.obs_groups = self._state_groups
        self.encoder_kind = encoder
        self.state_encoder = MLP(
            self.obs_dim, state_feature_dim, list(state_dims), activation, last_activation=activation
        )
        self.history_encoder = encoder_module
        if self._history_group is not None:
            self.history_shape = (int(steps), int(feat))
            self.history_normalizer = EmpiricalNormalization(int(feat)) if obs_normalization else nn.Identity()
        if output_init_scale is not None:
            # the head's last layer starts small, so the policy's mean action starts near 0 (the
            # reference's initialization: with relative actions a = 0 exerts no force)
            last = [m for m in self.mlp.modules() if isinstance(m, nn.Linear)][-1]
            with torch.no_grad():
                last.weight.mul_(output_init_scale)
                last.bias.zero_()
        self.aux_head = MLP(self.latent_dim, aux_outputs, [aux_hidden], activation) if aux_outputs else None
        self.last_latent: torch.Tensor | None = None
        """The representation of the last forward pass (with its graph when gradients are on)."""
        self.aux_target_group = aux_target_group
        self.last_targets: torch.Tensor | None = None
        """The auxiliary targets (the ``aux_target_group`` observations) of the last forward pass."""

    def share_history_encoder(self, actor: HistoryModel) -> None:
        """Use ``actor``'s history encoder and its normalizer instead of this model's own (the
        reference's shared actor-critic trunk: the value loss then shapes the encoder too). The
        shared modules stay registered only in the actor, so the optimizer and the checkpoint hold
        them once; this model's own encoder is dropped."""
        if self._history_group is None or actor.history_encoder is None:
            raise ConfigError("share_history_encoder: both models need a history encoder.")
        if getattr(actor, "history_shape", None) != self.history_shape or actor._history_dim != self._history_dim:
            raise ConfigError("share_history_encoder: the actor's history encoder has another shape.")
        del self.history_encoder, self.history_normalizer
        self.__dict__["_shared_from"] = actor  # a plain reference: not a submodule

    @property
    def shares_history_encoder(self) -> bool:
        return "_shared_from" in self.__dict__

    def _encoder_and_normalizer(self) -> tuple[nn.Module, nn.Module]:
        owner = self.__dict__.get("_shared_from", self)
        return owner.history_encoder, owner.history_normalizer

    @property
    def latent_dim(self) -> int:
        return self._state_feature_dim + self._history_dim

    def _get_latent_dim(self) -> int:
        return self._state_feature_dim + self._history_dim

    def _history(self, obs: TensorDict) -> torch.Tensor:
        history = obs[self._history_group]
        normalizer = self._encoder_and_normalizer()[1]
        return normalizer(history.reshape(-1, history.shape[-1])).reshape(history.shape)

    def get_latent(
        self, obs: TensorDict, masks: torch.Tensor | None = None, hidden_state: HiddenState = None
    ) -> torch.Tensor:
        state = torch.cat([obs[g] for g in self.obs_groups], dim=-1)
        features = [self.state_encoder(self.obs_normalizer(state))]
        if self._history_group is not None:
            features.append(self._encoder_and_normalizer()[0](self._history(obs)))
        latent = torch.cat(features, dim=-1) if len(features) > 1 else features[0]
        self.last_latent = latent
        self.last_targets = obs.get(self.aux_target_group, None)
        return latent

    def aux_predictions(self, latent: torch.Tensor | None = None) -> torch.Tensor:
        """(N, aux_outputs) auxiliary predictions from ``latent`` (default: the last one)."""
        if self.aux_head is None:
            raise ConfigError("this model has no auxiliary heads (aux_outputs = 0).")
        return self.aux_head(self.last_latent if latent is None else latent)

    def update_normalization(self, obs: TensorDict) -> None:
        super().update_normalization(obs)
        if self.obs_normalization and self._history_group is not None and not self.shares_history_encoder:
            history = obs[self._history_group]
            self.history_normalizer.update(history.reshape(-1, history.shape[-1]))

    def as_onnx(self, verbose: bool = False) -> nn.Module:
        return OnnxHistoryModel(self)

    def as_jit(self) -> nn.Module:
        return OnnxHistoryModel(self)


class OnnxHistoryModel(nn.Module):
    """Deterministic policy for export: inputs ``state`` (N, S) and, with an encoder, ``history``
    (N, K, D); output ``actions`` (N, A) (the Gaussian mean)."""

    is_recurrent = False

    def __init__(self, model: HistoryModel) -> None:
        super().__init__()
        self.obs_normalizer = copy.deepcopy(model.obs_normalizer)
        self.state_encoder = copy.deepcopy(model.state_encoder)
        self.history_encoder = copy.deepcopy(model.history_encoder)
        self.history_normalizer = copy.deepcopy(model.history_normalizer) if model.history_encoder else None
        self.mlp = copy.deepcopy(model.mlp)
        self.deterministic_output = (
            model.distribution.as_deterministic_output_module() if model.distribution is not None else nn.Identity()
        )
        self.state_dim = model.obs_dim
        self.history_shape = getattr(model, "history_shape", None) if model.history_encoder else None

    def forward(self, state: torch.Tensor, history: torch.Tensor | None = None) -> torch.Tensor:
        features = [self.state_encoder(self.obs_normalizer(state))]
        if self.history_encoder is not None:
            h = self.history_normalizer(history.reshape(-1, history.shape[-1])).reshape(history.shape)
            features.append(self.history_encoder(h))
        return self.deterministic_output(self.mlp(torch.cat(features, dim=-1)))

    def get_dummy_inputs(self) -> tuple[torch.Tensor, ...]:
        state = torch.zeros(1, self.state_dim)
        if self.history_shape is None:
            return (state,)
        return state, torch.zeros(1, *self.history_shape)

    @property
    def input_names(self) -> list[str]:
        return ["state"] if self.history_shape is None else ["state", "history"]

    @property
    def output_names(self) -> list[str]:
        return ["actions"]
