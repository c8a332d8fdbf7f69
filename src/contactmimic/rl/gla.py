"""Gated linear attention (Yang et al. 2024, "Gated Linear Attention Transformers with
Hardware-Efficient Training"), in pure torch so it runs, trains and exports on CPU.

Per head, with a data-dependent forget gate alpha_t in (0, 1)^{d_k}:

    S_t = diag(alpha_t) S_{t-1} + k_t^T v_t          (d_k x d_v state)
    o_t = q_t S_t / sqrt(d_k)

``gla_chunked`` computes every o_t at once in chunks of C steps: inside a chunk the contribution
of step s to step t is (q_t * exp(b_t - b_s)) . k_s v_s with b the cumulative log gate, formed as a
(C, C, d_k) tensor of differences b_t - b_s <= 0, so nothing can overflow however small the gates
get; across chunks the state is carried as in the recurrence. ``gla_recurrent`` is the literal
step-by-step recurrence, the reference the tests hold the chunked form to.

If ``flash-linear-attention`` (``fla``) is installed and the inputs are on CUDA, its fused chunk
kernel is used instead; the CPU path never imports it.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

GATE_LOGIT_NORMALIZER = 16.0
"""log alpha = logsigmoid(gate logits) / 16, as in the GLA paper: gates stay close to 1 at init."""


def gla_recurrent(
    q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, log_alpha: torch.Tensor, state: torch.Tensor | None = None
) -> tuple[torch.Tensor, torch.Tensor]:
    """Reference recurrence. q, k, log_alpha: (B, H, T, d_k); v: (B, H, T, d_v).
    Returns (o (B, H, T, d_v), final state (B, H, d_k, d_v))."""
    b, h, t, dk = q.shape
    s = q.new_zeros(b, h, dk, v.shape[-1]) if state is None else state
    outs = []
    for i in range(t):
        s = torch.exp(log_alpha[:, :, i]).unsqueeze(-1) * s + k[:, :, i].unsqueeze(-1) * v[:, :, i].unsqueeze(-2)
        outs.append(torch.einsum("bhd,bhde->bhe", q[:, :, i], s) / math.sqrt(dk))
    return torch.stack(outs, dim=2), s


def gla_chunked(
    q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, log_alpha: torch.Tensor, chunk_size: int | None = None
) -> torch.Tensor:
    """All outputs o (B, H, T, d_v) of the recurrence from a zero state, ``chunk_size`` steps at a
    time (None: the whole sequence as one chunk)."""
    b, h, t, dk = q.shape
    chunk = t if chunk_size is None else max(1, min(chunk_size, t))
    scale = 1.0 / math.sqrt(dk)
    state = q.new_zeros(b, h, dk, v.shape[-1])
    outs = []
    for start in range(0, t, chunk):
        qc, kc, vc = q[:, :, start : start + chunk], k[:, :, start : start + chunk], v[:, :, start : start + chunk]
        cum = torch.cumsum(log_alpha[:, :, start : start + chunk], dim=2)  # b_t, (B, H, C, d_k)
        c = qc.shape[2]
        causal = torch.ones(c, c, dtype=torch.bool, device=q.device).tril()
        diff = cum.unsqueeze(3) - cum.unsqueeze(2)  # (B, H, C_t, C_s, d_k): b_t - b_s
        decay = torch.exp(diff.masked_fill(~causal[..., None], float("-inf")))
        scores = torch.einsum("bhtd,bhsd,bhtsd->bhts", qc, kc, decay)
        intra = torch.einsum("bhts,bhse->bhte", scores, vc)
        inter = torch.einsum("bhtd,bhde->bhte", qc * torch.exp(cum), state)
        outs.append((intra + inter) * scale)
        last = cum[:, :, -1:]  # b_C
        state = torch.exp(last[:, :, 0]).unsqueeze(-1) * state + torch.einsum(
            "bhsd,bhse->bhde", kc * torch.exp(last - cum), vc
        )
    return torch.cat(outs, dim=2)


def gla_last(q_last: torch.Tensor, k: torch.Tensor, v: torch.Tensor, log_alpha: torch.Tensor) -> torch.Tensor:
    """The last output o_T (B, H, d_v) of the recurrence from a zero state, from the final state
    S_T = sum_s (k_s * exp(b_T - b_s))^T v_s in one contraction: what a policy that reads only the
    newest token needs, at a fraction of the cost of all T outputs. q_last: (B, H, d_k)."""
    cum = torch.cumsum(log_alpha, dim=2)  # (B, H, T, d_k)
    decay = torch.exp(cum[:, :, -1:] - cum)  # exp(b_T - b_s) <= 1
    state = torch.einsum("bhsd,bhse->bhde", k * decay, v)
    return torch.einsum("bhd,bhde->bhe", q_last, state) / math.sqrt(q_last.shape[-1])


def _fla_available(x: torch.Tensor) -> bool:
    if not x.is_cuda:
        return False
    try:
        import fla.ops.gla  # noqa: F401
    except ImportError:
        return False
    return True


class GatedLinearAttention(nn.Module):
    """One GLA token mixer: projections to q, k, v, a low-rank gate, multi-head GLA, an output gate.

    Input and output (B, T, d_model); causal: o_t depends on x_1..x_t only.
    """

    def __init__(
        self,
        d_model: int = 64,
        num_heads: int = 4,
        gate_rank: int = 16,
        chunk_size: int | None = 16,
        use_fla: bool = True,
    ) -> None:
        super().__init__()
        if d_model % num_heads:
            raise ValueError(f"d_model ({d_model}) must be divisible by num_heads ({num_heads}).")
        self.d_model, self.num_heads, self.d_head = d_model, num_heads, d_model // num_heads
        self.chunk_size = chunk_size
        self.use_fla = use_fla
        self.q_proj = nn.Linear(d_model, d_model, bias=False)
        self.k_proj = nn.Linear(d_model, d_model, bias=False)
        self.v_proj = nn.Linear(d_model, d_model, bias=False)
        self.gate_proj = nn.Sequential(nn.Linear(d_model, gate_rank, bias=False), nn.Linear(gate_rank, d_model))
        self.out_gate = nn.Linear(d_model, d_model)
        self.norm = nn.LayerNorm(self.d_head, elementwise_affine=False)
        self.out_proj = nn.Linear(d_model, d_model, bias=False)

    def _heads(self, x: torch.Tensor) -> torch.Tensor:
        b, t, _ = x.shape
        return x.view(b, t, self.num_heads, self.d_head).transpose(1, 2)  # (B, H, T, d)

    def mix(self, q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, log_alpha: torch.Tensor) -> torch.Tensor:
        """(B, H, T, d_v) GLA outputs, through fla's kernel on CUDA when it is installed."""
        if self.use_fla and _fla_available(q):
            from fla.ops.gla import chunk_gla

            o, _ = chunk_gla(
                q.transpose(1, 2),
                k.transpose(1, 2),
                v.transpose(1, 2),
                log_alpha.transpose(1, 2),
                scale=1.0 / math.sqrt(self.d_head),
                head_first=False,
            )
            return o.transpose(1, 2)
        return gla_chunked(q, k, v, log_alpha, self.chunk_size)

    def forward_last(self, x: torch.Tensor) -> torch.Tensor:
        """(B, d_model) the output at the last step only (equal to ``forward(x)[:, -1]``)."""
        k, v = self._heads(self.k_proj(x)), self._heads(self.v_proj(x))
        last = x[:, -1:]
        q = self._heads(self.q_proj(last))[:, :, 0]
        log_alpha = self._heads(F.logsigmoid(self.gate_proj(x)) / GATE_LOGIT_NORMALIZER)
        o = self.norm(gla_last(q, k, v, log_alpha))  # (B, H, d_v)
        return self.out_proj(o.reshape(x.shape[0], self.d_model) * F.silu(self.out_gate(last[:, 0])))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        q, k, v = self._heads(self.q_proj(x)), self._heads(self.k_proj(x)), self._heads(self.v_proj(x))
        log_alpha = self._heads(F.logsigmoid(self.gate_proj(x)) / GATE_LOGIT_NORMALIZER)
        o = self.norm(self.mix(q, k, v, log_alpha))  # (B, H, T, d_v)
        o = o.transpose(1, 2).reshape(x.shape[0], x.shape[1], self.d_model)
        return self.out_proj(o * F.silu(self.out_gate(x)))
