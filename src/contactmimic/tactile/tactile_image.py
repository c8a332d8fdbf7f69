"""Tactile frames rendered as images for ACT's image encoder, so touch goes through the same
backbone as the cameras (the dataset study's fusion). Both hands are unfolded with the layout table
(``viz.unfold``: each region a tile, one column per finger, the palm underneath), left beside right.
Dense input fills every taxel with its own value; sparse input fills every taxel of a region (or
palm zone) with that region's pooled value, so dense and sparse images share one geometry and
differ only in content."""

from __future__ import annotations

import numpy as np
import torch

from contactmimic.tactile.layout import RAW_MAX, TaxelLayout
from contactmimic.tactile.viz import unfold


class TactileImage:
    """Renders (B, 2 * num_taxels) raw readings (left then right) into (B, 3, H, W) float images in [0, 1]."""

    def __init__(self, layout: TaxelLayout, size: tuple[int, int], sparse: bool = False) -> None:
        self.layout, self.size, self.sparse = layout, size, sparse
        n = layout.num_taxels
        # where each taxel lands on the canvas: unfold the index ramp once, then gather per frame
        left = unfold(layout, np.arange(n, dtype=float), "left")
        right = unfold(layout, np.arange(n, dtype=float) + n, "right")
        gap = np.full((left.shape[0], 1), np.nan)
        canvas = np.concatenate([left, gap, right], axis=1)
        h, w = size
        rows = (np.arange(h) * canvas.shape[0] // h)[:, None]
        cols = (np.arange(w) * canvas.shape[1] // w)[None, :]
        sampled = canvas[rows, cols]  # nearest-neighbour resize of the index canvas
        self._empty = torch.from_numpy(np.isnan(sampled))
        self._index = torch.from_numpy(np.nan_to_num(sampled, nan=0).astype(np.int64))
        # sparse: every taxel carries its group's index (2 hands x 21 groups)
        group = np.zeros(2 * n, dtype=np.int64)
        for g, (_, idx) in enumerate(layout.sparse_groups()):
            group[idx], group[idx + n] = g, g + len(layout.sparse_groups())
        self._group = torch.from_numpy(group)
        self.num_sparse = 2 * len(layout.sparse_groups())

    def pooled(self, raw: torch.Tensor) -> torch.Tensor:
        """(B, 42) mean of each region / palm zone of both hands, normalized."""
        x = raw.float() / RAW_MAX
        sums = torch.zeros(x.shape[0], self.num_sparse, dtype=x.dtype).index_add_(1, self._group, x)
        counts = torch.bincount(self._group, minlength=self.num_sparse).to(x.dtype)
        return sums / counts

    def __call__(self, raw: torch.Tensor) -> torch.Tensor:
        x = raw.float() / RAW_MAX  # (B, 2n)
        if self.sparse:
            x = self.pooled(raw)[:, self._group]
        image = x[:, self._index]  # (B, H, W)
        image = image.masked_fill(self._empty, 0.0)
        return image.unsqueeze(1).expand(-1, 3, -1, -1)
