"""Action Chunking Transformer (ACT, Zhao et al. 2023) with tactile fusion, for the dataset study's
benchmark.

The standard architecture: a CVAE encoder (a transformer over [CLS, joint state, the action chunk],
training only) gives a latent z ~ N(mu, sigma); a ResNet-18 backbone turns each view into a feature
map whose cells become tokens (with 2-D sinusoidal positions); a transformer encoder runs over
[z, state, image tokens]; a transformer decoder with one learned query per future step outputs the
chunk. Loss: L1 on the chunk plus ``kl_weight`` x KL(q(z | state, actions) || N(0, I)). At inference
z = 0 (the prior's mean) and ``TemporalEnsembler`` averages the overlapping chunks.

Tactile fusion: ``tactile="image"`` renders both hands into an extra view (``TactileImage``) that
goes through the shared backbone, so ACT-Dense and ACT-Sparse differ only in that image's content;
``tactile="token"`` instead projects the normalized readings (2,124 dense or 42 pooled) into one
more encoder token; ``tactile="none"`` is vision-and-state only.

Written here (not taken from lerobot): lerobot needs Python 3.12 and torchvision, neither usable on
our machines.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import nn

from contactmimic.errors import ConfigError, check
from contactmimic.tactile.layout import TaxelLayout
from contactmimic.tactile.resnet import ResNet18
from contactmimic.tactile.tactile_image import TactileImage

TACTILE_MODES = ("image", "token", "none")


@dataclass(frozen=True)
class ACTConfig:
    state_dim: int
    action_dim: int
    num_cameras: int = 2
    image_size: tuple[int, int] = (96, 160)
    """(H, W) the camera and tactile images are resized to."""
    chunk_size: int = 20
    d_model: int = 128
    n_heads: int = 4
    n_encoder_layers: int = 2
    n_decoder_layers: int = 1
    n_vae_layers: int = 2
    latent_dim: int = 32
    backbone_width: int = 16
    """Channels of ResNet-18's first stage (64 in the standard network)."""
    dropout: float = 0.1
    kl_weight: float = 10.0
    tactile: str = "image"
    """How touch enters: image (an extra view through the backbone), token, or none."""
    sparse: bool = False
    """Sparse tactile input (21 pooled values per hand) instead of dense (1,062 per hand)."""

    def __post_init__(self) -> None:
        check(self.tactile in TACTILE_MODES, f"ACTConfig.tactile must be one of {TACTILE_MODES}, got {self.tactile!r}.")
        check(self.state_dim > 0 and self.action_dim > 0, "ACTConfig needs state_dim and action_dim > 0.")
        check(self.chunk_size >= 1, f"ACTConfig.chunk_size must be >= 1, got {self.chunk_size}.")
        check(self.d_model % self.n_heads == 0, f"d_model {self.d_model} must divide by n_heads {self.n_heads}.")
        check(self.image_size[0] >= 32 and self.image_size[1] >= 32, "ACTConfig.image_size must be at least 32 x 32.")
        check(
            self.num_cameras >= 0 and (self.num_cameras > 0 or self.tactile == "image"),
            "ACT needs at least one image view (a camera or the tactile image).",
        )

    def check_episode_length(self, length: int) -> None:
        """A chunk longer than the shortest episode leaves nothing to learn from some episodes."""
        if self.chunk_size > length:
            raise ConfigError(
                f"ACT chunk_size {self.chunk_size} is longer than the shortest episode ({length} "
                "frames); choose chunk_size <= episode length."
            )


def _sinusoid(n: int, d: int) -> torch.Tensor:
    pos = torch.arange(n, dtype=torch.float32)[:, None]
    div = torch.exp(torch.arange(0, d, 2, dtype=torch.float32) * (-math.log(10000.0) / d))
    table = torch.zeros(n, d)
    table[:, 0::2], table[:, 1::2] = torch.sin(pos * div), torch.cos(pos * div)
    return table


def _sinusoid_2d(h: int, w: int, d: int) -> torch.Tensor:
    """(h * w, d) half the channels encode the row, half the column."""
    rows, cols = _sinusoid(h, d // 2), _sinusoid(w, d // 2)
    return torch.cat([rows[:, None, :].expand(h, w, -1), cols[None, :, :].expand(h, w, -1)], dim=-1).reshape(h * w, d)


class ACTPolicy(nn.Module):
    def __init__(self, cfg: ACTConfig, layout: TaxelLayout | None = None) -> None:
        super().__init__()
        self.cfg = cfg
        d = cfg.d_model
        layout = layout or TaxelLayout.vendor()
        self.tactile_image = TactileImage(layout, cfg.image_size, sparse=cfg.sparse) if cfg.tactile != "none" else None
        self.backbone = ResNet18(cfg.backbone_width)
        self.feature_proj = nn.Conv2d(self.backbone.out_channels, d, 1)
        fh, fw = math.ceil(cfg.image_size[0] / 32), math.ceil(cfg.image_size[1] / 32)
        self.register_buffer("image_pos", _sinusoid_2d(fh, fw, d), persistent=False)
        views = cfg.num_cameras + (1 if cfg.tactile == "image" else 0)
        self.view_embed = nn.Parameter(torch.zeros(views, 1, d))
        self.state_proj = nn.Linear(cfg.state_dim, d)
        self.latent_proj = nn.Linear(cfg.latent_dim, d)
        tactile_dim = (
            (self.tactile_image.num_sparse if cfg.sparse else 2 * layout.num_taxels) if self.tactile_image else 0
        )
        self.tactile_proj = nn.Linear(tactile_dim, d) if cfg.tactile == "token" else None
        n_extra = 2 + (1 if cfg.tactile == "token" else 0)
        self.extra_pos = nn.Parameter(torch.zeros(n_extra, d))
        layer = lambda: nn.TransformerEncoderLayer(d, cfg.n_heads, 4 * d, cfg.dropout, batch_first=True)  # noqa: E731
        self.encoder = nn.TransformerEncoder(layer(), cfg.n_encoder_layers, enable_nested_tensor=False)
        self.decoder = nn.TransformerDecoder(
            nn.TransformerDecoderLayer(d, cfg.n_heads, 4 * d, cfg.dropout, batch_first=True), cfg.n_decoder_layers
        )
        self.queries = nn.Parameter(torch.randn(cfg.chunk_size, d) * 0.02)
        self.action_head = nn.Linear(d, cfg.action_dim)
        # CVAE encoder over [CLS, state, actions]
        self.vae_cls = nn.Parameter(torch.zeros(1, 1, d))
        self.vae_state = nn.Linear(cfg.state_dim, d)
        self.vae_action = nn.Linear(cfg.action_dim, d)
        self.register_buffer("vae_pos", _sinusoid(cfg.chunk_size + 2, d), persistent=False)
        self.vae_encoder = nn.TransformerEncoder(layer(), cfg.n_vae_layers, enable_nested_tensor=False)
        self.vae_out = nn.Linear(d, 2 * cfg.latent_dim)

    def _views(self, images: torch.Tensor | None, tactile: torch.Tensor | None) -> torch.Tensor:
        """(B, V, 3, H, W) cameras plus, with tactile="image", the rendered touch."""
        views = [] if images is None else [images]
        if self.cfg.tactile == "image":
            views.append(self.tactile_image(tactile).unsqueeze(1))
        return torch.cat(views, dim=1)

    def encode_latent(self, state: torch.Tensor, actions: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """mu, logvar (B, latent) of q(z | state, action chunk)."""
        b = state.shape[0]
        tokens = (
            torch.cat(
                [self.vae_cls.expand(b, -1, -1), self.vae_state(state).unsqueeze(1), self.vae_action(actions)], dim=1
            )
            + self.vae_pos
        )
        out = self.vae_encoder(tokens)[:, 0]
        mu, logvar = self.vae_out(out).chunk(2, dim=-1)
        return mu, logvar

    def forward(
        self,
        state: torch.Tensor,
        images: torch.Tensor | None = None,
        tactile: torch.Tensor | None = None,
        actions: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor | None, torch.Tensor | None]:
        """Predicted chunk (B, K, action_dim), and mu, logvar when ``actions`` (B, K, action_dim) are given
        (training); without them z is the prior mean (inference).

        ``state`` (B, state_dim); ``images`` (B, num_cameras, 3, H, W) in [0, 1]; ``tactile`` (B, 2 x
        num_taxels) raw readings (left then right), required unless tactile="none"."""
        cfg = self.cfg
        b = state.shape[0]
        if cfg.tactile != "none" and tactile is None:
            raise ConfigError(f"ACT with tactile={cfg.tactile!r} needs the tactile readings.")
        if cfg.num_cameras and (images is None or tuple(images.shape[1:3]) != (cfg.num_cameras, 3)):
            raise ConfigError(
                f"ACT needs images (B, {cfg.num_cameras}, 3, H, W), got "
                f"{None if images is None else tuple(images.shape)}."
            )
        if actions is not None:
            mu, logvar = self.encode_latent(state, actions)
            z = mu + torch.randn_like(mu) * torch.exp(0.5 * logvar)
        else:
            mu = logvar = None
            z = torch.zeros(b, cfg.latent_dim, device=state.device)
        views = self._views(images, tactile)  # (B, V, 3, H, W)
        v = views.shape[1]
        feats = self.feature_proj(self.backbone(views.flatten(0, 1)))  # (B V, d, h, w)
        feats = feats.flatten(2).transpose(1, 2) + self.image_pos  # (B V, h w, d)
        feats = (feats.view(b, v, -1, cfg.d_model) + self.view_embed).flatten(1, 2)  # (B, V h w, d)
        extra = [self.latent_proj(z), self.state_proj(state)]
        if self.tactile_proj is not None:
            raw = tactile.float() / 4095.0
            extra.append(self.tactile_proj(self.tactile_image.pooled(tactile) if cfg.sparse else raw))
        extra = torch.stack(extra, dim=1) + self.extra_pos
        memory = self.encoder(torch.cat([extra, feats], dim=1))
        out = self.decoder(self.queries.unsqueeze(0).expand(b, -1, -1), memory)
        return self.action_head(out), mu, logvar

    def loss(
        self,
        state: torch.Tensor,
        actions: torch.Tensor,
        images: torch.Tensor | None = None,
        tactile: torch.Tensor | None = None,
        valid: torch.Tensor | None = None,
    ) -> dict[str, torch.Tensor]:
        """L1 over the valid steps of the chunk (``valid`` (B, K) bool; padding past an episode's end
        excluded) plus kl_weight x KL."""
        pred, mu, logvar = self(state, images, tactile, actions)
        err = (pred - actions).abs().mean(-1)  # (B, K)
        l1 = err.mean() if valid is None else (err * valid).sum() / valid.sum().clamp(min=1)
        kl = (-0.5 * (1 + logvar - mu.square() - logvar.exp())).sum(-1).mean()
        return {"loss": l1 + self.cfg.kl_weight * kl, "l1": l1, "kl": kl}


class TemporalEnsembler:
    """ACT's temporal ensembling: the action for step t averages every chunk prediction made for t,
    weighted exp(-m * i) with i = 0 for the oldest prediction (m = ``coeff``, 0.01 in ACT)."""

    def __init__(self, chunk_size: int, coeff: float = 0.01) -> None:
        check(chunk_size >= 1, "TemporalEnsembler needs chunk_size >= 1.")
        self.chunk_size, self.coeff = chunk_size, coeff
        self.reset()

    def reset(self) -> None:
        self._chunks: list[tuple[int, torch.Tensor]] = []  # (start step, (K, A) chunk)
        self._step = 0

    def __call__(self, chunk: torch.Tensor) -> torch.Tensor:
        """Add the chunk predicted at this step ((K, A)); return the ensembled action (A,) for this step."""
        check(
            chunk.dim() == 2 and chunk.shape[0] == self.chunk_size,
            f"TemporalEnsembler expects a ({self.chunk_size}, A) chunk, got {tuple(chunk.shape)}.",
        )
        t = self._step
        self._chunks = [(s, c) for s, c in self._chunks if t - s < self.chunk_size] + [(t, chunk)]
        preds = torch.stack([c[t - s] for s, c in self._chunks])  # oldest first
        weights = torch.exp(-self.coeff * torch.arange(len(preds), dtype=preds.dtype))
        self._step += 1
        return (weights[:, None] * preds).sum(0) / weights.sum()
