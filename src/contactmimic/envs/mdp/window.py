"""A per-world ring of the last K values of a signal, for terms that summarize a recent window
(PICA's targets). Worlds that were just reset start their window from their first new value."""

from __future__ import annotations

import torch


class RecentWindow:
    def __init__(self, num_envs: int, length: int, width: int, device: torch.device | str = "cpu") -> None:
        if length < 1:
            raise ValueError(f"window length must be >= 1, got {length}.")
        self.values = torch.zeros(num_envs, length, width, device=device)
        """(N, K, W) oldest first."""
        self._fresh = torch.ones(num_envs, dtype=torch.bool, device=device)

    def push(self, value: torch.Tensor) -> torch.Tensor:
        """Append ``value`` (N, W) and return the window (N, K, W)."""
        self.values = torch.cat([self.values[:, 1:], value.unsqueeze(1)], dim=1)
        if self._fresh.any():
            self.values[self._fresh] = value[self._fresh].unsqueeze(1).expand(-1, self.values.shape[1], -1)
            self._fresh[:] = False
        return self.values

    def reset(self, env_ids: torch.Tensor) -> None:
        self._fresh[env_ids] = True
