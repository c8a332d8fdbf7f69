"""Adaptive sampling of episode start frames by per-bin failure rate (BeyondMimic's scheme).

The clip is cut into bins of ``bin_s`` seconds. Each time worlds fail (a termination, not a
time-out), the bins where they failed get counted, and the per-bin failure estimate is an
exponential moving average of those counts (rate ``alpha``). Start bins are drawn with
probability proportional to the failure estimate plus a uniform floor (``uniform_ratio`` spread
over the bins), smoothed forward by a kernel of ``kernel_size`` bins with weights
``kernel_lambda**k`` (so episodes also start a little before the hard part), then a frame
uniformly inside the bin. A ``failure_share`` of the starts (InstantTrack's failure-focused resets:
30 %) instead goes one bin before a failure drawn uniformly from the last ``failure_memory``
failures, so the policy practises the approach to where it fell now, not only where the slow
average says it falls. Hard segments (standing up from the chair, the moment of sitting) get
more practice than the easy standing still.

Written here rather than taken from a library: the scheme is a few lines of BeyondMimic's
motion command (no package provides it outside Isaac Lab), and it needs the project's clip and
termination bookkeeping.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from contactmimic.errors import check


@dataclass(frozen=True)
class AdaptiveCfg:
    bin_s: float = 1.0
    """Seconds of clip per bin."""
    alpha: float = 0.001
    """EMA rate of the per-bin failure estimate (per reset step)."""
    uniform_ratio: float = 0.1
    """Probability mass spread uniformly over the bins before normalising (keeps every bin alive)."""
    kernel_size: int = 1
    """How many following bins' failures also raise a bin's probability."""
    kernel_lambda: float = 0.8
    """Weight of the k-th following bin: kernel_lambda**k."""
    failure_share: float = 0.0
    """Share of starts drawn one bin before a recent failure (0: BeyondMimic's sampler alone;
    InstantTrack: 0.3). Until a failure is recorded every start comes from the adaptive distribution."""
    failure_memory: int = 256
    """How many of the most recent failures the failure-focused starts draw from."""

    def __post_init__(self) -> None:
        check(
            self.bin_s > 0
            and 0 < self.alpha <= 1
            and self.uniform_ratio > 0
            and self.kernel_size >= 0
            and 0 <= self.kernel_lambda <= 1
            and 0 <= self.failure_share <= 1
            and self.failure_memory >= 1,
            "AdaptiveCfg needs bin_s > 0, 0 < alpha <= 1, uniform_ratio > 0, kernel_size >= 0, "
            f"0 <= kernel_lambda <= 1, 0 <= failure_share <= 1, failure_memory >= 1; got {self}.",
        )


class AdaptiveSampler:
    """Start frames for a clip of ``num_frames`` at ``fps``, of which the first ``num_startable`` may start."""

    def __init__(self, num_frames: int, fps: float, num_startable: int, cfg: AdaptiveCfg = AdaptiveCfg()) -> None:
        check(1 <= num_startable <= num_frames, f"num_startable must be in [1, {num_frames}], got {num_startable}.")
        self.cfg = cfg
        self.frames_per_bin = max(1, round(cfg.bin_s * fps))
        self.num_startable = num_startable
        self.num_bins = math.ceil(num_startable / self.frames_per_bin)
        self.failures = torch.zeros(self.num_bins, dtype=torch.float64)
        """(bins,) the EMA of failures per bin."""
        self.recent = torch.zeros(0, dtype=torch.long)
        """(<= failure_memory,) the bins of the most recent failures, oldest first."""

    def bin_of(self, frames: torch.Tensor) -> torch.Tensor:
        return (frames // self.frames_per_bin).clamp(max=self.num_bins - 1)

    def record(self, failed_frames: torch.Tensor) -> None:
        """One update with the frames at which worlds failed this step (possibly none)."""
        if failed_frames.numel() == 0:  # the same values as adding zero counts, in one operation
            self.failures.mul_(1 - self.cfg.alpha)
            return
        bins = self.bin_of(failed_frames.long()).cpu()
        counts = torch.bincount(bins, minlength=self.num_bins).double()
        self.failures.mul_(1 - self.cfg.alpha).add_(self.cfg.alpha * counts)
        if self.cfg.failure_share > 0:
            self.recent = torch.cat([self.recent, bins])[-self.cfg.failure_memory :]

    def probabilities(self) -> torch.Tensor:
        """(bins,) the start-bin distribution."""
        p = self.failures + self.cfg.uniform_ratio / self.num_bins
        padded = torch.cat([p, p[-1:].expand(self.cfg.kernel_size)])
        smoothed = sum(
            self.cfg.kernel_lambda**k * padded[k : k + self.num_bins] for k in range(self.cfg.kernel_size + 1)
        )
        return smoothed / smoothed.sum()

    def sample(self, count: int, generator: torch.Generator) -> torch.Tensor:
        """(count,) start frames."""
        probabilities = self.probabilities().to(generator.device)
        bins = torch.multinomial(probabilities, count, replacement=True, generator=generator)
        if self.cfg.failure_share > 0 and self.recent.numel():
            focus = torch.rand(count, generator=generator, device=generator.device) < self.cfg.failure_share
            pick = torch.randint(0, self.recent.numel(), (count,), generator=generator, device=generator.device)
            before = (self.recent.to(generator.device)[pick] - 1).clamp(min=0)
            bins = torch.where(focus, before, bins)
        offset = torch.randint(0, self.frames_per_bin, (count,), generator=generator, device=generator.device)
        return (bins * self.frames_per_bin + offset).clamp(max=self.num_startable - 1)

    def state_dict(self) -> dict:
        """The failure estimate, which a resumed training needs (it takes ~1/alpha steps to rebuild)."""
        return {"failures": self.failures.clone(), "recent": self.recent.clone()}

    def load_state_dict(self, state: dict) -> None:
        failures = torch.as_tensor(state["failures"], dtype=torch.float64)
        check(
            failures.shape == self.failures.shape,
            f"AdaptiveSampler: the saved failure estimate has {tuple(failures.shape)} bins; this clip has "
            f"{tuple(self.failures.shape)} (a checkpoint of another clip).",
        )
        self.failures.copy_(failures)
        if "recent" in state:  # absent from checkpoints saved before failure-focused starts existed
            self.recent = torch.as_tensor(state["recent"], dtype=torch.long)[-self.cfg.failure_memory :].clone()

    def entropy(self) -> float:
        """Normalised entropy of the start distribution (1 = uniform), for logging."""
        p = self.probabilities()
        return float(-(p * p.clamp(min=1e-12).log()).sum() / math.log(self.num_bins)) if self.num_bins > 1 else 1.0


DEFAULT_ADAPTIVE = AdaptiveCfg()
