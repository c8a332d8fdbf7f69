"""Press-task terms: PICA's four targets, in the press's own physics (so the tiny task can train
every method of the articulated comparison, PICA included)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch

from contactmimic.envs.mdp.window import RecentWindow
from contactmimic.sim import names as sensor_names


class PressPicaTargets:
    """(N, 4) over the last ``window`` steps: the fingertip's height change, its largest distance to
    the pad, 1 if it touched the pad at any of those steps else 0, and the mean |PD tracking error|."""

    def __init__(self, env: Any, joints: Sequence[str], window: int = 5) -> None:
        spec = env.contact_sensor.spec
        self._b, self._p = spec.body_index("tip"), spec.part_index("pad")
        self._tip_z = env.sensors.columns([sensor_names.framepos("tip")])[2]
        self._joint_cols = env.sensors.columns([sensor_names.jointpos(j) for j in joints])
        self._window = RecentWindow(env.num_envs, window, 4, env.device)

    def __call__(self, env: Any) -> torch.Tensor:
        contact = env.contact
        error = (env.targets - env.sensordata[:, self._joint_cols].double()).abs().mean(dim=1).float()
        now = torch.stack(
            [
                env.sensordata[:, self._tip_z],
                contact.distances[:, self._b, self._p],
                contact.labels[:, self._b, self._p].float(),
                error,
            ],
            dim=1,
        )
        w = self._window.push(now)
        return torch.stack(
            [w[:, -1, 0] - w[:, 0, 0], w[:, :, 1].amax(dim=1), w[:, :, 2].amax(dim=1), w[:, :, 3].mean(dim=1)], dim=1
        )

    def reset(self, env_ids: torch.Tensor) -> None:
        self._window.reset(env_ids)
