"""History encoders: (B, K, D) -> (B, F) features, all causal (feature of the last step only sees
steps <= K), so the baselines of a comparison differ only here.

- ``flat``: the history flattened (F = K * D), fed straight to the heads;
- ``gru``: a GRU over the K steps, its last hidden state (F = hidden);
- ``transformer``: a one-layer causal Transformer over projected tokens with learned positions,
  the last token (F = d_model);
- ``gla``: tokens projected to d_model, one gated-linear-attention block (pre-norm, residual, MLP),
  the last token (F = d_model = 64 in the study: ``z_h``).
"""

from __future__ import annotations

import torch
from torch import nn

from contactmimic.errors import unknown_name
from contactmimic.rl.gla import GatedLinearAttention

ENCODERS = ("none", "flat", "gru", "transformer", "gla")


class FlatHistory(nn.Module):
    def __init__(self, steps: int, input_dim: int) -> None:
        super().__init__()
        self.output_dim = steps * input_dim

    def forward(self, history: torch.Tensor) -> torch.Tensor:
        return history.flatten(1)


class GRUHistory(nn.Module):
    def __init__(self, steps: int, input_dim: int, hidden: int = 64) -> None:
        super().__init__()
        self.gru = nn.GRU(input_dim, hidden, batch_first=True)
        self.output_dim = hidden

    def per_step(self, history: torch.Tensor) -> torch.Tensor:
        """(B, K, F) the feature after each step."""
        return self.gru(history)[0]

    def forward(self, history: torch.Tensor) -> torch.Tensor:
        return self.per_step(history)[:, -1]


class TransformerHistory(nn.Module):
    def __init__(self, steps: int, input_dim: int, d_model: int = 64, num_heads: int = 4, ff: int = 128) -> None:
        super().__init__()
        self.embed = nn.Linear(input_dim, d_model)
        self.position = nn.Parameter(torch.zeros(1, steps, d_model))
        nn.init.normal_(self.position, std=0.02)
        self.layer = nn.TransformerEncoderLayer(
            d_model, num_heads, ff, dropout=0.0, activation="gelu", batch_first=True, norm_first=True
        )
        self.norm = nn.LayerNorm(d_model)
        self.register_buffer(
            "mask", torch.triu(torch.full((steps, steps), float("-inf")), diagonal=1), persistent=False
        )
        self.output_dim = d_model

    def per_step(self, history: torch.Tensor) -> torch.Tensor:
        """(B, K, F) the feature of each step (attending to itself and earlier steps only)."""
        t = history.shape[1]
        x = self.embed(history) + self.position[:, -t:]
        return self.norm(self.layer(x, src_mask=self.mask[:t, :t], is_causal=True))

    def forward(self, history: torch.Tensor) -> torch.Tensor:
        return self.per_step(history)[:, -1]


class GLAHistory(nn.Module):
    def __init__(
        self,
        steps: int,
        input_dim: int,
        d_model: int = 64,
        num_heads: int = 4,
        gate_rank: int = 16,
        chunk_size: int | None = 16,
    ) -> None:
        super().__init__()
        self.embed = nn.Linear(input_dim, d_model)
        self.norm1 = nn.LayerNorm(d_model)
        self.gla = GatedLinearAttention(d_model, num_heads, gate_rank, chunk_size)
        self.norm2 = nn.LayerNorm(d_model)
        self.mlp = nn.Sequential(nn.Linear(d_model, 2 * d_model), nn.GELU(), nn.Linear(2 * d_model, d_model))
        self.out_norm = nn.LayerNorm(d_model)
        self.output_dim = d_model

    def per_step(self, history: torch.Tensor) -> torch.Tensor:
        """(B, K, d_model) every step's feature (causal)."""
        x = self.embed(history)
        x = x + self.gla(self.norm1(x))
        return self.out_norm(x + self.mlp(self.norm2(x)))

    def forward(self, history: torch.Tensor) -> torch.Tensor:
        """(B, d_model) the last step's feature ``z_h``, computed for that step only (``per_step`` gives all)."""
        x = self.embed(history)
        last = x[:, -1] + self.gla.forward_last(self.norm1(x))
        return self.out_norm(last + self.mlp(self.norm2(last)))


def build_encoder(kind: str, steps: int, input_dim: int, **cfg) -> nn.Module | None:
    """The history encoder ``kind`` for (B, ``steps``, ``input_dim``) inputs (None for ``none``)."""
    classes = {"flat": FlatHistory, "gru": GRUHistory, "transformer": TransformerHistory, "gla": GLAHistory}
    if kind == "none":
        return None
    if kind not in classes:
        raise unknown_name("history encoder", kind, ENCODERS)
    return classes[kind](steps, input_dim, **cfg)
