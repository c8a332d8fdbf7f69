"""ResNet-18 (He et al. 2016) as an image backbone, written here because torchvision cannot be used
beside the CPU torch build on our machines; no pretrained weights are needed (the ACT benchmark
trains from scratch). ``width`` scales every stage's channels (64 in the standard network), so a CPU
configuration can run a narrow copy of the same architecture. Normalization is GroupNorm (8 groups)
instead of BatchNorm: trained from scratch on small batches, BatchNorm's running statistics made the
evaluation-mode network worse than predicting the mean action in our tiny trainings (ACT itself
freezes pretrained BatchNorm, which has no such drift)."""

from __future__ import annotations

import torch
from torch import nn


def _norm(channels: int) -> nn.GroupNorm:
    return nn.GroupNorm(min(8, channels), channels)


class BasicBlock(nn.Module):
    def __init__(self, c_in: int, c_out: int, stride: int) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(c_in, c_out, 3, stride, 1, bias=False)
        self.bn1 = _norm(c_out)
        self.conv2 = nn.Conv2d(c_out, c_out, 3, 1, 1, bias=False)
        self.bn2 = _norm(c_out)
        self.down = None
        if stride != 1 or c_in != c_out:
            self.down = nn.Sequential(nn.Conv2d(c_in, c_out, 1, stride, bias=False), _norm(c_out))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        out = torch.relu(self.bn1(self.conv1(x)))
        out = self.bn2(self.conv2(out))
        return torch.relu(out + (x if self.down is None else self.down(x)))


class ResNet18(nn.Module):
    """(B, 3, H, W) -> (B, 8 * width, H / 32, W / 32) feature map (no pooling, no classifier)."""

    def __init__(self, width: int = 64) -> None:
        super().__init__()
        self.stem = nn.Sequential(
            nn.Conv2d(3, width, 7, 2, 3, bias=False), _norm(width), nn.ReLU(), nn.MaxPool2d(3, 2, 1)
        )
        stages, c = [], width
        for i, c_out in enumerate((width, 2 * width, 4 * width, 8 * width)):
            stages += [BasicBlock(c, c_out, 1 if i == 0 else 2), BasicBlock(c_out, c_out, 1)]
            c = c_out
        self.stages = nn.Sequential(*stages)
        self.out_channels = c

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.stages(self.stem(x))
