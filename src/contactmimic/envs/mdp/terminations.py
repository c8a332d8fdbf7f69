"""Termination terms: each returns (N,) bool."""

from __future__ import annotations

from typing import Any

import torch

from contactmimic.errors import ConfigError


def time_out(env: Any) -> torch.Tensor:
    """The episode has reached its length (use with ``time_out=True``)."""
    return env.episode_length_buf >= env.max_episode_length


class IllegalContact:
    """A logical body touches a part it must never touch."""

    def __init__(self, env: Any, body: str, part: str) -> None:
        spec = env.contact_sensor.spec if env.contact_sensor else None
        if spec is None:
            raise ConfigError("IllegalContact needs a scene with a ContactSpec.")
        self._b, self._p = spec.body_index(body), spec.part_index(part)

    def __call__(self, env: Any) -> torch.Tensor:
        return env.contact.labels[:, self._b, self._p]
